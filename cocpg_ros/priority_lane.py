"""
The priority lane: a node's safety services, served by an executor thread of their own.

A node's executor runs its callbacks one at a time, so a stop queued behind slow work (a
parameter set that calibrates a new shape, seconds; a flood of other calls) waits for all
of it.  :class:`PriorityLane` serves the services it is given on a hidden helper node
(``_<node name>_priority``, same namespace, same context; it takes no command-line
arguments) spun by a :class:`~rclpy.executors.SingleThreadedExecutor` in a daemon thread of
its own; the service keeps the main node's name (``~/enable`` resolved by the main node,
remappings included), so clients see no difference.  Whatever the main executor does, the
lane answers.

Each wake-up takes every request that is waiting, not one: ``handler(requests)`` gets them
in arrival order and returns one response each, so a flood of calls from one client costs
one batch, and a call from another client that arrives in the middle waits for that batch
only (``MAX_BATCH`` requests at most).  The handler runs on the lane's thread: it must be
thread-safe with respect to the main executor (``cocpg_node`` hands every change of the
reference to the sample thread, cocpg_ros/handoff.py).
"""

import threading
from typing import Callable, List

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import qos_profile_parameters

LANE_NAME = '_{}_priority'
SPIN_PERIOD_S = 0.05  # the lane's thread checks this often whether it should stop (s)
MAX_BATCH = 256  # requests taken per wake-up at most


class PriorityLane:
    """Services of ``node`` served on a thread and a helper node of their own."""

    def __init__(self, node):
        self._main = node
        self.node = rclpy.create_node(
            LANE_NAME.format(node.get_name()), namespace=node.get_namespace(),
            context=node.context, use_global_arguments=False, enable_rosout=False,
            start_parameter_services=False)
        self._executor = SingleThreadedExecutor(context=node.context)
        self._executor.add_node(self.node)
        self._running = False
        self._thread = None
        self.batches = 0  # wake-ups that served requests
        self.served = 0  # requests answered
        self.largest_batch = 0
        self.errors = 0

    def add_service(self, srv_type, name: str, handler: Callable[[List], List]) -> str:
        """
        Serve ``name`` (resolved by the main node: ``~/enable`` is its own) with ``handler``.

        ``handler(requests)`` returns the list of responses, one per request, in order.
        Returns the service's full name.
        """
        full = self._main.resolve_service_name(name)
        srv = None

        def first(request, response):
            batch = [(request, None)]
            take = srv.handle.service_take_request
            while len(batch) < MAX_BATCH:
                with srv.handle:
                    got = take(srv_type.Request)
                if got is None or got[1] is None:
                    break
                batch.append(got)
            try:
                responses = handler([r for r, _ in batch])
            except Exception as e:  # noqa: B902 - every caller gets an answer
                self.errors += 1
                responses = []
                for _ in batch:
                    resp = srv_type.Response()
                    if hasattr(resp, 'message'):
                        resp.message = f'not applied: {e!r}'
                    responses.append(resp)
            for (_, header), resp in zip(batch[1:], responses[1:]):
                srv.send_response(resp, header)
            self.batches += 1
            self.served += len(batch)
            self.largest_batch = max(self.largest_batch, len(batch))
            return responses[0]

        # Queue as deep as the parameter services' (a burst is taken, not lost).
        srv = self.node.create_service(srv_type, full, first,
                                       qos_profile=qos_profile_parameters)
        return full

    def start(self) -> None:
        """Start serving (again: nothing)."""
        if self._running:
            return
        self._running = True
        self._thread = threading.Thread(target=self._spin, name='priority_lane', daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while self._running and self._executor.context.ok():
            try:
                self._executor.spin_once(timeout_sec=SPIN_PERIOD_S)
            except Exception:  # noqa: B902 - the lane outlives any one callback
                if not self._executor.context.ok():
                    return
                self.errors += 1

    def stop(self) -> None:
        """Stop serving and destroy the helper node."""
        self._running = False
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=1.0)
        self._thread = None
        if self.node is not None:
            self._executor.remove_node(self.node)
            self._executor.shutdown(timeout_sec=0.1)
            self.node.destroy_node()
            self.node = None
