"""Keep-out zones of the study tasks: where a simulated person presses the e-stop.

A zone is a set of end-effector poses the person does not want the robot to enter: a region
of the world frame (m; the table top is z = 0, the arm's base at the origin) for the EE
(link 7 origin), or for the cup task a range of orientations (`entered` takes both):

* ``laptop`` and ``human``: the inner `ESTOP_RADIUS_M` = 0.3 m of their feature's keep-out
  disc (`phri_data.tasks.features`: the study code's ``OBS_CENTER`` / ``HUMAN_CENTER``,
  r = 0.4 m), as a vertical cylinder from the table up (the feature, like the viewer's
  `Scene`, measures xy distance only). The feature's cost starts at 0.4 m and the θ*-optimal
  plan grazes that edge (closest 0.395 m), while the θ0 plan passes 0.15 m (laptop) and
  0.03 m (human) from the centre: the person stops a robot over the object itself;
* ``cup``: the cup tilted more than `SPILL_TILT_RAD` = 20° from upright (its axis, the EE
  x-axis of the cup feature, more than 20° from world ±z): an 8 cm wide cup filled to 1.5 cm
  below its rim spills past atan(1.5 / 4) ≈ 20°. The θ0 plan tilts it up to 54°, the
  θ*-optimal plan at most 9°. (No region of space serves: the two plans' EE paths are never
  more than 8 cm apart);
* ``table``, ``hri-table`` and ``cup-table`` (pick_basic → place_lower / place_pose): a box
  over the middle of the path more than 0.25 m above the table, where the θ0 plan carries
  the object high (z ≈ 0.30–0.44 m) and the θ*-optimal plan of the table feature stays
  below 0.21 m: x ∈ [−0.75, −0.45], y ∈ [−0.45, −0.05], z ∈ [0.25, 0.60] m.

The cup and table zones and the 0.3 m radius are this package's choice (the studies had no
e-stop); the other tasks have none (`keepout_zone` returns None).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from phri_data.tasks import features as feat


@dataclass(frozen=True)
class CylinderZone:
    """A vertical cylinder: xy distance to ``center_world_m`` (x, y, ·) below ``radius_m``,
    z at or above ``floor_world_m`` (m, world frame)."""

    center_world_m: tuple[float, float, float]
    radius_m: float
    floor_world_m: float = 0.0

    def contains(self, pos_world_m: ArrayLike) -> NDArray[np.bool_]:
        """Whether each position (N, 3) or (3,) m, world frame, lies inside."""
        p = np.asarray(pos_world_m, dtype=np.float64)
        d = p[..., :2] - np.asarray(self.center_world_m[:2])
        inside: NDArray[np.bool_] = (np.hypot(d[..., 0], d[..., 1]) < self.radius_m) & (
            p[..., 2] >= self.floor_world_m
        )
        return inside

    def entered(self, pos_world_m: ArrayLike, rot_world: ArrayLike) -> bool:
        """Whether an EE pose (position (3,) m, rotation (3, 3), world) is inside."""
        return bool(self.contains(pos_world_m))

    def to_dict(self) -> dict[str, object]:
        """JSON-able description (logged with the session's protocol)."""
        return {
            "shape": "cylinder",
            "center_world_m": list(self.center_world_m),
            "radius_m": self.radius_m,
            "floor_world_m": self.floor_world_m,
        }


@dataclass(frozen=True)
class BoxZone:
    """An axis-aligned box of the world frame: ``low_world_m`` ≤ p ≤ ``high_world_m`` (m)."""

    low_world_m: tuple[float, float, float]
    high_world_m: tuple[float, float, float]

    def contains(self, pos_world_m: ArrayLike) -> NDArray[np.bool_]:
        """Whether each position (N, 3) or (3,) m, world frame, lies inside."""
        p = np.asarray(pos_world_m, dtype=np.float64)
        inside: NDArray[np.bool_] = np.all(
            (p >= np.asarray(self.low_world_m)) & (p <= np.asarray(self.high_world_m)), axis=-1
        )
        return inside

    def entered(self, pos_world_m: ArrayLike, rot_world: ArrayLike) -> bool:
        """Whether an EE pose (position (3,) m, rotation (3, 3), world) is inside."""
        return bool(self.contains(pos_world_m))

    def to_dict(self) -> dict[str, object]:
        """JSON-able description (logged with the session's protocol)."""
        return {
            "shape": "box",
            "low_world_m": list(self.low_world_m),
            "high_world_m": list(self.high_world_m),
        }


@dataclass(frozen=True)
class TiltZone:
    """Orientations with the EE x-axis (a held cup's axis) more than ``max_tilt_rad`` from
    the world vertical (either way up, as the cup feature counts |x_x| + |x_y|)."""

    max_tilt_rad: float

    def tilt_rad(self, rot_world: ArrayLike) -> float:
        """Angle (rad) between the EE x-axis, column 0 of a rotation (3, 3), and world ±z."""
        x_z = float(np.asarray(rot_world, dtype=np.float64)[2, 0])
        return float(np.arccos(min(abs(x_z), 1.0)))

    def entered(self, pos_world_m: ArrayLike, rot_world: ArrayLike) -> bool:
        """Whether an EE pose (position (3,) m, rotation (3, 3), world) is inside."""
        return self.tilt_rad(rot_world) > self.max_tilt_rad

    def to_dict(self) -> dict[str, object]:
        """JSON-able description (logged with the session's protocol)."""
        return {"shape": "tilt", "axis": "ee_x", "max_tilt_rad": self.max_tilt_rad}


KeepOutZone = CylinderZone | BoxZone | TiltZone

ESTOP_RADIUS_M: Final = 0.3
"""Radius (m) of the laptop / human e-stop cylinders (module docstring; this package's)."""
LAPTOP_ZONE: Final = CylinderZone(feat.LAPTOP_CENTER_WORLD_M, ESTOP_RADIUS_M)
HUMAN_ZONE: Final = CylinderZone(feat.HUMAN_CENTER_WORLD_M, ESTOP_RADIUS_M)
SPILL_TILT_RAD: Final = float(np.deg2rad(20.0))
"""Tilt (rad) past which a held cup spills (module docstring; this package's)."""
CUP_SPILL_ZONE: Final = TiltZone(SPILL_TILT_RAD)
HIGH_OVER_TABLE_ZONE: Final = BoxZone((-0.75, -0.45, 0.25), (-0.45, -0.05, 0.60))

_ZONES: Final[dict[str, KeepOutZone]] = {
    "laptop": LAPTOP_ZONE,
    "human": HUMAN_ZONE,
    "cup": CUP_SPILL_ZONE,
    "table": HIGH_OVER_TABLE_ZONE,
    "hri-table": HIGH_OVER_TABLE_ZONE,
    "cup-table": HIGH_OVER_TABLE_ZONE,
}


def keepout_zone(task_name: str) -> KeepOutZone | None:
    """The keep-out zone of a task by registry name (module docstring), None if it has none."""
    return _ZONES.get(task_name)
