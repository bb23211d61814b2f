"""Pre-serialized messages (cocpg_ros/packed.py): byte for byte what the message path sends."""

import math

from cocpg_ros import packed
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray

NAMES = ['right_hip', 'left_hip', 'right_knee', 'left_knee']


@pytest.mark.parametrize('stamp_ns', [0, 1, 999_999_999, 1_797_411_025_442_182_648])
def test_joint_state_bytes_equal_the_serialized_message(stamp_ns):
    p = packed.joint_state(NAMES)
    pos, vel = (0.1, -0.2, 0.3, 1e-300), (1.0, -2.5, math.pi, -4.0)
    msg = JointState(name=NAMES, position=list(pos), velocity=list(vel))
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    assert p.pack(stamp_ns, position=pos, velocity=vel) == serialize_message(msg)
    back = deserialize_message(p.pack(stamp_ns, position=pos, velocity=vel), JointState)
    assert list(back.position) == list(pos) and list(back.name) == NAMES


def test_each_pack_rewrites_only_its_own_numbers():
    p = packed.joint_state(NAMES, velocity=False)
    first = deserialize_message(p.pack(5, position=(1.0, 2.0, 3.0, 4.0)), JointState)
    second = deserialize_message(p.pack(7, position=(5.0, 6.0, 7.0, 8.0)), JointState)
    assert list(first.position) == [1.0, 2.0, 3.0, 4.0] and first.header.stamp.nanosec == 5
    assert list(second.position) == [5.0, 6.0, 7.0, 8.0] and second.header.stamp.nanosec == 7
    assert len(second.velocity) == 0 and len(second.effort) == 0


def test_float64_and_float64_array():
    assert packed.float64().pack(data=(0.37,)) == serialize_message(Float64(data=0.37))
    arr = packed.float64_array(4).pack(data=(1.0, 2.0, 3.0, 4.0))
    assert arr == serialize_message(Float64MultiArray(data=[1.0, 2.0, 3.0, 4.0]))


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
