"""The four CoRL 2017 study tasks and the two HRI 2018 tasks (`kind = "objective"`).

Each CoRL task has two features, ``("efficiency", <task feature>)`` (see
`phri_data.tasks.features`), cost form (the planner minimises θᵀΦ). θ = [1, w]: the efficiency
weight is fixed at 1 (gain 0, clip [1, 1]); the task weight starts at θ0 = 0 and is clipped to
[0, θ*_task].

| task     | id | feature | start → goal               | θ*       | gain α |
|----------|----|---------|----------------------------|----------|--------|
| `human`  | 0  | human   | pick_shelf → place_higher  | [1, 10]  | 100    |
| `cup`    | 1  | cup     | pick_shelf → place_lower   | [1, 1]   | 2      |
| `table`  | 2  | table   | pick_basic → place_lower   | [1, 1]   | 2      |
| `laptop` | 3  | laptop  | pick_basic → place_higher  | [1, 10]  | 100    |

The study gives θ* and α for cup, table and laptop (docs/simulation.md); the familiarisation
task ``human`` has the same keep-out form as ``laptop`` (disc of 0.4 m around (0, 0.2)), so it takes
the laptop's θ* = 10 and α = 100 (a choice of this package, not a study number).

HRI 2018 (Bajcsy et al., "Learning from Physical Human Corrections, One Feature at a Time"):
the robot's hypothesis space held *both* the cup and the table feature in both of its tasks
(``learnWeights``, trajopt_planner.py lines 738-755 of branch ``icra2017``: the study's task
numbers 1 and 2 are its ``numFeat``, both run as ``EXP_TASK``), so both are registered with the
features (efficiency, cup, table) (`study` = ``"hri2018"``, `study_task_id` in that study's
numbering), and the study's T = 20 s (``self.T = 20.0``, pid_trajopt.py line 148), a waypoint
every 0.5 s → 41 waypoints:

| task        | id | wanted            | start → goal                   | θ*        | α         |
|-------------|----|-------------------|--------------------------------|-----------|-----------|
| `hri-table` | 1  | table only        | pick_basic → place_lower       | [1, 0, 1] | [0, 2, 2] |
| `cup-table` | 2  | cup and table     | pick_basic_EEtilt → place_pose | [1, 1, 1] | [0, 2, 2] |

Sources: ``hri-table`` has the CoRL `table` task's start and goal (pid_trajopt.py lines 166-178:
``pick_basic`` → ``place_lower`` when ``numFeat`` is 1). For ``cup-table`` start and goal are
the first and last waypoints of the study's original (t = 0) task-2 plans, identical in all 48
of its ``replanned/*.json`` logs: the start is pick_basic with the wrist turned to 200° (the
study code's ``pick_basic_EEtilt``, so that the cup starts tilted); the study planned task 2 to
an EE *pose* goal, and its plan ends at ``place_pose`` (within ~10° of place_lower; later
replans end elsewhere near it). Gains and maximum weights are the study code's (2.0 and 1.0,
lines 733-734). θ* is the maximum weight on each feature the person was asked to correct and 0
on the cup in task 1 (inferred from the task instructions, the HRI 2018 code stores no θ*), the
same convention as the CoRL tasks (θ* = MAX_WEIGHTS). The study clipped these weights to
[−1, 1]; the task's own clip is [0, θ_max] and the ``hri2018`` learner profile widens it to
[−θ_max, θ_max] (`phri_data.learners.profiles.study`).

Start/goal configurations are the study's, in degrees and its logged joint convention
(`STUDY_CONFIGS_DEG`), converted to URDF radians by adding `STUDY_JOINT_OFFSET_RAD`.
Timing of the CoRL tasks: T = 15 s, a waypoint every 0.5 s → 31 waypoints (start = waypoint 0,
goal = 30).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Final, Literal

import numpy as np

from phri_data.errors import TaskError
from phri_data.robot.description import STUDY_JOINT_OFFSET_RAD
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import features as feat
from phri_data.tasks.base import (
    Array,
    Scene,
    check_task_fields,
    n_waypoints_of,
    table_scene,
    theta_array,
)

STUDY_CONFIGS_DEG: Final = {
    "pick_shelf": (210.8, 241.0, 209.2, 97.8, 316.8, 91.9, 322.8),
    "pick_basic": (104.2, 151.6, 183.8, 101.8, 224.2, 216.9, 310.8),
    "place_lower": (210.8, 101.6, 192.0, 114.7, 222.2, 246.1, 322.0),
    "place_higher": (210.5, 118.5, 192.5, 105.4, 229.15, 245.47, 316.4),
    "pick_basic_EEtilt": (104.2, 151.6, 183.8, 101.8, 224.2, 216.9, 200.0),
    "place_pose": (204.79, 100.09, 181.67, 114.2, 232.47, 235.77, 311.67),
}
"""Study start/goal configurations (degrees, study-logged joint convention)."""

STUDY_DURATION_S: Final = 15.0
"""T of the CoRL 2017 robot (s)."""
HRI_DURATION_S: Final = 20.0
"""T of the HRI 2018 robot (s; pid_trajopt.py line 148 of branch icra2017)."""
STUDY_WAYPOINT_DT_S: Final = 0.5


def study_config_rad(name: str) -> tuple[float, ...]:
    """URDF joint angles (7,) rad of a named study configuration (degrees + joint-3 offset)."""
    try:
        deg = STUDY_CONFIGS_DEG[name]
    except KeyError:
        valid = ", ".join(sorted(STUDY_CONFIGS_DEG))
        raise TaskError(f"unknown study configuration {name!r}; valid: {valid}") from None
    q = np.deg2rad(np.asarray(deg, dtype=np.float64)) + STUDY_JOINT_OFFSET_RAD
    return tuple(float(v) for v in q)


@dataclass(frozen=True)
class StudyTask:
    """A study task: data plus the pure feature functions of `phri_data.tasks.features`.

    Fields are immutable tuples; angles in URDF radians, centres in world metres. Any subset of
    ``features.FEATURE_NAMES`` may be used as `feature_names` (the study tasks use two).
    """

    name: str
    study_task_id: int
    feature_names: tuple[str, ...]
    theta0: tuple[float, ...]
    theta_star: tuple[float, ...]
    update_gain: tuple[float, ...]
    theta_min: tuple[float, ...]
    theta_max: tuple[float, ...]
    start_q_rad: tuple[float, ...]
    goal_q_rad: tuple[float, ...]
    duration_s: float = STUDY_DURATION_S
    waypoint_dt_s: float = STUDY_WAYPOINT_DT_S
    laptop_center_world_m: tuple[float, float, float] = feat.LAPTOP_CENTER_WORLD_M
    human_center_world_m: tuple[float, float, float] = feat.HUMAN_CENTER_WORLD_M
    keepout_radius_m: float = feat.KEEPOUT_RADIUS_M
    study: str = "corl2017"
    """Which study defines the task (and numbers `study_task_id`): "corl2017" or "hri2018"."""
    kind: Literal["objective"] = field(default="objective", init=False)

    def __post_init__(self) -> None:
        bad = [n for n in self.feature_names if n not in feat.FEATURE_NAMES]
        if bad or not self.feature_names:
            raise TaskError(
                f"task {self.name!r}: feature_names {self.feature_names} must be a non-empty "
                f"subset of {feat.FEATURE_NAMES}"
            )
        check_task_fields(self)
        if not (np.isfinite(self.keepout_radius_m) and self.keepout_radius_m > 0):
            raise TaskError(
                f"task {self.name!r}: keepout_radius_m must be > 0, got {self.keepout_radius_m}"
            )

    @property
    def n_waypoints(self) -> int:
        """T / dt + 1 = 31 for the study timing."""
        return n_waypoints_of(self.duration_s, self.waypoint_dt_s)

    def waypoint_times_s(self) -> Array:
        """(W,) seconds from the plan start: 0, 0.5, ..., 15."""
        return np.arange(self.n_waypoints, dtype=np.float64) * self.waypoint_dt_s

    def features(self, xi: Array, kinematics: ArmKinematics, *, smoothing: float = 0.0) -> Array:
        """Φ(ξ) (F,) of joint waypoints xi (W, 7), URDF rad (smoothing: see `features`)."""
        return feat.evaluate(
            self.feature_names,
            xi,
            kinematics,
            laptop_center_m=self.laptop_center_world_m,
            human_center_m=self.human_center_world_m,
            keepout_radius_m=self.keepout_radius_m,
            smoothing=smoothing,
        )

    def features_and_gradients(
        self, xi: Array, kinematics: ArmKinematics, *, smoothing: float = 0.0
    ) -> tuple[Array, Array]:
        """Φ(ξ) (F,) and ∂Φ/∂ξ (F, W, 7)."""
        return feat.evaluate_with_gradients(
            self.feature_names,
            xi,
            kinematics,
            laptop_center_m=self.laptop_center_world_m,
            human_center_m=self.human_center_world_m,
            keepout_radius_m=self.keepout_radius_m,
            smoothing=smoothing,
        )

    def cost(self, theta: Sequence[float] | Array, xi: Array, kinematics: ArmKinematics) -> float:
        """θᵀΦ(ξ)."""
        th = theta_array(theta, len(self.feature_names))
        return float(th @ self.features(xi, kinematics))

    def clip_theta(self, theta: Sequence[float] | Array) -> Array:
        """θ clipped to [theta_min, theta_max] (efficiency stays at 1)."""
        th = theta_array(theta, len(self.feature_names))
        return np.clip(th, self.theta_min, self.theta_max).astype(np.float64)

    def scene(self, kinematics: ArmKinematics) -> Scene:
        """Table plane z = 0, the keep-out disc of a laptop/human feature, start/goal EE poses."""
        keepout: tuple[float, float, float] | None = None
        if "laptop" in self.feature_names:
            keepout = self.laptop_center_world_m
        elif "human" in self.feature_names:
            keepout = self.human_center_world_m
        return table_scene(
            kinematics,
            self.start_q_rad,
            self.goal_q_rad,
            self.human_center_world_m,
            keepout_center_world_m=keepout,
            keepout_radius_m=self.keepout_radius_m,
        )


def _study_task(
    name: str, task_id: int, feature: str, start: str, goal: str, w_star: float, gain: float
) -> StudyTask:
    return StudyTask(
        name=name,
        study_task_id=task_id,
        feature_names=("efficiency", feature),
        theta0=(1.0, 0.0),
        theta_star=(1.0, w_star),
        update_gain=(0.0, gain),
        theta_min=(1.0, 0.0),
        theta_max=(1.0, w_star),
        start_q_rad=study_config_rad(start),
        goal_q_rad=study_config_rad(goal),
    )


HUMAN: Final = _study_task("human", 0, "human", "pick_shelf", "place_higher", 10.0, 100.0)
CUP: Final = _study_task("cup", 1, "cup", "pick_shelf", "place_lower", 1.0, 2.0)
TABLE: Final = _study_task("table", 2, "table", "pick_basic", "place_lower", 1.0, 2.0)
LAPTOP: Final = _study_task("laptop", 3, "laptop", "pick_basic", "place_higher", 10.0, 100.0)


def _hri_task(
    name: str, task_id: int, start: str, goal: str, theta_star: tuple[float, float, float]
) -> StudyTask:
    return StudyTask(
        name=name,
        study_task_id=task_id,
        feature_names=("efficiency", "cup", "table"),
        theta0=(1.0, 0.0, 0.0),
        theta_star=theta_star,
        update_gain=(0.0, 2.0, 2.0),
        theta_min=(1.0, 0.0, 0.0),
        theta_max=(1.0, 1.0, 1.0),
        start_q_rad=study_config_rad(start),
        goal_q_rad=study_config_rad(goal),
        duration_s=HRI_DURATION_S,
        study="hri2018",
    )


HRI_TABLE: Final = _hri_task("hri-table", 1, "pick_basic", "place_lower", (1.0, 0.0, 1.0))
CUP_TABLE: Final = _hri_task("cup-table", 2, "pick_basic_EEtilt", "place_pose", (1.0, 1.0, 1.0))
STUDY_TASKS: Final = (HUMAN, CUP, TABLE, LAPTOP, HRI_TABLE, CUP_TABLE)
