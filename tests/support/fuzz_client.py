"""
A fuzzing client of cocpg_node, run as a process of its own by the hardening tests.

``python tests/support/fuzz_client.py params|services --seed S --count N --out FILE.json``

``params`` sends ``N`` random parameter requests to ``/cocpg``: single and several
parameters, plain and atomic, some in bursts without waiting; names known, read-only and
unknown; values of the right and wrong types, NaN, infinities, huge and tiny numbers, empty
and wrong-length arrays, and parameter types that do not exist.  ``services`` calls
``~/perturb``, ``~/reset_phase`` and ``~/enable`` in bursts and in every order of the four
calls, and sets the ``perturbation`` pulse to huge values in between.  Valid limits are
drawn below the defaults, so that the test can check every sample against the default
limits; the node takes those that narrow the limits in force and refuses the others (live
changes may only narrow them, docs/SAFETY.md), so both outcomes are fuzzed.  Every request
and its answer go to ``FILE.json``; the seed makes the run repeatable.
"""

import argparse
import itertools
import json
import math
import sys
import time

from cocpg_core.params import PARAM_SPECS, SHAPE_NAMES
from cocpg_core.reference import DEFAULT_LIMITS
import numpy as np
from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters, SetParametersAtomically
import rclpy
from rclpy.qos import qos_profile_parameters
from std_srvs.srv import SetBool, Trigger

NODE = '/cocpg'
SPECS = {s.name: s for s in PARAM_SPECS}
ARRAYS = ('max_velocity', 'max_acceleration', 'position_limits', 'standing_pose',
          'perturbation')
READ_ONLY = ('rate_hz', 'joint_names', 'realtime_priority', 'start_enabled',
             'publish_forward_command')
UNKNOWN = ('omgea', '', 'Omega', 'omega ', 'max_velocity.x', 'x' * 300, 'ü', '/cocpg/omega',
           'qos_overrides./cocpg/reference.publisher.depth')
SPECIAL = (math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -5e-324, 0.0, -0.0,
           1e-300, 2.0 ** 63)
TIMEOUT_S = 30.0
SETTLE_S = 1.0


def _value(kind, v):
    """Return a ParameterValue of ``kind`` (a ParameterType constant) holding ``v``."""
    field = {ParameterType.PARAMETER_BOOL: 'bool_value',
             ParameterType.PARAMETER_INTEGER: 'integer_value',
             ParameterType.PARAMETER_DOUBLE: 'double_value',
             ParameterType.PARAMETER_STRING: 'string_value',
             ParameterType.PARAMETER_BYTE_ARRAY: 'byte_array_value',
             ParameterType.PARAMETER_BOOL_ARRAY: 'bool_array_value',
             ParameterType.PARAMETER_INTEGER_ARRAY: 'integer_array_value',
             ParameterType.PARAMETER_DOUBLE_ARRAY: 'double_array_value',
             ParameterType.PARAMETER_STRING_ARRAY: 'string_array_value'}.get(kind)
    pv = ParameterValue(type=kind)
    if field is not None:
        setattr(pv, field, v)
    return pv


def _wrong_type(rng):
    kinds = [(ParameterType.PARAMETER_BOOL, True), (ParameterType.PARAMETER_STRING, 'fast'),
             (ParameterType.PARAMETER_STRING, ''),
             (ParameterType.PARAMETER_BYTE_ARRAY, [b'\x01', b'\xff']),
             (ParameterType.PARAMETER_BOOL_ARRAY, [True] * 4),
             (ParameterType.PARAMETER_STRING_ARRAY, ['a', 'b', 'c', 'd']),
             (ParameterType.PARAMETER_NOT_SET, None),
             (int(rng.integers(10, 256)), None)]  # not a parameter type at all
    kind, v = kinds[rng.integers(len(kinds))]
    return _value(kind, v)


def _special(rng):
    return float(SPECIAL[rng.integers(len(SPECIAL))])


def _valid_array(rng, name):
    lim = DEFAULT_LIMITS
    if name == 'max_velocity':
        return [float(rng.uniform(0.01, v)) for v in lim.max_velocity]
    if name == 'max_acceleration':
        return [float(rng.uniform(0.1, a)) for a in lim.max_acceleration]
    if name == 'position_limits':  # narrowed, often leaving out the standing pose
        out = []
        for lo, hi in zip(lim.lower, lim.upper):
            mid = 0.5 * (lo + hi)
            out += [float(rng.uniform(lo, mid)), float(rng.uniform(mid, hi))]
        return out
    if name == 'standing_pose':
        return [float(v) for v in rng.uniform(-10.0, 20.0, 4)]
    return [float(v) for v in rng.uniform(-50.0, 50.0, 4)]  # perturbation


def _array_value(rng, name):
    n = 8 if name == 'position_limits' else 4
    r = rng.random()
    if r < 0.35:
        return _value(ParameterType.PARAMETER_DOUBLE_ARRAY, _valid_array(rng, name))
    if r < 0.55:
        v = _valid_array(rng, name)
        v[rng.integers(n)] = _special(rng)
        return _value(ParameterType.PARAMETER_DOUBLE_ARRAY, v)
    if r < 0.65:  # the wrong length
        length = int(rng.choice([m for m in range(13) if m != n]))
        return _value(ParameterType.PARAMETER_DOUBLE_ARRAY,
                      [float(x) for x in rng.uniform(-1.0, 1.0, length)])
    if r < 0.75:  # whole numbers: narrower speed limits, or rejected (ranges, lower < upper)
        hi = 8 if name in ('max_velocity', 'max_acceleration') else 200
        lo = 0 if name == 'position_limits' else -3
        ints = [int(x) for x in rng.integers(lo, hi, n)]
        if name == 'position_limits':
            ints = [0 if rng.random() < 0.5 else 200 for _ in range(n)]
        return _value(ParameterType.PARAMETER_INTEGER_ARRAY, ints)
    if r < 0.85:
        return _value(ParameterType.PARAMETER_DOUBLE_ARRAY, [_special(rng) for _ in range(n)])
    return _wrong_type(rng)


def _scalar_value(rng, name):
    lo, hi = (0.05, 10.0) if name == 'transition_time' else (SPECS[name].low, SPECS[name].high)
    r = rng.random()
    if name in SHAPE_NAMES:
        # A new shape costs a calibration of up to seconds: two shapes only (b and 1.1 b).
        if r < 0.25 and name == 'b':
            return _value(ParameterType.PARAMETER_DOUBLE,
                          SPECS['b'].default * (1.1 if rng.random() < 0.5 else 1.0))
        r = 0.3 + 0.7 * r
    if r < 0.3:
        return _value(ParameterType.PARAMETER_DOUBLE, float(rng.uniform(lo, hi)))
    if r < 0.55:
        return _value(ParameterType.PARAMETER_DOUBLE, _special(rng))
    if r < 0.7:
        span = hi - lo
        return _value(ParameterType.PARAMETER_DOUBLE,
                      float(hi + span * rng.uniform(1e-9, 10.0) if rng.random() < 0.5
                            else lo - span * rng.uniform(1e-9, 10.0)))
    if r < 0.8:
        return _value(ParameterType.PARAMETER_INTEGER,
                      int(rng.choice([0, 1, -1, 2, 2 ** 62, -2 ** 62])))
    return _wrong_type(rng)


def random_parameter(rng):
    """Return a random ParameterMsg (see the module docstring)."""
    r = rng.random()
    if r < 0.45:
        name = str(rng.choice([s.name for s in PARAM_SPECS] + ['transition_time']))
        return ParameterMsg(name=name, value=_scalar_value(rng, name))
    if r < 0.75:
        name = str(rng.choice(ARRAYS))
        return ParameterMsg(name=name, value=_array_value(rng, name))
    if r < 0.85:
        name = str(rng.choice(READ_ONLY + ('use_sim_time',)))
        v = _value(ParameterType.PARAMETER_BOOL, bool(rng.random() < 0.5)) if (
            name == 'use_sim_time' and rng.random() < 0.5) else _wrong_type(rng)
        if name == 'rate_hz' and rng.random() < 0.5:
            v = _value(ParameterType.PARAMETER_INTEGER, int(rng.integers(1, 5000)))
        return ParameterMsg(name=name, value=v)
    name = str(rng.choice(UNKNOWN))
    return ParameterMsg(name=name, value=_value(ParameterType.PARAMETER_DOUBLE, 1.0))


def _describe(msg):
    pv = msg.value
    value = None
    for field in ('double_value', 'integer_value', 'bool_value', 'string_value'):
        if pv.type == {'double_value': 3, 'integer_value': 2, 'bool_value': 1,
                       'string_value': 4}[field]:
            value = getattr(pv, field)
    if pv.type in (7, 8):
        value = list(pv.integer_array_value if pv.type == 7 else pv.double_array_value)
    if isinstance(value, float) and not math.isfinite(value):
        value = repr(value)
    if isinstance(value, list):
        value = [repr(x) if isinstance(x, float) and not math.isfinite(x) else x
                 for x in value]
    return {'name': msg.name[:40], 'type': int(pv.type), 'value': value}


class Client:
    """One rclpy node with the service clients; ``wait`` spins until futures are done."""

    def __init__(self, name):
        rclpy.init()
        self.node = rclpy.create_node(name)
        # Deep response queues: a burst's answers must not overwrite each other here.  With
        # the default depth of 10, answers the node had sent (its log showed each request
        # handled) never arrived while the other fuzzing client was busy (CI, and here about
        # 1 run in 8; none in 20 runs with these).  Our reading: with rmw_fastrtps a
        # client's response reader also holds the other clients' answers until taken.
        deep = qos_profile_parameters
        self.set = self.node.create_client(SetParameters, f'{NODE}/set_parameters',
                                           qos_profile=deep)
        self.set_atomic = self.node.create_client(SetParametersAtomically,
                                                  f'{NODE}/set_parameters_atomically',
                                                  qos_profile=deep)
        self.trigger = {s: self.node.create_client(Trigger, f'{NODE}/{s}', qos_profile=deep)
                        for s in ('perturb', 'reset_phase')}
        self.enable = self.node.create_client(SetBool, f'{NODE}/enable', qos_profile=deep)
        for c in (self.set, self.set_atomic, self.enable, *self.trigger.values()):
            if not c.wait_for_service(timeout_sec=TIMEOUT_S):
                raise SystemExit(f'fuzz_client: {c.srv_name} not available')
        # wait_for_service sees the request reader; the node's response writer may not have
        # matched our response reader yet, and a response sent before that is lost (a known
        # DDS race, ros2/rmw_fastrtps#390).  Let discovery settle first.
        t_end = time.monotonic() + SETTLE_S
        while time.monotonic() < t_end:
            rclpy.spin_once(self.node, timeout_sec=0.05)
        self.sent = 0

    def wait(self, futures, what=()):
        t_end = time.monotonic() + TIMEOUT_S
        while not all(f.done() for f in futures):
            if time.monotonic() > t_end:
                late = [w for f, w in zip(futures, what) if not f.done()]
                raise SystemExit(f'fuzz_client: no answer within {TIMEOUT_S:g} s to '
                                 f'{len([f for f in futures if not f.done()])} of '
                                 f'{len(futures)} requests (after {self.sent} sent): {late}')
            rclpy.spin_once(self.node, timeout_sec=0.05)
        return [f.result() for f in futures]

    def close(self):
        self.node.destroy_node()
        rclpy.shutdown()


def fuzz_params(client, rng, count):
    """Send ``count`` random parameter requests; return the log entries."""
    log = []
    sent = 0
    while sent < count:
        burst = int(rng.integers(2, 9)) if rng.random() < 0.2 else 1
        pending = []
        for _ in range(min(burst, count - sent)):
            params = [random_parameter(rng) for _ in range(int(rng.integers(1, 5)))]
            atomic = bool(rng.random() < 0.4)
            if atomic:
                fut = client.set_atomic.call_async(
                    SetParametersAtomically.Request(parameters=params))
            else:
                fut = client.set.call_async(SetParameters.Request(parameters=params))
            pending.append((params, atomic, fut))
            sent += 1
            client.sent += 1
        what = [[_describe(m) for m in p[0]] for p in pending]
        for (params, atomic, fut), res in zip(pending, client.wait([p[2] for p in pending],
                                                                   what)):
            results = [res.result] if atomic else list(res.results)
            log.append({'kind': 'atomic' if atomic else 'set', 'burst': burst,
                        'params': [_describe(p) for p in params],
                        'results': [{'successful': bool(r.successful), 'reason': r.reason}
                                    for r in results]})
    return log


def _call(client, what):
    if what == 'enable_true':
        return client.enable.call_async(SetBool.Request(data=True))
    if what == 'enable_false':
        return client.enable.call_async(SetBool.Request(data=False))
    return client.trigger[what].call_async(Trigger.Request())


def fuzz_services(client, rng, count):
    """Call the services in every order and in random bursts; return the log entries."""
    log = []
    calls = ('perturb', 'reset_phase', 'enable_true', 'enable_false')
    orders = list(itertools.permutations(calls))
    rng.shuffle(orders)
    plans = [list(o) for o in orders]
    while sum(len(p) for p in plans) < count:
        plans.append([str(c) for c in rng.choice(calls, int(rng.integers(2, 21)))])
    for i, plan in enumerate(plans):
        if i % 3 == 0:  # a new pulse between plans: huge (up to the +-50 allowed) or invalid
            pulse = [float(v) for v in rng.uniform(-50.0, 50.0, 4)]
            if rng.random() < 0.3:
                pulse[int(rng.integers(4))] = float(rng.choice([60.0, -1e9, math.nan]))
            msg = ParameterMsg(name='perturbation',
                               value=_value(ParameterType.PARAMETER_DOUBLE_ARRAY, pulse))
            res = client.wait([client.set.call_async(SetParameters.Request(
                parameters=[msg]))])[0].results[0]
            log.append({'kind': 'pulse', 'params': [_describe(msg)], 'results': [
                {'successful': bool(res.successful), 'reason': res.reason}]})
        futures = [_call(client, c) for c in plan]  # a burst: nothing waited for in between
        client.sent += len(futures)
        for c, res in zip(plan, client.wait(futures)):
            log.append({'kind': 'service', 'call': c, 'plan': i,
                        'results': [{'successful': bool(res.success), 'reason': res.message}]})
        if rng.random() < 0.3:
            time.sleep(float(rng.uniform(0.0, 0.3)))
    return log


def main(argv=None):
    """Run one fuzzing client; write its log as JSON."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('mode', choices=('params', 'services'))
    ap.add_argument('--seed', type=int, required=True)
    ap.add_argument('--count', type=int, default=300)
    ap.add_argument('--out', required=True)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    client = Client(f'fuzz_{args.mode}_{args.seed}')
    t0 = time.monotonic()
    try:
        fuzz = fuzz_params if args.mode == 'params' else fuzz_services
        log = fuzz(client, rng, args.count)
    finally:
        client.close()
    with open(args.out, 'w') as f:
        json.dump({'seed': args.seed, 'mode': args.mode, 'seconds': time.monotonic() - t0,
                   'log': log}, f)
    print(f'fuzz_client {args.mode} seed {args.seed}: {len(log)} requests in '
          f'{time.monotonic() - t0:.1f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
