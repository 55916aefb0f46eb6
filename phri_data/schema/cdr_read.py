"""Read the project's variable-size CDR messages back (the inverse of `cdr_generic`'s encoders).

`CdrReader` is a bounds-checked little-endian plain-CDR reader over one payload (ROS 2's
``cdr`` message encoding: a 4-byte encapsulation header, then fields aligned to their size
counted from the byte after the header). The functions below decode the low-rate topics
(`phri_data.schema.topics`): nav_msgs/Path, trajectory_msgs/JointTrajectory,
std_msgs/Float64MultiArray and std_msgs/String. Their layout is fixed by the ROS type, so they
read any writer's little-endian payload of these types; an overrun, a missing NUL or bad UTF-8
raises `DatasetError` naming ``where``. One decoder per layout: the session decoder
(`phri_data.store.mcapfile.decode`) and the viewer (`phri_data.viz.streams`) both use these.
"""

from __future__ import annotations

import struct

import numpy as np

from phri_data.errors import DatasetError

NS_PER_S = 1_000_000_000


class CdrReader:
    """Little-endian plain CDR reader over one payload (after its 4-byte encapsulation header);
    alignment counts from the byte after the header. Overruns raise DatasetError."""

    def __init__(self, data: bytes, where: str) -> None:
        if len(data) < 4 or data[:2] != b"\x00\x01":
            raise DatasetError(f"{where}: not a little-endian CDR payload")
        self.data, self.pos, self.where = data, 4, where

    def _take(self, size: int, align: int) -> int:
        self.pos += -(self.pos - 4) % align
        start, self.pos = self.pos, self.pos + size
        if size < 0 or self.pos > len(self.data):
            raise DatasetError(f"{self.where}: payload ends early (byte {start} + {size})")
        return start

    def u32(self) -> int:
        return int(struct.unpack_from("<I", self.data, self._take(4, 4))[0])

    def time_ns(self) -> int:
        """builtin_interfaces/Time or Duration (int32 sec, uint32 nanosec) as int ns."""
        sec, nsec = struct.unpack_from("<iI", self.data, self._take(8, 4))
        return int(sec) * NS_PER_S + int(nsec)

    def string(self) -> str:
        n = self.u32()
        raw = self.data[self._take(n, 1) : self.pos]
        if n == 0 or raw[-1:] != b"\0":
            raise DatasetError(f"{self.where}: string is not NUL-terminated")
        try:
            return raw[:-1].decode("utf-8")
        except UnicodeDecodeError as err:
            raise DatasetError(f"{self.where}: string is not UTF-8") from err

    def f64s(self, n: int) -> np.ndarray:
        if n == 0:
            return np.zeros(0)
        start = self._take(8 * n, 8)
        return np.frombuffer(self.data, "<f8", count=n, offset=start).astype(np.float64)

    def f64_seq(self) -> np.ndarray:
        return self.f64s(self.count(8))

    def count(self, item_bytes: int) -> int:
        n = self.u32()
        if n * item_bytes > len(self.data) - self.pos:
            raise DatasetError(f"{self.where}: sequence of {n} elements overruns the payload")
        return n


def path_points(data: bytes, where: str) -> tuple[np.ndarray, np.ndarray]:
    """nav_msgs/Path -> pose stamps (W,) int64 ns, positions (W, 3) m."""
    r = CdrReader(data, where)
    r.time_ns()
    r.string()
    n = r.count(16)
    stamps, xyz = np.zeros(n, np.int64), np.zeros((n, 3))
    for i in range(n):
        stamps[i] = r.time_ns()
        r.string()
        pose = r.f64s(7)
        xyz[i] = pose[:3]
    return stamps, xyz


def trajectory_points(data: bytes, where: str) -> tuple[np.ndarray, np.ndarray]:
    """trajectory_msgs/JointTrajectory -> time_from_start (W,) int64 ns, positions (W, J) rad."""
    r = CdrReader(data, where)
    r.time_ns()
    r.string()
    names = [r.string() for _ in range(r.count(5))]
    n = r.count(20)
    offsets, positions = np.zeros(n, np.int64), np.zeros((n, len(names)))
    for i in range(n):
        pos = r.f64_seq()
        for _ in range(3):  # velocities, accelerations, effort
            r.f64_seq()
        if pos.size != len(names):
            raise DatasetError(f"{where}: point {i} has {pos.size} positions, {len(names)} joints")
        positions[i] = pos
        offsets[i] = r.time_ns()
    return offsets, positions


def float64_array(data: bytes, where: str) -> np.ndarray:
    """std_msgs/Float64MultiArray -> its data (N,) float64 (the layout's dimensions skipped)."""
    r = CdrReader(data, where)
    for _ in range(r.count(12)):  # dimensions: label, size, stride
        r.string()
        r.u32()
        r.u32()
    r.u32()  # data_offset
    return r.f64_seq()


def string_data(data: bytes, where: str) -> str:
    """std_msgs/String -> its text."""
    return CdrReader(data, where).string()
