"""The arm description: one URDF file is the source of truth for MuJoCo, pinocchio and Rerun.

Conventions
-----------
* Joint angles ``q`` are in the URDF convention of ``assets/j2s7s300_twin.urdf`` (rad), shape (7,).
* The CoRL 2017 / HRI 2018 study logs use the Kinova convention, which differs on joint 3 only:
  ``q_urdf = q_study + STUDY_JOINT_OFFSET_RAD`` (``+pi`` on index 2).
* The end effector for task features is the frame of ``j2s7s300_link_7`` (as in the study code);
  the grasp point where the simulated human pushes is the same frame.
* World frame: z up, the robot base at the origin (metres).
"""

from __future__ import annotations

from functools import cache
from importlib.resources import files
from pathlib import Path
from typing import Final

import numpy as np
from numpy.typing import NDArray

ROBOT_NAME: Final = "j2s7s300"
N_JOINTS: Final = 7
JOINT_NAMES: Final = tuple(f"j2s7s300_joint_{i}" for i in range(1, 8))
BASE_LINK: Final = "j2s7s300_link_base"
LINK_NAMES: Final = (BASE_LINK, *(f"j2s7s300_link_{i}" for i in range(1, 8)))
EE_LINK: Final = "j2s7s300_link_7"
FIXED_CHILD_LINKS: Final = (
    "j2s7s300_link_finger_1",
    "j2s7s300_link_finger_2",
    "j2s7s300_link_finger_3",
    "j2s7s300_end_effector",
)

STUDY_JOINT_OFFSET_RAD: Final = np.array([0.0, 0.0, np.pi, 0.0, 0.0, 0.0, 0.0])
"""Add to study-logged joint angles (rad) to get URDF angles; see the datasets README."""

INTERACTION_THRESHOLD_NM: Final = np.array([8.0, 8.0, 8.0, 2.0, 1.0, 1.0, 1.0])
"""Per-joint |τ_H| (N·m) above which a torque component counts as interaction; components at or
below it are zeroed ("cleaned"). The CoRL 2017 robot's values once at the start
(`abajcsy/iact_control` branch ``master``, ``src/pid_trajopt.py``, ``joint_torques_callback``:
8 N·m, 2 N·m on joint 4, 1 N·m on joints 5–7). The HRI 2018 robot (branch ``icra2017``) used
2.5 N·m on joint 4; its logs are already cleaned, so replay never re-thresholds them."""


def urdf_path() -> Path:
    """Path of the packaged twin URDF."""
    return Path(str(files("phri_data.robot") / "assets" / "j2s7s300_twin.urdf"))


@cache
def urdf_text() -> str:
    """The URDF as a string (what `/robot_description` carries)."""
    return urdf_path().read_text(encoding="utf-8")


def study_to_urdf(q_study_rad: NDArray[np.float64]) -> NDArray[np.float64]:
    """Convert study-logged joint angles (..., 7) to URDF angles (..., 7)."""
    out: NDArray[np.float64] = np.asarray(q_study_rad, dtype=np.float64) + STUDY_JOINT_OFFSET_RAD
    return out


def urdf_to_study(q_urdf_rad: NDArray[np.float64]) -> NDArray[np.float64]:
    """Inverse of `study_to_urdf`."""
    out: NDArray[np.float64] = np.asarray(q_urdf_rad, dtype=np.float64) - STUDY_JOINT_OFFSET_RAD
    return out
