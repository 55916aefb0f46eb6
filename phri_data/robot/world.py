"""The MuJoCo world: the twin URDF plus joint servo actuators, gravity compensation and EE sensors.

The joint controller runs inside MuJoCo so that a whole block of physics steps can be rolled out
in C (`mujoco.rollout`): per joint one position actuator (force = kp (q_d − q)) and one velocity
actuator (force = kd (c·q̇_d − q̇), c the velocity feed-forward). The gains are an arm's
(`phri_data.robot.arms.ARMS`: the joint impedance and the study's Jaco in admittance mode).

Bodies are gravity-compensated (``gravcomp = 1``). Contacts are disabled: the arm touches nothing
in these tasks and the human acts through `xfrc_applied` on the EE body.

Control vector (14,): ``[q_desired_rad (7), c·qd_desired_rad_s (7)]``
(`ImpedanceGains.velocity_control`).
Sensors (sensordata, 7,): ``[ee_pos_world_m (3), ee_quat_world_wxyz (4)]`` of link 7's origin.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import NDArray

from phri_data.errors import RobotError
from phri_data.robot.arms import ImpedanceGains
from phri_data.robot.description import EE_LINK, JOINT_NAMES, N_JOINTS, urdf_text

PHYSICS_DT_S = 0.001
"""Physics step (s): 1 kHz."""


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
