"""Reading back what a recording holds."""

import numpy as np


def read_stamps(bag, topic):
    """Return the header stamps and the log times (int64 ns) of ``topic`` in a bag."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import get_typestore, Stores
    ts = get_typestore(Stores.ROS2_JAZZY)
    stamps, log_times = [], []
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        for conn, log_time, raw in reader.messages(connections=conns):
            msg = ts.deserialize_cdr(raw, conn.msgtype)
            stamps.append(msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec)
            log_times.append(log_time)
    return np.array(stamps, dtype=np.int64), np.array(log_times, dtype=np.int64)
