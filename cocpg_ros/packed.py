"""
Messages published as bytes: serialized once, then only their numbers rewritten in place.

rclpy's ``Publisher.publish(msg)`` converts the Python message into its C struct on every call
and then serializes it: for a ``JointState`` of 4 joints the bytes path takes about a third to
a half of the message path's time in one process (``benchmarks/bench_publish.py``;
docs/BENCHMARKS.md, "Publishing pre-serialized messages").  A reference
stream changes only its stamp and its numbers, so :class:`Packed` serializes a template once
(``rclpy.serialization.serialize_message``, the middleware's own CDR), finds where each
number lies in it and, per sample, writes the new values there with ``struct.pack_into``;
``Publisher.publish(bytes)`` hands the bytes to the middleware as they are
(``publish_raw``).  The template is exact CDR (:func:`canonical`: rclpy's own serialization
can end in stray bytes that rosbags refuses); tests/test_packed.py reads every packed message
back with both rclpy and rosbags.

The places are found by serializing sentinel values and looking for each one's bytes, which
must occur exactly once; anything else raises ``ValueError`` (the node then does not start,
saying why).  Only fixed-length runs of float64 and a ``builtin_interfaces/Time`` stamp are
rewritten: names, lengths and strings stay as in the template.
"""

import struct
from typing import Dict, Sequence, Tuple

from rclpy.serialization import serialize_message

_SEC, _NSEC = 0x1B2C3D4E, 0x2A3B4C5D  # sentinel stamp


def canonical(msg) -> bytes:
    """
    Return ``msg`` serialized as exact CDR: its own length, zero padding.

    ``rclpy.serialization.serialize_message`` returns the middleware's buffer, which can end
    in a few bytes beyond the message and have uninitialised padding (seen here: 140 bytes
    for a 132-byte JointState, ``7f`` in a string's padding).  DDS readers ignore both, but
    rosbags (the recorder's bags, ``cocpg evaluate``) refuses a message whose size does not
    match ("CDR message size mismatch").  So the template is read back with rosbags at the
    length it accepts and serialized again by it.
    """
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    module = type(msg).__module__.split('.')
    typename = f'{module[0]}/{module[1]}/{type(msg).__name__}'
    raw = serialize_message(msg)
    # The stray tail grows with the message (161 bytes of 2916 for a JointTrajectory of 21
    # points): look as far back as an eighth of it.
    for n in range(len(raw), max(len(raw) - max(64, len(raw) // 8), 4), -1):
        try:
            back = store.deserialize_cdr(raw[:n], typename)
        except Exception:  # noqa: B902 - a wrong length, of whatever kind rosbags says
            continue
        return bytes(store.serialize_cdr(back, typename))
    raise ValueError(f'cannot read {typename} back from its serialization')


def _sentinels(n: int, k: int) -> Tuple[float, ...]:
    """Return ``n`` float64 values that will not occur by chance (run ``k`` of a template)."""
    return tuple(-1.2345678901234567e300 / (3.0 + 7.0 * k + j) for j in range(n))


class Packed:
    """
    A message template whose stamp and float64 runs are rewritten in place.

    ``msg``: a message with every field that does not change already set (names, frame_id,
    array lengths); ``runs``: for each float64 run to rewrite, ``(name, setter, n)``, where
    ``setter(msg, values)`` puts ``n`` floats into the message; ``stamp``: a function that
    returns the message's ``builtin_interfaces/Time`` to rewrite, or None.
    :meth:`pack` then takes the stamp (ns) and the runs' values and returns the bytes.
    """

    def __init__(self, msg, runs: Sequence[Tuple[str, object, int]], stamp=None):
        probes = {}
        for k, (name, setter, n) in enumerate(runs):
            values = _sentinels(n, k)
            setter(msg, list(values))
            probes[name] = (values, n)
        if stamp is not None:
            st = stamp(msg)
            st.sec, st.nanosec = _SEC, _NSEC
        raw = canonical(msg)
        if raw[:2] not in (b'\x00\x01', b'\x00\x00'):
            raise ValueError(f'unknown CDR encapsulation {raw[:4].hex()}')
        self._order = '<' if raw[1] == 1 else '>'
        self._buf = bytearray(raw)
        self._offsets: Dict[str, Tuple[int, struct.Struct]] = {}
        for name, (values, n) in probes.items():
            packer = struct.Struct(f'{self._order}{n}d')
            self._offsets[name] = (self._find(raw, packer.pack(*values), name), packer)
        self._stamp = None
        if stamp is not None:
            packer = struct.Struct(f'{self._order}iI')
            self._stamp = (self._find(raw, packer.pack(_SEC, _NSEC), 'stamp'), packer)
        self.names = tuple(probes)
        # (pack_into, offset) per run, in the order of ``runs``: for :meth:`pack_runs`.
        self._ordered = tuple((self._offsets[name][1].pack_into, self._offsets[name][0])
                              for name in self.names)

    @staticmethod
    def _find(raw: bytes, pattern: bytes, what: str) -> int:
        at = raw.find(pattern)
        if at < 0 or raw.find(pattern, at + 1) >= 0:
            raise ValueError(f'cannot place {what} in the serialized template')
        return at

    def pack(self, stamp_ns: int = 0, **values) -> bytes:
        """Return the serialized message with the stamp ``stamp_ns`` and the given runs."""
        buf = self._buf
        if self._stamp is not None:
            at, packer = self._stamp
            packer.pack_into(buf, at, *divmod(stamp_ns, 1_000_000_000))
        offsets = self._offsets
        for name, v in values.items():
            at, packer = offsets[name]
            packer.pack_into(buf, at, *v)
        return bytes(buf)

    def pack_runs(self, stamp_ns: int, values) -> bytes:
        """
        :meth:`pack` with the runs' values as one sequence, in the order the runs were given.

        For a message with many runs (a JointTrajectory): no keyword dictionary to build and
        look up.  ``values`` must hold exactly one entry per run.
        """
        ordered = self._ordered
        if len(values) != len(ordered):
            raise ValueError(f'{len(values)} runs of values for a template of {len(ordered)}')
        buf = self._buf
        if self._stamp is not None:
            at, packer = self._stamp
            packer.pack_into(buf, at, *divmod(stamp_ns, 1_000_000_000))
        for (pack_into, at), v in zip(ordered, values):
            pack_into(buf, at, *v)
        return bytes(buf)


def joint_state(names: Sequence[str], velocity: bool = True) -> Packed:
    """Return a :class:`Packed` ``sensor_msgs/JointState``: stamp, position (and velocity)."""
    from sensor_msgs.msg import JointState
    msg = JointState()
    msg.name = list(names)
    n = len(names)

    def set_position(m, v):
        m.position = v

    def set_velocity(m, v):
        m.velocity = v
    runs = [('position', set_position, n)]
    if velocity:
        runs.append(('velocity', set_velocity, n))
    return Packed(msg, runs, stamp=lambda m: m.header.stamp)


def float64() -> Packed:
    """Return a :class:`Packed` ``std_msgs/Float64`` (``data``)."""
    from std_msgs.msg import Float64

    def data(m, v):
        m.data = v[0]
    return Packed(Float64(), [('data', data, 1)])


def float64_array(n: int) -> Packed:
    """Return a :class:`Packed` ``std_msgs/Float64MultiArray`` of ``n`` values (``data``)."""
    from std_msgs.msg import Float64MultiArray

    def data(m, v):
        m.data = v
    return Packed(Float64MultiArray(), [('data', data, n)])


class JointStateReader:
    """
    Read the stamp and the positions of a serialized ``sensor_msgs/JointState``.

    The sync takes every measurement (1 kHz); rclpy's conversion of each one into a Python
    message costs about 12 us, a few ``struct.unpack_from`` calls a fraction of that.
    :meth:`read` returns ``(stamp_s, names, positions)``; ``names`` is the raw bytes of the
    name sequence (for the caller to recognise a layout it has seen, without decoding it) or
    a tuple of ``str`` when ``decode_names`` is true; ``positions`` a tuple of floats.  A
    message that is not a well-formed JointState raises ``ValueError`` with the reason.
    Both CDR encapsulations (little and big endian) are read; alignment is counted from the
    end of the 4-byte encapsulation header, as in XCDR1.
    """

    _U32 = {'<': struct.Struct('<I'), '>': struct.Struct('>I')}
    _STAMP = {'<': struct.Struct('<iI'), '>': struct.Struct('>iI')}

    @classmethod
    def read(cls, raw: bytes, decode_names: bool = False):
        """Return ``(stamp_s, names, positions)`` of the serialized JointState ``raw``."""
        try:
            return cls._read(raw, decode_names)
        except struct.error as e:
            raise ValueError(f'a truncated JointState ({len(raw)} bytes: {e})') from None

    @classmethod
    def _read(cls, raw: bytes, decode_names: bool):
        n_raw = len(raw)
        if n_raw < 16 or raw[0] != 0 or raw[1] not in (0, 1):
            raise ValueError('not a CDR message (its encapsulation header is missing)')
        order = '<' if raw[1] == 1 else '>'
        u32 = cls._U32[order]
        sec, nsec = cls._STAMP[order].unpack_from(raw, 4)
        at = 12
        (n,) = u32.unpack_from(raw, at)  # header.frame_id, a string with its NUL
        at += 4 + n
        at += -(at - 4) % 4
        names_at = at
        (count,) = u32.unpack_from(raw, at)
        at += 4
        if count > (n_raw - at) // 5:
            raise ValueError(f'a JointState of {count} names in {n_raw} bytes')
        for _ in range(count):
            at += -(at - 4) % 4
            (n,) = u32.unpack_from(raw, at)
            at += 4 + n
        names = raw[names_at:at]
        if decode_names:
            names = cls._decode_names(raw, names_at, count, u32)
        at += -(at - 4) % 4
        (count,) = u32.unpack_from(raw, at)
        at += 4
        if count:
            at += -(at - 4) % 8
        if at + 8 * count > n_raw:
            raise ValueError(f'a JointState of {count} positions in {n_raw} bytes')
        positions = struct.unpack_from(f'{order}{count}d', raw, at)
        return sec + 1e-9 * nsec, names, positions

    @staticmethod
    def _decode_names(raw: bytes, at: int, count: int, u32) -> Tuple[str, ...]:
        out = []
        at += 4
        for _ in range(count):
            at += -(at - 4) % 4
            (n,) = u32.unpack_from(raw, at)
            if n < 1 or raw[at + 4 + n - 1] != 0:
                raise ValueError('a JointState name that is not a NUL-terminated string')
            out.append(raw[at + 4:at + 4 + n - 1].decode('utf-8', 'replace'))
            at += 4 + n
        return tuple(out)
