"""CDR (ROS 2 / DDS plain CDR, little endian) encoders for the session's messages.

Wire format (XCDR1 as written by ROS 2's Fast-CDR and by ``mcap_ros2``):

* a 4-byte encapsulation header ``00 01 00 00`` (CDR_LE, no options);
* every primitive aligned to its own size (at most 8), measured from the byte *after* the header;
* ``string``: u32 length including the NUL terminator, the UTF-8 bytes, the NUL;
* ``T[]``: u32 element count, then the elements (an empty sequence adds no padding);
* ``T[k]``: the k elements, no count;
* ``builtin_interfaces/Time``: int32 sec, uint32 nanosec; sim time ``t_ns`` (int64 ns since the
  session start) maps to ``sec = t_ns // 1e9``, ``nanosec = t_ns % 1e9``.

Two encoders:

* **Fixed-layout templates** (`FixedLayout`) for the 1 kHz messages whose size never changes
  (JointState with fixed names, PoseStamped, WrenchStamped, TFMessage of the movable joints).
  The byte layout is computed once; a block of N messages is an (N, size) uint8 array made by
  broadcasting the template and patching the stamp and float64 columns through strided views.
* **A generic writer** (`CdrWriter` + ``encode_*`` functions) for low-rate messages.
"""

from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Final, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from phri_data.errors import SchemaError

ENCAPSULATION: Final = b"\x00\x01\x00\x00"
"""CDR_LE encapsulation header that starts every payload."""

NS_PER_S: Final = 1_000_000_000
_I32_MIN, _I32_MAX = -(2**31), 2**31 - 1

U8 = NDArray[np.uint8]
F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


def split_time(t_ns: I64, what: str = "t_ns") -> tuple[NDArray[np.int32], NDArray[np.uint32]]:
    """(sec int32, nanosec uint32) arrays of int64 ns times; raises SchemaError out of range."""
    t = np.asarray(t_ns, dtype=np.int64)
    sec = np.floor_divide(t, NS_PER_S)
    if sec.size and (int(sec.min()) < _I32_MIN or int(sec.max()) > _I32_MAX):
        bad = int(t.flat[int(np.argmax((sec < _I32_MIN) | (sec > _I32_MAX)))])
        raise SchemaError(f"{what}={bad} ns does not fit builtin_interfaces/Time (int32 sec)")
    return sec.astype(np.int32), (t - sec * NS_PER_S).astype(np.uint32)


# --------------------------------------------------------------------------- writers


class CdrWriter:
    """Field-by-field little-endian CDR writer for low-rate messages (not for 1 kHz data)."""

    def __init__(self) -> None:
        self.buf = bytearray(ENCAPSULATION)

    def align(self, n: int) -> None:
        """Pad to a multiple of ``n`` bytes counted from after the encapsulation header."""
        self.buf += b"\0" * (-(len(self.buf) - 4) % n)

    def u32(self, value: int) -> None:
        self.align(4)
        self.buf += struct.pack("<I", value)

    def time(self, t_ns: int) -> None:
        """builtin_interfaces/Time or Duration from int64 ns."""
        sec, nsec = divmod(int(t_ns), NS_PER_S)
        if not _I32_MIN <= sec <= _I32_MAX:
            raise SchemaError(f"t_ns={t_ns} ns does not fit builtin_interfaces/Time (int32 sec)")
        self.align(4)
        self.buf += struct.pack("<iI", sec, nsec)

    def string(self, text: str) -> None:
        data = text.encode("utf-8")
        self.u32(len(data) + 1)
        self.buf += data + b"\0"

    def strings(self, texts: Sequence[str]) -> None:
        self.u32(len(texts))
        for text in texts:
            self.string(text)

    def f64s(self, values: ArrayLike) -> None:
        """A fixed-size float64 array (no count)."""
        data = np.ascontiguousarray(values, dtype="<f8").tobytes()
        if data:
            self.align(8)
            self.buf += data

    def f64_seq(self, values: ArrayLike) -> None:
        """A float64 sequence: u32 count, then the values."""
        v = np.ascontiguousarray(values, dtype="<f8").ravel()
        self.u32(v.size)
        self.f64s(v)

    def header(self, t_ns: int, frame_id: str) -> None:
        self.time(t_ns)
        self.string(frame_id)

    def getvalue(self) -> bytes:
        return bytes(self.buf)


# --------------------------------------------------------------------------- fixed layouts


@dataclass(frozen=True)
class Slot:
    """A patchable field of a template: ``count`` values at each of ``offsets``.

    Offsets are bytes from the start of the payload (the encapsulation header included).
    kind "stamp": a builtin_interfaces/Time (8 bytes) filled from int64 ns; "f64": ``count``
    contiguous float64. A ``grouped`` slot (one per element of a sequence, e.g. TF rotations)
    takes values of shape (N, len(offsets), count), an ungrouped one (N, count).
    """

    kind: Literal["stamp", "f64"]
    offsets: tuple[int, ...]
    count: int
    grouped: bool = False


@dataclass(frozen=True)
class FixedLayout:
    """Byte template of one fixed-size message type plus its patchable slots."""

    schema_name: str
    template: bytes
    slots: Mapping[str, Slot]

    @property
    def size(self) -> int:
        """Payload bytes per message (header included)."""
        return len(self.template)

    def encode(self, values: Mapping[str, ArrayLike]) -> U8:
        """Encode N messages at once; returns (N, size) uint8, row i = payload of message i.

        ``values[slot]``: stamp slots (N,) int64 ns (every offset gets the same time); f64
        slots (N, count), or (N, len(offsets), count) for grouped slots.
        """
        n = _block_len(self, values)
        out = np.empty((n, self.size), dtype=np.uint8)
        out[:] = np.frombuffer(self.template, dtype=np.uint8)
        self.patch(out, 0, values)
        return out

    def patch(self, rows: U8, column: int, values: Mapping[str, ArrayLike]) -> None:
        """Patch the slots of messages whose template already sits at ``rows[:, column:]``."""
        n = rows.shape[0]
        for name, slot in self.slots.items():
            if name not in values:
                raise SchemaError(f"{self.schema_name}: no values for field {name!r}")
            if slot.kind == "stamp":
                t = np.asarray(values[name], dtype=np.int64)
                if t.shape != (n,):
                    raise SchemaError(
                        f"{self.schema_name}.{name}: expected shape ({n},), got {t.shape}"
                    )
                sec, nsec = split_time(t, f"{self.schema_name}.{name}")
                for off in slot.offsets:
                    o = column + off
                    rows[:, o : o + 4].view("<i4")[:, 0] = sec
                    rows[:, o + 4 : o + 8].view("<u4")[:, 0] = nsec
                continue
            v = np.asarray(values[name], dtype=np.float64)
            m = len(slot.offsets)
            want = (n, m, slot.count) if slot.grouped else (n, slot.count)
            if v.shape != want:
                raise SchemaError(
                    f"{self.schema_name}.{name}: expected shape {want}, got {v.shape}"
                )
            v3 = v.reshape(n, m, slot.count)
            for j, off in enumerate(slot.offsets):
                o = column + off
                rows[:, o : o + 8 * slot.count].view("<f8")[:] = v3[:, j]

    def decode(self, payloads: Sequence[bytes]) -> dict[str, NDArray[np.generic]] | None:
        """Inverse of `encode` for N payloads, or None when they are not all of this layout
        (another size, a constant byte — frame id, names — that differs from the template, or
        stamps that differ within one message).

        Returns stamp slots as (N,) int64 ns (from the first offset) and f64 slots as
        (N, count), or (N, len(offsets), count) for grouped slots.
        """
        n = len(payloads)
        if any(len(p) != self.size for p in payloads):
            return None
        rows = np.frombuffer(b"".join(payloads), dtype=np.uint8).reshape(n, self.size)
        fixed = self._constant_mask()
        template = np.frombuffer(self.template, dtype=np.uint8)
        if n and not np.array_equal(
            rows[:, fixed], np.broadcast_to(template[fixed], (n, int(fixed.sum())))
        ):
            return None
        out: dict[str, NDArray[np.generic]] = {}
        for name, slot in self.slots.items():
            if slot.kind == "stamp":
                o = slot.offsets[0]
                if any(
                    not np.array_equal(rows[:, k : k + 8], rows[:, o : o + 8])
                    for k in slot.offsets[1:]
                ):
                    return None  # one stamp per message: every header carries it
                sec = rows[:, o : o + 4].copy().view("<i4")[:, 0].astype(np.int64)
                nsec = rows[:, o + 4 : o + 8].copy().view("<u4")[:, 0].astype(np.int64)
                out[name] = sec * NS_PER_S + nsec
                continue
            parts = [
                rows[:, o : o + 8 * slot.count].copy().view("<f8").astype(np.float64)
                for o in slot.offsets
            ]
            out[name] = np.stack(parts, axis=1) if slot.grouped else parts[0]
        return out

    def _constant_mask(self) -> NDArray[np.bool_]:
        mask = np.ones(self.size, dtype=bool)
        for slot in self.slots.values():
            width = 8 if slot.kind == "stamp" else 8 * slot.count
            for o in slot.offsets:
                mask[o : o + width] = False
        return mask


def _block_len(layout: FixedLayout, values: Mapping[str, ArrayLike]) -> int:
    for name in layout.slots:
        if name in values:
            return int(np.shape(values[name])[0])
    raise SchemaError(f"{layout.schema_name}: no slot values given (need {sorted(layout.slots)})")


class _LayoutBuilder(CdrWriter):
    """A CdrWriter that also records where the patchable slots of a template are."""

    def __init__(self) -> None:
        super().__init__()
        self.slots: dict[str, tuple[str, list[int], int, bool]] = {}

    def _slot(self, name: str, kind: str, count: int, grouped: bool = False) -> None:
        entry = self.slots.setdefault(name, (kind, [], count, grouped))
        if len(entry[1]) and not (grouped or kind == "stamp"):
            raise SchemaError(f"template slot {name!r} repeated without grouped=True")
        entry[1].append(len(self.buf))

    def stamp(self, name: str = "stamp") -> None:
        self.align(4)
        self._slot(name, "stamp", 1)
        self.buf += bytes(8)

    def f64(self, name: str, count: int, grouped: bool = False) -> None:
        if count == 0:
            return
        self.align(8)
        self._slot(name, "f64", count, grouped)
        self.buf += bytes(8 * count)

    def build(self, schema_name: str) -> FixedLayout:
        slots = {
            name: Slot("stamp" if kind == "stamp" else "f64", tuple(offs), c, grouped)
            for name, (kind, offs, c, grouped) in self.slots.items()
        }
        return FixedLayout(schema_name, bytes(self.buf), MappingProxyType(slots))


def joint_state_layout(
    names: Sequence[str],
    fields: Sequence[str] = ("position", "velocity", "effort"),
    frame_id: str = "",
) -> FixedLayout:
    """sensor_msgs/msg/JointState with fixed ``names``; slots "stamp" + the chosen ``fields``
    (each (N, len(names)) float64); the other arrays are empty sequences."""
    b = _LayoutBuilder()
    b.stamp()
    b.string(frame_id)
    b.u32(len(names))
    for name in names:
        b.string(name)
    for array in ("position", "velocity", "effort"):
        k = len(names) if array in fields else 0
        b.u32(k)
        b.f64(array, k)
    return b.build("sensor_msgs/msg/JointState")


def pose_stamped_layout(frame_id: str = "world") -> FixedLayout:
    """geometry_msgs/msg/PoseStamped; slots "stamp", "position" (N, 3) m, "orientation" (N, 4)
    xyzw."""
    b = _LayoutBuilder()
    b.stamp()
    b.string(frame_id)
    b.f64("position", 3)
    b.f64("orientation", 4)
    return b.build("geometry_msgs/msg/PoseStamped")


def point_stamped_layout(frame_id: str = "world") -> FixedLayout:
    """geometry_msgs/msg/PointStamped; slots "stamp", "point" (N, 3) m."""
    b = _LayoutBuilder()
    b.stamp()
    b.string(frame_id)
    b.f64("point", 3)
    return b.build("geometry_msgs/msg/PointStamped")


def pose_with_covariance_stamped_layout(frame_id: str = "world") -> FixedLayout:
    """geometry_msgs/msg/PoseWithCovarianceStamped; slots "stamp", "position" (N, 3),
    "orientation" (N, 4) xyzw, "covariance" (N, 36) row-major 6x6."""
    b = _LayoutBuilder()
    b.stamp()
    b.string(frame_id)
    b.f64("position", 3)
    b.f64("orientation", 4)
    b.f64("covariance", 36)
    return b.build("geometry_msgs/msg/PoseWithCovarianceStamped")


def wrench_stamped_layout(frame_id: str = "world") -> FixedLayout:
    """geometry_msgs/msg/WrenchStamped; slots "stamp", "wrench" (N, 6) = [f (N), tau (N·m)]."""
    b = _LayoutBuilder()
    b.stamp()
    b.string(frame_id)
    b.f64("wrench", 6)
    return b.build("geometry_msgs/msg/WrenchStamped")


def tf_message_layout(frames: Sequence[tuple[str, str, Sequence[float]]]) -> FixedLayout:
    """tf2_msgs/msg/TFMessage of M transforms ``(parent, child, translation xyz m)``.

    Translations are constants of the template; slots "stamp" (all M headers, (N,) ns) and
    "rotation" (N, M, 4) xyzw quaternions of child in parent.
    """
    b = _LayoutBuilder()
    b.u32(len(frames))
    for parent, child, xyz in frames:
        b.stamp()
        b.string(parent)
        b.string(child)
        b.f64s(xyz)
        b.f64("rotation", 4, grouped=True)
    return b.build("tf2_msgs/msg/TFMessage")
