"""The MuJoCo world: the twin URDF plus joint servo actuators, gravity compensation and EE sensors.

The joint controller runs inside MuJoCo so that a whole block of physics steps can be rolled out
in C (`mujoco.rollout`): per joint one position actuator (force = kp (q_d − q)) and one velocity
actuator (force = kd (c·q̇_d − q̇), c the velocity feed-forward). Two arms (`ARMS`) use this one
form:

* ``impedance``: a joint impedance (c = 1, `ImpedanceGains` defaults);
* ``jaco-admittance``: the study robot, a Jaco in admittance mode driven by a velocity PID
  (`JACO_ADMITTANCE`). Its joint velocity is q̇ = k_e (q_d − q) + c q̇_d + a τ_H: a velocity servo
  of gain kd = 1/a with kp = kd·k_e.

Bodies are gravity-compensated (``gravcomp = 1``). Contacts are disabled: the arm touches nothing
in these tasks and the human acts through `xfrc_applied` on the EE body.

Control vector (14,): ``[q_desired_rad (7), c·qd_desired_rad_s (7)]``
(`ImpedanceGains.velocity_control`).
Sensors (sensordata, 7,): ``[ee_pos_world_m (3), ee_quat_world_wxyz (4)]`` of link 7's origin.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Final

import mujoco
import numpy as np
from numpy.typing import NDArray

from phri_data.errors import ConfigError, RobotError
from phri_data.robot.description import EE_LINK, JOINT_NAMES, N_JOINTS, urdf_text

PHYSICS_DT_S = 0.001
"""Physics step (s): 1 kHz."""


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


@dataclass
class ArmWorld:
    """A compiled MuJoCo model of the twin and the indices a session loop needs."""

    gains: ImpedanceGains = field(default_factory=ImpedanceGains)
    armature_kg_m2: float = 0.05

    def __post_init__(self) -> None:
        self.model = build_model(self.gains, self.armature_kg_m2)
        self.data = mujoco.MjData(self.model)
        self.ee_body_id = int(self.model.body(EE_LINK).id)
        self.qpos_adr = np.array(
            [self.model.jnt_qposadr[self.model.joint(n).id] for n in JOINT_NAMES]
        )
        self.qvel_adr = np.array(
            [self.model.jnt_dofadr[self.model.joint(n).id] for n in JOINT_NAMES]
        )

    def reset(self, q_rad: NDArray[np.float64]) -> None:
        """Put the arm at rest at q (7,), commanding it to hold that pose."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self.qpos_adr] = q_rad
        self.data.ctrl[:N_JOINTS] = q_rad
        self.data.ctrl[N_JOINTS:] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def ee_position(self) -> NDArray[np.float64]:
        """Current EE (link 7 origin) position in world, (3,) m."""
        return np.array(self.data.sensordata[:3])


def build_model(gains: ImpedanceGains, armature_kg_m2: float = 0.05) -> mujoco.MjModel:
    """Compile the URDF with impedance actuators, gravity compensation and EE sensors."""
    try:
        spec = mujoco.MjSpec.from_string(urdf_text())
    except ValueError as err:
        raise RobotError(f"MuJoCo cannot parse the robot description: {err}") from err
    spec.option.timestep = PHYSICS_DT_S
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    for body in spec.bodies:
        body.gravcomp = 1.0
    for joint in spec.joints:
        joint.armature = armature_kg_m2
    # position actuators (force kp (ctrl - q)) for ctrl[0:7], velocity ones (kd (ctrl - qd)) after
    for suffix, gains_of_joint, bias_index in (
        ("position", gains.kp_Nm_per_rad, 1),
        ("velocity", gains.kd_Nms_per_rad, 2),
    ):
        for name, gain in zip(JOINT_NAMES, gains_of_joint, strict=True):
            act = spec.add_actuator(name=f"{name}_{suffix}", target=name)
            act.trntype = mujoco.mjtTrn.mjTRN_JOINT
            act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
            act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
            act.gainprm[0] = gain
            act.biasprm[bias_index] = -gain
            act.ctrllimited = False
    site = spec.body(EE_LINK).add_site(name="ee")
    site.pos = [0.0, 0.0, 0.0]
    spec.add_sensor(
        name="ee_pos",
        type=mujoco.mjtSensor.mjSENS_FRAMEPOS,
        objtype=mujoco.mjtObj.mjOBJ_SITE,
        objname="ee",
    )
    spec.add_sensor(
        name="ee_quat",
        type=mujoco.mjtSensor.mjSENS_FRAMEQUAT,
        objtype=mujoco.mjtObj.mjOBJ_SITE,
        objname="ee",
    )
    try:
        return spec.compile()
    except ValueError as err:
        raise RobotError(f"MuJoCo cannot compile the robot description: {err}") from err
