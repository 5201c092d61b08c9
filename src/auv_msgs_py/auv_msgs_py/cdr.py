"""Hand-written CDR for the per-sample messages: the lock-step fast path.

rclpy turns a serialized ``nav_msgs/Odometry`` into Python objects in ~100 us and a
``WrenchStamped`` in ~40 us, more than the whole control law costs. The nodes therefore
subscribe ``raw=True`` and publish bytes, and this module packs and unpacks the few fields the
contract uses directly (little-endian XCDR1, the encoding rmw_fastrtps uses). The bytes decode
with rclpy to the same messages and equal ``rclpy.serialization.serialize_message`` except in
padding bytes, which are zero here and uninitialised there (tested); anything unexpected (a
big-endian peer) falls back to rclpy's deserializer.

A packer concatenates the stamp, the bytes between the stamp and the first double (the frame
names' strings, sequence lengths and padding: the same at every sample, made once per frame) and
the doubles; an unpacker reads the fields at offsets computed from the strings' lengths: 0.5-1.5
us a message instead of 1.4-6.3 (docs/performance.md).
"""

from __future__ import annotations

import struct
from typing import Any

from rclpy.serialization import deserialize_message

from auv_msgs_py.frames import quaternion_from_yaw, yaw_from_quaternion
from auv_msgs_py.timebase import NS_PER_S, stamp_parts

_LE_HEADER = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_STAMP_LENGTH = struct.Struct("<iII")  # a header's stamp and its frame_id's length
_D2 = struct.Struct("<2d")
_D3 = struct.Struct("<3d")
_D6 = struct.Struct("<6d")
_D7 = struct.Struct("<7d")
_ZEROS36 = bytes(36 * 8)
_ONE = _U32.pack(1)  # a sequence's length
_ONE_PADDED = _ONE + bytes(4)  # ... at an 8-aligned offset, before doubles
_TIME_ZERO = _STAMP.pack(0, 0)


def _align(pos: int, n: int) -> int:
    return (pos + n - 1) & ~(n - 1)


class _Writer:
    """Appends CDR fields with alignment relative to the payload start."""

    __slots__ = ("buf",)

    def __init__(self) -> None:
        self.buf = bytearray(_LE_HEADER)

    def pad(self, n: int) -> None:
        pos = len(self.buf) - 4
        self.buf += bytes(_align(pos, n) - pos)

    def string(self, s: bytes) -> None:
        self.pad(4)
        self.buf += _U32.pack(len(s) + 1)
        self.buf += s + b"\x00"

    def u32(self, v: int) -> None:
        self.pad(4)
        self.buf += _U32.pack(v)


class _Reader:
    """Reads CDR fields back (payload offsets)."""

    __slots__ = ("data", "pos")

    def __init__(self, data: bytes) -> None:
        self.data = data
        self.pos = 0

    def align(self, n: int) -> None:
        self.pos = _align(self.pos, n)

    def u32(self) -> int:
        self.align(4)
        (v,) = _U32.unpack_from(self.data, 4 + self.pos)
        self.pos += 4
        return int(v)

    def string(self) -> None:
        n = self.u32()  # length includes the terminating NUL
        self.pos += n

    def doubles(self, packer: struct.Struct) -> tuple[float, ...]:
        self.align(8)
        vals = packer.unpack_from(self.data, 4 + self.pos)
        self.pos += packer.size
        return vals

    def header(self) -> int:
        sec, nanosec, n = _STAMP_LENGTH.unpack_from(self.data, 4)
        self.pos = 12 + n
        return int(sec * NS_PER_S + nanosec)


def _strings(strings: tuple[bytes, ...], start: int, align: int) -> bytes:
    """The CDR of ``strings`` written from payload offset ``start`` (4-aligned), padded so that
    the next field is ``align``-aligned.
    """
    w = _Writer()
    w.buf += bytes(start)
    for s in strings:
        w.string(s)
    w.pad(align)
    return bytes(w.buf[4 + start :])


# What follows a header's stamp up to the first double, per message type and frame names: the
# same bytes at every sample (a few frames per graph), so a sample is packed by concatenation
_AFTER_STAMP: dict[tuple[Any, ...], bytes] = {}


def _after_stamp(kind: str, strings: tuple[bytes, ...], then: bytes = b"") -> bytes:
    """The bytes of message type ``kind`` from the end of its stamp to its first double:
    ``strings``, then ``then`` (made on first use; :data:`_AFTER_STAMP`).
    """
    key = (kind, strings)
    block = _AFTER_STAMP.get(key)
    if block is None:
        if then:  # fields after the strings (4-aligned u32s), then padding to the doubles
            block = _strings(strings, 8, 4)
            block += then + bytes(-(8 + len(block) + len(then)) % 8)
        else:
            block = _strings(strings, 8, 8)
        _AFTER_STAMP[key] = block
    return block


def _little_endian(data: bytes) -> bool:
    return data[:2] == b"\x00\x01"


# --- geometry_msgs/WrenchStamped: (u, r) pairs on force.x / torque.z -----------------------


def pack_wrench(ns: int, pair: tuple[float, float], frame: bytes, force_y: float = 0.0) -> bytes:
    """``WrenchStamped`` with ``force.x = pair[0]``, ``torque.z = pair[1]`` (and ``force.y``)."""
    return (
        _LE_HEADER
        + _STAMP.pack(*stamp_parts(ns))
        + _after_stamp("wrench", (frame,))
        + _D6.pack(float(pair[0]), force_y, 0.0, 0.0, 0.0, float(pair[1]))
    )


def unpack_wrench(data: bytes) -> tuple[int, tuple[float, ...]]:
    """``(stamp ns, (fx, fy, fz, tx, ty, tz))``."""
    if not _little_endian(data):
        from geometry_msgs.msg import WrenchStamped

        m = deserialize_message(data, WrenchStamped)
        f, t = m.wrench.force, m.wrench.torque
        return m.header.stamp.sec * NS_PER_S + m.header.stamp.nanosec, (
            f.x,
            f.y,
            f.z,
            t.x,
            t.y,
            t.z,
        )
    sec, nanosec, n = _STAMP_LENGTH.unpack_from(data, 4)
    return int(sec * NS_PER_S + nanosec), _D6.unpack_from(data, 4 + _align(12 + n, 8))


# --- nav_msgs/Odometry ----------------------------------------------------------------------


def pack_odometry(ns: int, state: Any, world: bytes, body: bytes) -> bytes:
    """``Odometry`` of ``[x, y, psi, u, v, r]`` (covariances zero)."""
    qx, qy, qz, qw = quaternion_from_yaw(float(state[2]))
    return (
        _LE_HEADER
        + _STAMP.pack(*stamp_parts(ns))
        + _after_stamp("odometry", (world, body))
        + _D7.pack(float(state[0]), float(state[1]), 0.0, qx, qy, qz, qw)
        + _ZEROS36
        + _D6.pack(float(state[3]), float(state[4]), 0.0, 0.0, 0.0, float(state[5]))
        + _ZEROS36
    )


def unpack_odometry(data: bytes) -> tuple[int, list[float]]:
    """``(stamp ns, [x, y, psi, u, v, r])``, psi from the quaternion (wrapped)."""
    if not _little_endian(data):
        from nav_msgs.msg import Odometry

        from auv_msgs_py.convert import ns_from_stamp, state_from_odometry

        m = deserialize_message(data, Odometry)
        return ns_from_stamp(m.header.stamp), state_from_odometry(m)
    sec, nanosec, n = _STAMP_LENGTH.unpack_from(data, 4)
    pos = _align(12 + n, 4)  # child_frame_id
    (n,) = _U32.unpack_from(data, 4 + pos)
    pos = 4 + _align(pos + 4 + n, 8)  # the pose, from the buffer's start
    x, y, _, qx, qy, qz, qw = _D7.unpack_from(data, pos)
    u, v, _, _, _, rr = _D6.unpack_from(data, pos + (7 + 36) * 8)  # past the pose's covariance
    return int(sec * NS_PER_S + nanosec), [x, y, yaw_from_quaternion(qx, qy, qz, qw), u, v, rr]


# --- trajectory_msgs/MultiDOFJointTrajectory: one point, joint "eta_d" ------------------------


_ETA_D_ONE_POINT = _ONE + _strings((b"eta_d",), 0, 4) + _ONE + _ONE  # joint, point, transform


def pack_reference(ns: int, pos: Any, vel: Any, acc: Any, frame: bytes) -> bytes:
    """One-point ``MultiDOFJointTrajectory`` (see :func:`auv_msgs_py.convert.reference_msg`)."""
    return (
        _LE_HEADER
        + _STAMP.pack(*stamp_parts(ns))
        # the frame, one joint name, one point, one transform
        + _after_stamp("reference", (frame,), _ETA_D_ONE_POINT)
        + _D7.pack(float(pos[0]), float(pos[1]), 0.0, 0.0, 0.0, 0.0, 1.0)
        + _ONE_PADDED  # velocities: one; the doubles 8-aligned
        + _D6.pack(float(vel[0]), float(vel[1]), 0.0, 0.0, 0.0, 0.0)
        + _ONE_PADDED  # accelerations
        + _D6.pack(float(acc[0]), float(acc[1]), 0.0, 0.0, 0.0, 0.0)
        + _TIME_ZERO  # time_from_start
    )


def unpack_reference(
    data: bytes,
) -> tuple[int, tuple[float, float], tuple[float, float], tuple[float, float]]:
    """``(stamp ns, eta_d, eta_d', eta_d'')`` of the first point of the first joint."""
    if not _little_endian(data):
        from trajectory_msgs.msg import MultiDOFJointTrajectory

        from auv_msgs_py.convert import ns_from_stamp, reference_from_msg

        m = deserialize_message(data, MultiDOFJointTrajectory)
        return (ns_from_stamp(m.header.stamp), *reference_from_msg(m))
    r = _Reader(data)
    ns = r.header()
    for _ in range(r.u32()):  # joint names
        r.string()
    if r.u32() < 1:
        raise ValueError("reference message without points")
    n_tf = r.u32()
    tf = r.doubles(_D7)
    r.pos += (n_tf - 1) * 56
    n_v = r.u32()
    vel = r.doubles(_D6)
    r.pos += (n_v - 1) * 48
    r.u32()
    acc = r.doubles(_D6)
    return ns, (tf[0], tf[1]), (vel[0], vel[1]), (acc[0], acc[1])


# --- rosgraph_msgs/Clock ---------------------------------------------------------------------


def pack_clock(ns: int) -> bytes:
    """``/clock`` message."""
    return _LE_HEADER + _STAMP.pack(*stamp_parts(ns))


def unpack_clock(data: bytes) -> int:
    """Stamp of a ``/clock`` message (ns)."""
    sec, nanosec = _STAMP.unpack_from(data, 4)
    return int(sec * NS_PER_S + nanosec)


# --- std_msgs/Float64MultiArray as a labelled vector ----------------------------------------


_LABELLED: dict[tuple[bytes, int], tuple[bytes, struct.Struct]] = {}  # (label, n): layout


def pack_labelled(label: bytes, values: Any) -> bytes:
    """Labelled vector (see :func:`auv_msgs_py.convert.labelled_msg`); ``label`` is the
    comma-joined field names.
    """
    n = len(values)
    layout = _LABELLED.get((label, n))
    if layout is None:  # the few labels of a graph, made once
        w = _Writer()
        w.buf += _U32.pack(1)  # layout.dim: one dimension
        w.string(label)
        w.u32(n)  # size
        w.u32(n)  # stride
        w.u32(0)  # data_offset
        w.u32(n)
        w.pad(8)
        layout = _LABELLED[(label, n)] = (bytes(w.buf), struct.Struct(f"<{n}d"))
    return layout[0] + layout[1].pack(*values)


def unpack_labelled(data: bytes) -> dict[str, float]:
    """A labelled vector's ``{field: value}`` (the inverse of :func:`pack_labelled`; any
    producer's little-endian CDR, one dimension).
    """
    if not _little_endian(data):
        from std_msgs.msg import Float64MultiArray

        from auv_msgs_py.convert import labelled_values

        return labelled_values(deserialize_message(data, Float64MultiArray))
    r = _Reader(data)
    if r.u32() != 1:
        raise ValueError("a labelled vector has exactly one layout dimension")
    n_label = r.u32()
    label = data[4 + r.pos : 4 + r.pos + n_label - 1].decode()
    r.pos += n_label
    r.u32(), r.u32(), r.u32()  # size, stride, data_offset
    n = r.u32()
    r.align(8)
    values = struct.unpack_from(f"<{n}d", data, 4 + r.pos)
    return dict(zip(label.split(","), values, strict=True))


def header_stamp(data: bytes) -> int:
    """The stamp (ns) of a message that starts with a ``std_msgs/Header`` (little endian), read
    without decoding the rest.
    """
    sec, nanosec = _STAMP.unpack_from(data, 4)
    return int(sec * NS_PER_S + nanosec)
