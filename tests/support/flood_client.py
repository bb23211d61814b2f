"""
A client process that floods one service of the node: ``COUNT`` calls within one second.

``python tests/flood_client.py SERVICE KIND COUNT``, ``KIND`` one of ``trigger`` (a
std_srvs/Trigger such as /cocpg/reset_phase) or ``get_parameters`` (rcl_interfaces
GetParameters, asking for ``omega``).  The calls go out without waiting for answers, evenly
over one second; then it waits up to ``WAIT_S`` for the answers and prints one JSON line:
``{"sent": n, "answered": m, "seconds": s}``.
"""

import json
import sys
import time

from rcl_interfaces.srv import GetParameters
import rclpy
from rclpy.qos import qos_profile_parameters
from std_srvs.srv import Trigger

WAIT_S = 30.0


def main(argv):
    service, kind, count = argv[0], argv[1], int(argv[2])
    rclpy.init()
    node = rclpy.create_node('flood_client')
    srv_type = Trigger if kind == 'trigger' else GetParameters
    # A deep response queue: with the default (keep last 10) this client would lose answers.
    client = node.create_client(srv_type, service, qos_profile=qos_profile_parameters)
    if not client.wait_for_service(timeout_sec=20.0):
        print(json.dumps({'error': f'{service} not available'}))
        return 1
    print('ready', flush=True)
    futures = []
    t0 = time.monotonic()
    for i in range(count):
        req = srv_type.Request()
        if kind == 'get_parameters':
            req.names = ['omega']
        futures.append(client.call_async(req))
        rclpy.spin_once(node, timeout_sec=0.0)
        ahead = t0 + (i + 1) / count - time.monotonic()
        if ahead > 0:
            time.sleep(ahead)
    t_end = time.monotonic() + WAIT_S
    while time.monotonic() < t_end and not all(f.done() for f in futures):
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps({'sent': count, 'answered': sum(f.done() for f in futures),
                      'seconds': time.monotonic() - t0}), flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
