"""
daq_node: a simulated potentiometer and DAQ that replays recorded gait from a bag.

``ros2 run cocpg_ros daq_node --ros-args -p bag:=bags/gaitprint_healthy_young``

It samples the recording at ``rate_hz`` (default 1000, as the paper's dSPACE DS1103 did) by
linear interpolation, at ``speed`` times real time, from ``start_offset`` seconds into it,
looping if ``loop``; passes each angle through the sensor chain (potentiometer: volts =
``pot_offset + pot_gain * angle``; latency; white noise; an ADC of ``adc_bits`` over
``[adc_min, adc_max]`` volts that clips and quantises), converts back to an angle, and
publishes ``sensor_msgs/JointState`` on ``/daq/joint_states`` (rad) and the heel contacts
(``std_msgs/UInt8MultiArray`` ``[right, left]``) on ``/daq/heel_contact``.  ``~/restart``
(``std_srvs/Trigger``) starts the replay again at ``start_offset``.  A bag that is missing,
damaged, empty, of the wrong type or without the joints stops the node at once with a
message naming the file and what is wrong (exit status 1).
"""

import bisect
import math
import os
import threading

from cocpg_ros import packed
from cocpg_ros.fixed_rate import FixedRateLoop, run_node
from cocpg_ros.gait_io import CONTACT_TOPIC, GaitDataError, JOINT_TOPIC, JOINTS, read_bag
from cocpg_ros.ros_params import descriptor as _d
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import MultiArrayDimension, UInt8MultiArray
from std_srvs.srv import Trigger

NODE_NAME = 'daq'
LIVE = ('loop', 'speed', 'start_offset', 'latency', 'noise_std', 'pot_gain', 'pot_offset')
DEFAULT_BAG = 'gaitprint_healthy_young'
NOISE_BLOCK = 256  # samples of noise drawn at once by SensorChain.measure_into


def default_bag() -> str:
    """Return the shipped GaitPrint bag: from the installed share, else from the source tree."""
    try:
        from ament_index_python.packages import get_package_share_directory
        path = os.path.join(get_package_share_directory('cocpg_ros'), 'bags', DEFAULT_BAG)
        if os.path.isdir(path):
            return path
    except Exception:  # noqa: B902 - not installed with colcon: use the source tree
        pass
    return os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'bags',
                        DEFAULT_BAG)


class SensorChain:
    """
    Angle (rad) -> potentiometer volts -> noise -> ADC (clip, quantise) -> angle (rad).

    Vectorised over joints; ``rng`` draws the white noise (seeded, so runs repeat).
    """

    def __init__(self, gain, offset, bits, vmin, vmax, noise_std, seed=0):
        if not gain > 0.0 or not vmax > vmin or not 1 <= bits <= 32 or noise_std < 0.0:
            raise ValueError('sensor chain needs pot_gain > 0, adc_max > adc_min, '
                             'adc_bits in 1..32 and noise_std >= 0')
        self.gain, self.offset = float(gain), float(offset)
        self.vmin, self.vmax = float(vmin), float(vmax)
        self.lsb = (self.vmax - self.vmin) / (2 ** int(bits) - 1)
        self.noise_std = float(noise_std)
        self.rng = np.random.default_rng(seed)
        self._noise = None  # noise drawn ahead for measure_into, and where it is used up to
        self._noise_at = 0

    def angle_range(self):
        """Return the angles (rad) the ADC can represent without clipping."""
        return ((self.vmin - self.offset) / self.gain, (self.vmax - self.offset) / self.gain)

    def measure(self, angles):
        """Return what the chain reports for the true ``angles`` (rad, array)."""
        v = self.offset + self.gain * np.asarray(angles, float)
        if self.noise_std > 0.0:
            v = v + self.rng.normal(0.0, self.noise_std, v.shape)
        v = np.clip(v, self.vmin, self.vmax)
        code = np.round((v - self.vmin) / self.lsb)
        return (self.vmin + code * self.lsb - self.offset) / self.gain

    def measure_into(self, angles, out) -> None:
        """
        Write what the chain reports for ``angles`` (a few floats, rad) into ``out``.

        The same arithmetic as :meth:`measure` in plain floats (no numpy call per sample:
        a fifth of its cost for 4 joints), and the same noise: drawn from ``rng`` in blocks
        of ``NOISE_BLOCK`` samples, which numpy's generator fills in the same order as one
        draw per sample (``test_daq_node``: bit for bit equal).
        """
        n = len(angles)
        noise = None
        if self.noise_std > 0.0:
            block = self._noise
            if block is None or self._noise_at + n > len(block):
                block = self._noise = self.rng.normal(
                    0.0, self.noise_std, NOISE_BLOCK * n).tolist()
                self._noise_at = 0
            noise, at = block, self._noise_at
            self._noise_at = at + n
        offset, gain, vmin, vmax, lsb = self.offset, self.gain, self.vmin, self.vmax, self.lsb
        for j in range(n):
            v = offset + gain * angles[j]
            if noise is not None:
                v = v + noise[at + j]
            v = vmax if v > vmax else (vmin if v < vmin else v)
            out[j] = (vmin + round((v - vmin) / lsb) * lsb - offset) / gain


class DaqNode(Node):
    """The simulated DAQ; ``**kwargs`` go to ``rclpy.node.Node``."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        d = self.declare_parameter
        d('bag', '', _d('rosbag2 folder to replay (default: the shipped GaitPrint walk); '
                        'read-only', read_only=True))
        d('rate_hz', 1000, _d('samples per second (Hz); read-only', 1, 10000, True, True))
        d('joint_names', list(JOINTS), _d('joints to replay, in the generator order; '
                                          'read-only', read_only=True))
        d('loop', True, _d('start again at start_offset when the recording ends'))
        d('speed', 1.0, _d('time scale of the replay: 1.2 plays it 20 % faster; live: the '
                           'replay goes on from where it is at the new speed', 0.1, 5.0))
        d('start_offset', 0.0, _d('where the replay starts in the recording (s); applies at '
                                  'start and on ~/restart', 0.0, 1e6))
        d('pot_gain', 1.6, _d('potentiometer gain (V/rad)', 1e-3, 1e3))
        d('pot_offset', 0.0, _d('potentiometer output at angle 0 (V)', -100.0, 100.0))
        d('adc_bits', 16, _d('ADC resolution (bits)', 1, 32, True, True))
        d('adc_min', -10.0, _d('ADC input range, lower end (V); read-only', -100.0, 100.0,
                               read_only=True))
        d('adc_max', 10.0, _d('ADC input range, upper end (V); read-only', -100.0, 100.0,
                              read_only=True))
        d('noise_std', 0.001, _d('white noise on the potentiometer voltage (V, standard '
                                 'deviation)', 0.0, 10.0))
        d('latency', 0.0, _d('sensor latency (s): each sample shows the angle this long '
                             'before its stamp', 0.0, 1.0))
        d('seed', 0, _d('seed of the noise; read-only', 0, 2 ** 31 - 1, True, True))
        d('realtime_priority', 0, _d('SCHED_FIFO priority of the sample thread (0 = off); '
                                     'read-only', 0, 98, True, True))
        p = {name: self.get_parameter(name).value for name in (
            'bag', 'rate_hz', 'joint_names', 'pot_gain', 'pot_offset', 'adc_bits', 'adc_min',
            'adc_max', 'noise_std', 'seed', 'realtime_priority')}
        self.bag = p['bag'] or default_bag()
        self.joint_names = list(p['joint_names'])
        self.rec = read_bag(self.bag, self.joint_names)  # GaitDataError: stops the node
        self.chain = SensorChain(p['pot_gain'], p['pot_offset'], p['adc_bits'], p['adc_min'],
                                 p['adc_max'], p['noise_std'], p['seed'])
        lo, hi = self.chain.angle_range()
        rad = np.radians(self.rec.angles)
        if rad.min() < lo or rad.max() > hi:
            self.get_logger().warning(
                f'the recording spans {rad.min():.3f}..{rad.max():.3f} rad but the ADC '
                f'covers {lo:.4g}..{hi:.4g} rad: samples outside will clip')
        self._t = self.rec.t
        self._rad = rad
        self._contacts = self.rec.contacts
        # The sample path works on plain Python lists: a numpy call on 4 numbers
        # costs more than the arithmetic.
        self._t_list = self._t.tolist()
        self._rad_rows = [tuple(r) for r in rad.tolist()]
        self._contact_rows = (None if self._contacts is None else
                              [(int(a), int(b)) for a, b in self._contacts.tolist()])
        self._i = 0  # interval of the last sample: the next is almost always in it or after
        self._true = [0.0] * len(self.joint_names)
        self._lock = threading.Lock()
        self._start_ns = None  # stamp at which the replay (re)started or the speed changed
        self._tau0 = 0.0  # recording time (s) shown at _start_ns, latency aside
        self._last_ns = None  # stamp of the last sample
        self._restarted = threading.Event()
        self.finished = False
        self._live = {n: self.get_parameter(n).value for n in LIVE}
        self.add_on_set_parameters_callback(self._on_set)
        self.add_post_set_parameters_callback(self._post_set)
        # Reliable, depth 10: like the generator's output.
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._pub = self.create_publisher(JointState, JOINT_TOPIC, qos)
        self._pub_contact = None
        if self._contacts is not None:
            self._pub_contact = self.create_publisher(UInt8MultiArray, CONTACT_TOPIC, qos)
        self.create_service(Trigger, '~/restart', self._srv_restart)
        self._pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_timer(1.0, self._publish_diagnostics)
        # Published as pre-serialized bytes (cocpg_ros/packed.py): an exact CDR template whose
        # stamp and positions each sample rewrites.
        self._packed = packed.joint_state(self.joint_names, velocity=False)
        self._cmsg = UInt8MultiArray()
        self._cmsg.layout.dim = [MultiArrayDimension(label='right,left', size=2, stride=2)]
        self._cmsg.data = [0, 0]
        self._measured = [0.0] * len(self.joint_names)  # the measured angles of a sample
        self._sampler = FixedRateLoop(self, int(p['rate_hz']), self._publish_sample,
                                      'daq_loop', int(p['realtime_priority']))
        self.get_logger().info(
            f'replaying {self.bag}: {len(self._t)} samples over {self._t[-1]:.2f} s at '
            f'{p["rate_hz"]} Hz')

    def _on_set(self, params):
        from rcl_interfaces.msg import SetParametersResult
        for prm in params:
            if prm.name in ('speed', 'start_offset', 'latency', 'noise_std', 'pot_gain',
                            'pot_offset') and not math.isfinite(float(prm.value)):
                return SetParametersResult(successful=False, reason=f'{prm.name} must be '
                                           'finite')
            if prm.name == 'start_offset' and float(prm.value) >= self._t[-1]:
                return SetParametersResult(successful=False, reason=(
                    f'start_offset must be below the recording length {self._t[-1]:g} s'))
        return SetParametersResult(successful=True)

    def _post_set(self, params):
        with self._lock:
            for prm in params:
                if prm.name == 'speed' and self._start_ns is not None and (
                        self._last_ns is not None):
                    # Re-anchor so the replay goes on from where it is, at the new speed,
                    # instead of jumping to where the new speed would have taken it.
                    lv = self._live
                    tau = lv['speed'] * (self._last_ns - self._start_ns) * 1e-9 + self._tau0
                    self._start_ns, self._tau0 = self._last_ns, tau
                if prm.name in LIVE:
                    self._live[prm.name] = prm.value
            if any(prm.name in ('pot_gain', 'pot_offset', 'noise_std') for prm in params):
                lv = self._live
                self.chain = SensorChain(lv['pot_gain'], lv['pot_offset'],
                                         self.get_parameter('adc_bits').value,
                                         self.get_parameter('adc_min').value,
                                         self.get_parameter('adc_max').value, lv['noise_std'],
                                         self.get_parameter('seed').value)

    def replay_time(self, stamp_ns: int) -> float:
        """Return the time in the recording (s) that the sample stamped ``stamp_ns`` shows."""
        lv = self._live
        tau = self._tau0 + lv['speed'] * ((stamp_ns - self._start_ns) * 1e-9 - lv['latency'])
        return max(tau, 0.0)

    def _publish_sample(self, stamp_ns: int):
        with self._lock:
            if self._start_ns is None:  # start, or ~/restart: this sample is the first
                self._start_ns = stamp_ns
                self._tau0 = self._live['start_offset']
                self._restarted.set()
            self._last_ns = stamp_ns
            tau = self.replay_time(stamp_ns)
            end = self._t[-1]
            if tau > end:
                if not self._live['loop']:
                    if not self.finished:
                        self.finished = True
                        self.get_logger().info('end of the recording (loop is false)')
                    return
                tau %= end
        t = self._t_list
        i = self._i
        if not t[i] <= tau < t[i + 1]:
            i = self._i = min(max(bisect.bisect_right(t, tau) - 1, 0), len(t) - 2)
        t_i = t[i]
        w = (tau - t_i) / (t[i + 1] - t_i)
        r0, r1 = self._rad_rows[i], self._rad_rows[i + 1]
        true = self._true
        for j in range(len(true)):
            true[j] = (1.0 - w) * r0[j] + w * r1[j]
        measured = self._measured
        self.chain.measure_into(true, measured)
        self._pub.publish(self._packed.pack(stamp_ns, position=measured))
        if self._pub_contact is not None:
            contact = self._cmsg.data
            contact[0], contact[1] = self._contact_rows[i]  # zero-order hold
            self._pub_contact.publish(self._cmsg)

    def _srv_restart(self, request, response):
        with self._lock:
            # The next sample restarts the replay at start_offset; its stamp is reported.
            self._restarted.clear()
            self._start_ns = None
            self.finished = False
            offset = self._live['start_offset']
        if not self._restarted.wait(timeout=1.0):
            response.success = False
            response.message = 'the sample loop did not run within 1 s'
            return response
        stamp = self._start_ns
        response.success = True
        response.message = (f'replay restarts at {offset:g} s of the recording from stamp '
                            f'{stamp} ns')
        return response

    def _publish_diagnostics(self):
        level, problems, values = self._sampler.health()
        message = 'end of the recording (loop is false)' if self.finished else 'replaying'
        if problems:
            message = '; '.join(problems)
        values.update({'bag': self.bag, 'speed': str(self._live['speed']),
                       'loop': str(self._live['loop'])})
        status = DiagnosticStatus(level=level, name=f'{self.get_name()}: gait replay',
                                  message=message, hardware_id=self.get_fully_qualified_name(),
                                  values=[KeyValue(key=k, value=v) for k, v in values.items()])
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._pub_diag.publish(arr)

    def start(self):
        """Start the sample thread."""
        self._sampler.start()

    def stop(self):
        """Stop the sample thread."""
        self._sampler.stop()


def main(args=None):
    """Run the DAQ until Ctrl-C; exit 1 with a one-line message on a bad bag or setting."""
    return run_node(DaqNode, 'daq_node', (GaitDataError, ValueError), args)


if __name__ == '__main__':
    from cocpg_ros.stop_signals import exit_now
    exit_now(main())  # the node has stopped: no finalization to wait for
