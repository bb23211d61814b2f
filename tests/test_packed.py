"""Pre-serialized messages (cocpg_ros/packed.py): exact CDR that rclpy and rosbags read back."""

import math

from cocpg_ros import packed
import pytest
from rclpy.serialization import deserialize_message
from rosbags.typesys import get_typestore, Stores
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray

NAMES = ['right_hip', 'left_hip', 'right_knee', 'left_knee']
STORE = get_typestore(Stores.ROS2_JAZZY)


def _rosbags(raw, typename):
    """Read ``raw`` with rosbags (strict about the size) and serialize it again."""
    msg = STORE.deserialize_cdr(raw, typename)
    assert bytes(STORE.serialize_cdr(msg, typename)) == raw  # exact: length and padding
    return msg


@pytest.mark.parametrize('stamp_ns', [0, 1, 999_999_999, 1_797_411_025_442_182_648])
def test_joint_state_bytes_read_back_the_same_with_rclpy_and_rosbags(stamp_ns):
    p = packed.joint_state(NAMES)
    pos, vel = (0.1, -0.2, 0.3, 1e-300), (1.0, -2.5, math.pi, -4.0)
    raw = p.pack(stamp_ns, position=pos, velocity=vel)
    for back in (deserialize_message(raw, JointState),
                 _rosbags(raw, 'sensor_msgs/msg/JointState')):
        assert list(back.name) == NAMES and list(back.position) == list(pos)
        assert list(back.velocity) == list(vel) and len(back.effort) == 0
        assert (back.header.stamp.sec, back.header.stamp.nanosec) == divmod(
            stamp_ns, 1_000_000_000)
        assert back.header.frame_id == ''


def test_each_pack_rewrites_only_its_own_numbers():
    p = packed.joint_state(NAMES, velocity=False)
    first = _rosbags(p.pack(5, position=(1.0, 2.0, 3.0, 4.0)), 'sensor_msgs/msg/JointState')
    second = deserialize_message(p.pack(7, position=(5.0, 6.0, 7.0, 8.0)), JointState)
    assert list(first.position) == [1.0, 2.0, 3.0, 4.0] and first.header.stamp.nanosec == 5
    assert list(second.position) == [5.0, 6.0, 7.0, 8.0] and second.header.stamp.nanosec == 7
    assert len(second.velocity) == 0 and len(second.effort) == 0


def test_float64_and_float64_array():
    raw = packed.float64().pack(data=(0.37,))
    assert deserialize_message(raw, Float64).data == 0.37
    assert _rosbags(raw, 'std_msgs/msg/Float64').data == 0.37
    raw = packed.float64_array(4).pack(data=(1.0, 2.0, 3.0, 4.0))
    assert list(deserialize_message(raw, Float64MultiArray).data) == [1.0, 2.0, 3.0, 4.0]
    assert list(_rosbags(raw, 'std_msgs/msg/Float64MultiArray').data) == [1.0, 2.0, 3.0, 4.0]


def test_names_of_any_length_and_count():
    names = ['a', 'hip_with_a_long_name_x', 'k']
    p = packed.joint_state(names)
    got = deserialize_message(p.pack(3, position=(1.0, 2.0, 3.0), velocity=(4.0, 5.0, 6.0)),
                              JointState)
    assert list(got.name) == names and list(got.velocity) == [4.0, 5.0, 6.0]


def test_a_wrong_number_of_values_raises():
    p = packed.joint_state(NAMES)
    with pytest.raises(Exception):
        p.pack(0, position=(1.0, 2.0))


def test_the_joint_state_reader_gives_what_rclpy_wrote_for_any_layout():
    import random
    from rclpy.serialization import serialize_message
    rng = random.Random(20261216)
    for _ in range(300):
        m = JointState()
        m.header.frame_id = 'f' * rng.randrange(0, 9)
        m.header.stamp.sec, m.header.stamp.nanosec = rng.randrange(2 ** 31), rng.randrange(10 ** 9)
        k = rng.randrange(0, 7)
        m.name = [''.join(rng.choice('abxyz_') for _ in range(rng.randrange(0, 12)))
                  for _ in range(k)]
        m.position = [rng.uniform(-3.0, 3.0) for _ in range(rng.choice([0, k, k + 1]))]
        m.velocity = [1.0] * rng.randrange(0, 3)
        for raw in (serialize_message(m), packed.canonical(m)):
            stamp, names, pos = packed.JointStateReader.read(raw, decode_names=True)
            assert names == tuple(m.name) and pos == tuple(m.position)
            assert stamp == m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
            # Undecoded, the names are the raw bytes, the same for the same serialization.
            assert packed.JointStateReader.read(raw)[1] == packed.JointStateReader.read(
                bytes(raw))[1]


def test_the_joint_state_reader_refuses_what_is_not_a_joint_state_with_a_reason():
    good = packed.joint_state(NAMES).pack(5, position=(1.0, 2.0, 3.0, 4.0),
                                          velocity=(0.0,) * 4)
    # (Only what the sync reads is checked: a message cut within its velocities is read.)
    bad = [b'', b'\x00\x01\x00\x00', b'\x07\x07' + good[2:], good[:40], good[:60],
           good[:-80], good[:12] + b'\xff\xff\xff\x7f' + good[16:]]
    for raw in bad:
        with pytest.raises(ValueError) as e:
            packed.JointStateReader.read(raw)
        assert str(e.value)


def test_the_joint_state_reader_reads_big_endian_cdr_too():
    msg_type = STORE.types['sensor_msgs/msg/JointState']
    header_type = STORE.types['std_msgs/msg/Header']
    time_type = STORE.types['builtin_interfaces/msg/Time']
    import numpy as np
    for frame, names, pos in (('', NAMES, [0.1, -0.2, 0.3, 0.4]), ('base', ['a', 'bb'], [1.5]),
                              ('x' * 7, [], [])):
        msg = msg_type(header=header_type(stamp=time_type(sec=12, nanosec=345), frame_id=frame),
                       name=names, position=np.array(pos, dtype=np.float64),
                       velocity=np.array([], dtype=np.float64),
                       effort=np.array([], dtype=np.float64))
        raw = bytes(STORE.serialize_cdr(msg, 'sensor_msgs/msg/JointState', little_endian=False))
        assert raw[1] == 0  # CDR_BE
        stamp, got_names, got_pos = packed.JointStateReader.read(raw, decode_names=True)
        assert stamp == 12 + 345e-9 and got_names == tuple(names) and got_pos == tuple(pos)
