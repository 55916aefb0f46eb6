"""The simulated arms: joint servo gains of the MuJoCo world's actuators (`ARMS`).

Per joint one position actuator (force = kp (q_d − q)) and one velocity actuator (force =
kd (c·q̇_d − q̇), c the velocity feed-forward); `phri_data.robot.world` builds them. Two arms
use this one form:

* ``impedance``: a joint impedance (c = 1, `ImpedanceGains` defaults);
* ``jaco-admittance``: the study robot, a Jaco in admittance mode driven by a velocity PID
  (`jaco_admittance_gains`). Its joint velocity is q̇ = k_e (q_d − q) + c q̇_d + a τ_H: a
  velocity servo of gain kd = 1/a with kp = kd·k_e.

No MuJoCo here: a session config names its arm without importing the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Final

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import ConfigError, RobotError
from phri_data.robot.description import N_JOINTS


def _default_kp() -> tuple[float, ...]:
    return (80.0, 80.0, 60.0, 50.0, 20.0, 20.0, 10.0)


def _default_kd() -> tuple[float, ...]:
    return (12.0, 12.0, 8.0, 7.0, 2.0, 2.0, 1.0)


def _unit_feedforward() -> tuple[float, ...]:
    return (1.0,) * N_JOINTS


@dataclass(frozen=True)
class ImpedanceGains:
    """Joint servo gains, per joint: stiffness kp (N·m/rad), damping kd (N·m·s/rad) and the
    fraction c of the planned joint velocity fed forward (1: a joint impedance)."""

    kp_Nm_per_rad: tuple[float, ...] = field(default_factory=_default_kp)
    kd_Nms_per_rad: tuple[float, ...] = field(default_factory=_default_kd)
    velocity_feedforward: tuple[float, ...] = field(default_factory=_unit_feedforward)

    def __post_init__(self) -> None:
        for name in ("kp_Nm_per_rad", "kd_Nms_per_rad", "velocity_feedforward"):
            values = getattr(self, name)
            if len(values) != N_JOINTS or not all(np.isfinite(v) and v >= 0 for v in values):
                raise RobotError(f"{name} must be 7 finite non-negative gains, got {values}")

    def velocity_control(self, qd_des: NDArray[np.float64]) -> NDArray[np.float64]:
        """The velocity actuators' control c·q̇_d, (..., 7) rad/s."""
        return np.asarray(self.velocity_feedforward) * qd_des

    def torque(
        self,
        q_des: NDArray[np.float64],
        qd_des: NDArray[np.float64],
        q: NDArray[np.float64],
        qd: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """Commanded joint torque kp (q_d − q) + kd (c·q̇_d − q̇), (..., 7) N·m."""
        kp, kd = np.asarray(self.kp_Nm_per_rad), np.asarray(self.kd_Nms_per_rad)
        return kp * (q_des - q) + kd * (self.velocity_control(qd_des) - qd)


JACO_POSITION_GAIN_1_S: Final = 0.487
"""k_e (1/s): joint velocity per rad of lag behind the plan, the study robot's. Fitted
(`phri_data.calibration.arm.fit_arm_response`) to the CoRL 2017 condition-A logs, where the plan
in force is the logged original one; pooled over joints, samples without interaction. The study
code's velocity PID (`pid_trajopt.py` lines 179–185: P = 50, D = 20, on errors in rad, commanded
as deg/s) predicts 0.65 with ideal velocity tracking."""
JACO_VELOCITY_FEEDFORWARD: Final = 0.381
"""c: the fraction of the planned joint velocity the study robot followed (same fit; the PID's
D term predicts 0.26)."""
JACO_ADMITTANCE_RAD_S_PER_NM: Final = (0.0205, 0.0205, 0.0205, 0.0695, 0.184, 0.089, 0.191)
"""a (rad/s per N·m), per joint: joint velocity per N·m of the person's torque, the Jaco's
admittance mode. Fitted (same fit) on the interaction samples of joints 2 and 4–7; joints 1 and
3 pushed above their threshold too seldom (2 and 0 samples) and take joint 2's value (the same
large actuator)."""


def jaco_admittance_gains() -> ImpedanceGains:
    """The study robot as a joint servo: kd = 1/a, kp = kd·k_e, c (`JACO_*`)."""
    kd = tuple(1.0 / a for a in JACO_ADMITTANCE_RAD_S_PER_NM)
    return ImpedanceGains(
        kp_Nm_per_rad=tuple(k * JACO_POSITION_GAIN_1_S for k in kd),
        kd_Nms_per_rad=kd,
        velocity_feedforward=(JACO_VELOCITY_FEEDFORWARD,) * N_JOINTS,
    )


DEFAULT_ARM: Final = "impedance"
"""The arm of a simulated session of a non-study task, and of configs written before format
1.4.0."""
STUDY_ARM: Final = "jaco-admittance"
"""The arm of a simulated session of a study task (the studies' Jaco)."""
ARMS: Final = {DEFAULT_ARM: ImpedanceGains, STUDY_ARM: jaco_admittance_gains}
"""Arm name → its gains (``phri record --arm``)."""


def arm_gains(name: str) -> ImpedanceGains:
    """The gains of arm `name` (`ARMS`); ConfigError naming the valid ones."""
    make = ARMS.get(name)
    if make is None:
        raise ConfigError(f"arm {name!r}: choose one of {', '.join(ARMS)}")
    return make()
