"""Keep-out zones of the study tasks: where a simulated person presses the e-stop.

A zone is a region of the world frame (m; the table top is z = 0, the arm's base at the
origin) that the person does not want the robot's end effector (link 7 origin) to enter:

* ``laptop`` and ``human``: the inner `ESTOP_RADIUS_M` = 0.3 m of their feature's keep-out
  disc (`phri_data.tasks.features`: the study code's ``OBS_CENTER`` / ``HUMAN_CENTER``,
  r = 0.4 m), as a vertical cylinder from the table up (the feature, like the viewer's
  `Scene`, measures xy distance only). The feature's cost starts at 0.4 m and the θ*-optimal
  plan grazes that edge (closest 0.395 m), while the θ0 plan passes 0.15 m (laptop) and
  0.03 m (human) from the centre: the person stops a robot over the object itself;
* ``cup``: the person's disc (``HUMAN_CENTER``, 0.3 m): the study's pick_shelf → place_lower
  motion passes it whatever the weights, so this e-stop is a safety stop that says nothing
  about the cup weight;
* ``table``, ``hri-table`` and ``cup-table`` (pick_basic → place_lower / place_pose): a box
  over the middle of the path more than 0.25 m above the table, where the θ0 plan carries
  the object high (z ≈ 0.30–0.44 m) and the θ*-optimal plan of the table feature stays
  below 0.21 m: x ∈ [−0.75, −0.45], y ∈ [−0.45, −0.05], z ∈ [0.25, 0.60] m.

The cup and table zones are this package's choice (the studies had no e-stop); the other
tasks have none (`keepout_zone` returns None).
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

    def to_dict(self) -> dict[str, object]:
        """JSON-able description (logged with the session's protocol)."""
        return {
            "shape": "box",
            "low_world_m": list(self.low_world_m),
            "high_world_m": list(self.high_world_m),
        }


KeepOutZone = CylinderZone | BoxZone

ESTOP_RADIUS_M: Final = 0.3
"""Radius (m) of the laptop / human e-stop cylinders (module docstring; this package's)."""
LAPTOP_ZONE: Final = CylinderZone(feat.LAPTOP_CENTER_WORLD_M, ESTOP_RADIUS_M)
HUMAN_ZONE: Final = CylinderZone(feat.HUMAN_CENTER_WORLD_M, ESTOP_RADIUS_M)
HIGH_OVER_TABLE_ZONE: Final = BoxZone((-0.75, -0.45, 0.25), (-0.45, -0.05, 0.60))

_ZONES: Final[dict[str, KeepOutZone]] = {
    "laptop": LAPTOP_ZONE,
    "human": HUMAN_ZONE,
    "cup": HUMAN_ZONE,
    "table": HIGH_OVER_TABLE_ZONE,
    "hri-table": HIGH_OVER_TABLE_ZONE,
    "cup-table": HIGH_OVER_TABLE_ZONE,
}


def keepout_zone(task_name: str) -> KeepOutZone | None:
    """The keep-out zone of a task by registry name (module docstring), None if it has none."""
    return _ZONES.get(task_name)
