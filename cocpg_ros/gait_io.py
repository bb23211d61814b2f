"""
Read recorded gait (GaitPrint CSV, OpenSim .mot) and write and read it as rosbag2 MCAP bags.

A :class:`GaitRecording` holds the four joint angles in degrees with the generator's sign
convention (flexion positive) and joint order (right hip, left hip, right knee, left knee),
sample times in seconds, and optionally heel contacts.  In a bag it becomes
``sensor_msgs/msg/JointState`` on ``/daq/joint_states`` (radians, REP 103) and the contacts
``std_msgs/msg/UInt8MultiArray`` ``[right, left]`` (1 = heel on the ground) on
``/daq/heel_contact``.  The bags are rosbag2 version 9 with MCAP storage, written with
rosbags, so ``ros2 bag info`` / ``ros2 bag play`` take them in a full ROS install.
"""

from dataclasses import dataclass
import math
import os
from typing import Optional, Sequence, Tuple

from cocpg_core.errors import CocpgError
import numpy as np

JOINTS = ('right_hip', 'left_hip', 'right_knee', 'left_knee')
JOINT_TOPIC = '/daq/joint_states'
CONTACT_TOPIC = '/daq/heel_contact'
GRF_CONTACT_N = 20.0  # vertical ground reaction force above which a foot is on the ground
GAITPRINT_COLUMNS = ('hip_flexion_rt_deg', 'hip_flexion_lt_deg', 'knee_flexion_rt_deg',
                     'knee_flexion_lt_deg')
GAITPRINT_CONTACTS = ('contact_rt', 'contact_lt')  # 1000 = on the ground, 0 = in the air
OPENSIM_COLUMNS = ('hip_flexion_r', 'hip_flexion_l', 'knee_angle_r', 'knee_angle_l')
OPENSIM_SIGNS = (1.0, 1.0, -1.0, -1.0)  # OpenSim knee_angle < 0 is flexion


class GaitDataError(CocpgError, ValueError):
    """A recording or bag that cannot be used; the message names the file and the problem."""


@dataclass(frozen=True)
class GaitRecording:
    """
    Joint angles over time, in the generator's conventions.

    Attributes
    ----------
    t : numpy.ndarray, shape (n,)
        Sample times (s), strictly increasing; from 0 unless read with ``relative=False``.
    angles : numpy.ndarray, shape (n, 4)
        Right hip, left hip, right knee, left knee flexion in degrees (flexion positive).
    contacts : numpy.ndarray of bool, shape (n, 2), or None
        Right and left heel on the ground.
    source : str
        Where it came from (file names), for the bag's metadata and READMEs.

    """

    t: np.ndarray
    angles: np.ndarray
    contacts: Optional[np.ndarray]
    source: str

    def __post_init__(self):
        t, a = np.asarray(self.t, float), np.asarray(self.angles, float)
        if t.ndim != 1 or len(t) < 2 or a.shape != (len(t), 4):
            raise GaitDataError(f'{self.source}: need n >= 2 times and (n, 4) angles, got '
                                f'{t.shape} and {a.shape}')
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(a))):
            raise GaitDataError(f'{self.source}: times and angles must be finite')
        if not np.all(np.diff(t) > 0.0):
            i = int(np.argmax(np.diff(t) <= 0.0))
            raise GaitDataError(f'{self.source}: time is not increasing at sample {i + 1} '
                                f'({t[i]:g} s then {t[i + 1]:g} s)')


def _load_table(path, delimiter, skip_header=0):
    try:
        data = np.genfromtxt(path, delimiter=delimiter, names=True, skip_header=skip_header,
                             deletechars='', dtype=float, invalid_raise=True)
    except OSError as e:
        raise GaitDataError(f'{path}: cannot read: {e}') from None
    except ValueError as e:
        raise GaitDataError(f'{path}: not a table of numbers: {e}') from None
    if data.dtype.names is None or data.ndim != 1 or len(data) < 2:
        raise GaitDataError(f'{path}: no header row or fewer than 2 samples')
    return data


def _columns(path, data, names):
    missing = [n for n in names if n not in data.dtype.names]
    if missing:
        raise GaitDataError(f'{path}: missing column(s) {", ".join(missing)}; found '
                            f'{", ".join(data.dtype.names)}')
    return np.column_stack([data[n] for n in names])


def read_gaitprint_csv(path: str) -> GaitRecording:
    """Read a GaitPrint/nonanR CSV (Wiles et al. 2023): hips, knees and heel contacts."""
    data = _load_table(path, ',')
    t = _columns(path, data, ('time',))[:, 0]
    angles = _columns(path, data, GAITPRINT_COLUMNS)
    contacts = _columns(path, data, GAITPRINT_CONTACTS) > 500.0
    return GaitRecording(t=t - t[0], angles=angles, contacts=contacts,
                         source=os.path.basename(path))


def _mot_header_rows(path):
    try:
        with open(path, encoding='utf-8', errors='replace') as f:
            for i, line in enumerate(f):
                if line.strip().lower() == 'endheader':
                    return i + 1
                if i > 200:
                    break
    except OSError as e:
        raise GaitDataError(f'{path}: cannot read: {e}') from None
    raise GaitDataError(f'{path}: not an OpenSim .mot/.sto file (no "endheader" line)')


def read_opensim_mot(path: str, grf_path: Optional[str] = None) -> GaitRecording:
    """
    Read an OpenSim inverse-kinematics .mot (degrees), and heel contacts from a GRF .mot.

    ``knee_angle_*`` is negated (OpenSim's knee flexion is negative).  Contacts, if
    ``grf_path`` is given, are the vertical forces ``ground_force_vy`` (right) and
    ``1_ground_force_vy`` (left) above ``GRF_CONTACT_N``, sampled at the kinematics' times.
    """
    data = _load_table(path, '\t', skip_header=_mot_header_rows(path))
    t = _columns(path, data, ('time',))[:, 0]
    angles = _columns(path, data, OPENSIM_COLUMNS) * np.array(OPENSIM_SIGNS)
    contacts = None
    source = os.path.basename(path)
    if grf_path:
        grf = _load_table(grf_path, '\t', skip_header=_mot_header_rows(grf_path))
        tg = _columns(grf_path, grf, ('time',))[:, 0]
        fy = _columns(grf_path, grf, ('ground_force_vy', '1_ground_force_vy'))
        idx = np.clip(np.searchsorted(tg, t), 0, len(tg) - 1)
        contacts = fy[idx] > GRF_CONTACT_N
        source += ' + ' + os.path.basename(grf_path)
    return GaitRecording(t=t - t[0], angles=angles, contacts=contacts, source=source)


def read_recording(path: str, fmt: Optional[str] = None,
                   grf_path: Optional[str] = None) -> GaitRecording:
    """Read ``path`` as ``fmt`` ('gaitprint' or 'opensim'; default: from the extension)."""
    fmt = fmt or {'.csv': 'gaitprint', '.mot': 'opensim', '.sto': 'opensim'}.get(
        os.path.splitext(path)[1].lower())
    if fmt == 'gaitprint':
        if grf_path:
            raise GaitDataError('--grf is for OpenSim recordings only')
        return read_gaitprint_csv(path)
    if fmt == 'opensim':
        return read_opensim_mot(path, grf_path)
    raise GaitDataError(f'{path}: unknown format; give --format gaitprint or opensim')


# --- bags ---------------------------------------------------------------------------------

def _typestore():
    from rosbags.typesys import get_typestore, Stores
    return get_typestore(Stores.ROS2_JAZZY)


def write_bag(rec: GaitRecording, out_dir: str, joint_names: Sequence[str] = JOINTS,
              progress=None, extra: Sequence[Tuple[str, GaitRecording]] = ()) -> None:
    """
    Write ``rec`` as a rosbag2 (version 9, MCAP) folder ``out_dir``, which must not exist.

    Each sample is a JointState stamped ``t`` seconds after time 0 (the bag's log time is the
    same), positions in radians; velocities are not recorded (a potentiometer measures
    angles).  Contacts, if present, go on ``CONTACT_TOPIC`` with the same stamps.  ``extra``:
    more JointState streams ``(topic, recording)`` on the same clock (e.g. a reference to
    evaluate against the measured gait).
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    if os.path.exists(out_dir):
        raise GaitDataError(f'{out_dir}: exists already; choose a new output folder')
    if len(joint_names) != 4 or len(set(joint_names)) != 4:
        raise GaitDataError(f'joint_names needs 4 distinct names, got {list(joint_names)}')
    ts = _typestore()
    JointState = ts.types['sensor_msgs/msg/JointState']
    Header = ts.types['std_msgs/msg/Header']
    Time = ts.types['builtin_interfaces/msg/Time']
    UInt8MultiArray = ts.types['std_msgs/msg/UInt8MultiArray']
    Layout = ts.types['std_msgs/msg/MultiArrayLayout']
    Dim = ts.types['std_msgs/msg/MultiArrayDimension']
    rad = np.radians(rec.angles)
    layout = Layout(dim=[Dim(label='right,left', size=2, stride=2)], data_offset=0)
    with Writer(out_dir, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection(JOINT_TOPIC, JointState.__msgtype__, typestore=ts)
        cconn = None
        if rec.contacts is not None:
            cconn = writer.add_connection(CONTACT_TOPIC, UInt8MultiArray.__msgtype__,
                                          typestore=ts)
        for topic, other in extra:
            xconn = writer.add_connection(topic, JointState.__msgtype__, typestore=ts)
            for ti, pos in zip(other.t, np.radians(other.angles)):
                ns = int(round(ti * 1e9))
                header = Header(stamp=Time(sec=ns // 1_000_000_000,
                                           nanosec=ns % 1_000_000_000), frame_id='')
                msg = JointState(header=header, name=list(joint_names), position=pos,
                                 velocity=np.empty(0), effort=np.empty(0))
                writer.write(xconn, ns, ts.serialize_cdr(msg, JointState.__msgtype__))
        n = len(rec.t)
        for i in range(n):
            ns = int(round(rec.t[i] * 1e9))
            header = Header(stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000),
                            frame_id='')
            msg = JointState(header=header, name=list(joint_names), position=rad[i],
                             velocity=np.empty(0), effort=np.empty(0))
            writer.write(conn, ns, ts.serialize_cdr(msg, JointState.__msgtype__))
            if cconn is not None:
                c = UInt8MultiArray(layout=layout,
                                    data=rec.contacts[i].astype(np.uint8))
                writer.write(cconn, ns, ts.serialize_cdr(c, UInt8MultiArray.__msgtype__))
            if progress and (i + 1) % max(n // 10, 1) == 0:
                progress(f'wrote {i + 1} of {n} samples')


def bag_topics(path: str) -> dict:
    """
    Return ``{topic: message type}`` of a bag; GaitDataError if it cannot be opened.

    A bag folder or a bare ``.mcap`` file, as :func:`read_bag` takes them.
    """
    from rosbags.rosbag2 import Reader
    if not os.path.exists(path):
        raise GaitDataError(f'{path}: no such bag')
    if os.path.isdir(path) and not os.path.exists(os.path.join(path, 'metadata.yaml')):
        raise GaitDataError(f'{path}: not a rosbag2 folder (no metadata.yaml)')
    try:
        with Reader(path) as reader:
            return {c.topic: c.msgtype for c in reader.connections}
    except Exception as e:  # noqa: B902 - rosbags raises several types for bad files
        raise GaitDataError(f'{path}: cannot open the bag: {e}') from None


def read_bag(path: str, joint_names: Sequence[str] = JOINTS, topic: str = JOINT_TOPIC,
             relative: bool = True) -> GaitRecording:
    """
    Read a bag written by :func:`write_bag` (or any bag with JointState on ``topic``).

    Times are the messages' header stamps, from 0 at the first one with ``relative``, else
    as stamped (to compare two topics of one bag on one clock).

    Raises GaitDataError naming the bag for: a missing folder, no metadata, a bag that
    cannot be opened (truncated, corrupt), no or the wrong type on ``topic``, no
    messages, missing joints, non-finite angles or stamps that do not increase.
    """
    from rosbags.rosbag2 import Reader
    if not os.path.exists(path):
        raise GaitDataError(f'{path}: no such bag')
    if os.path.isdir(path) and not os.path.exists(os.path.join(path, 'metadata.yaml')):
        hint = ''
        if any(f.endswith('.mcap') for f in os.listdir(path)):
            hint = ('; an MCAP file without it is what a killed recorder leaves: '
                    '`cocpg bag-recover` reads what it had flushed into a complete bag')
        raise GaitDataError(f'{path}: not a rosbag2 folder (no metadata.yaml){hint}')
    ts = _typestore()
    try:
        reader = Reader(path)
        reader.open()
    except Exception as e:  # noqa: B902 - rosbags raises several types for bad files
        raise GaitDataError(f'{path}: cannot open the bag: {e}') from None
    try:
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns:
            raise GaitDataError(f'{path}: no topic {topic}; topics: '
                                f'{", ".join(sorted(c.topic for c in reader.connections))}')
        if conns[0].msgtype != 'sensor_msgs/msg/JointState':
            raise GaitDataError(f'{path}: {topic} has type {conns[0].msgtype}, '
                                'expected sensor_msgs/msg/JointState')
        cconns = [c for c in reader.connections if c.topic == CONTACT_TOPIC]
        t, angles, contacts = [], [], []
        try:
            for conn, _, raw in reader.messages(connections=conns + cconns):
                msg = ts.deserialize_cdr(raw, conn.msgtype)
                if conn.topic != topic:
                    contacts.append(np.asarray(msg.data, dtype=bool)[:2])
                    continue
                names = list(msg.name)
                missing = [j for j in joint_names if j not in names]
                if missing:
                    raise GaitDataError(f'{path}: JointState lacks joint(s) '
                                        f'{", ".join(missing)}; it has {", ".join(names)}')
                if len(msg.position) != len(names):
                    raise GaitDataError(f'{path}: message {len(t)} on {topic} is a JointState '
                                        f'with {len(names)} names and {len(msg.position)} '
                                        'positions: each name needs its position')
                idx = [names.index(j) for j in joint_names]
                angles.append(np.degrees(np.asarray(msg.position, float)[idx]))
                t.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
        except GaitDataError:
            raise
        except Exception as e:  # noqa: B902
            raise GaitDataError(f'{path}: the bag is damaged (truncated or corrupt): '
                                f'{e}') from None
    finally:
        reader.close()
    if not t:
        raise GaitDataError(f'{path}: no messages on {topic}')
    t = np.array(t)
    c = None
    if contacts and len(contacts) == len(t):
        c = np.array(contacts)
    if not all(math.isfinite(v) for v in t):
        raise GaitDataError(f'{path}: stamps are not finite')
    name = os.path.basename(os.path.normpath(path))
    try:
        return GaitRecording(t=t - t[0] if relative else t, angles=np.array(angles),
                             contacts=c, source=name)
    except GaitDataError as e:  # name the whole path, as the other errors do
        raise GaitDataError(f'{path}: {str(e)[len(name) + 2:]}') from None
