"""Forward kinematics, Jacobians and per-joint transforms of the twin, computed by pinocchio.

All positions are in the world (= base) frame in metres; rotations are 3x3 matrices mapping
link-frame vectors to world; quaternions are (x, y, z, w). Jacobians are 6x7 in
``LOCAL_WORLD_ALIGNED`` form: rows 0-2 linear velocity of the link-7 origin (m/s per rad/s),
rows 3-5 angular velocity (rad/s per rad/s), both expressed in world axes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from xml.etree import ElementTree

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from phri_data.errors import RobotError
from phri_data.robot.description import EE_LINK, JOINT_NAMES, N_JOINTS, urdf_text
from phri_data.robot.rotations import quat_from_rpy, quat_mul

Array = NDArray[np.float64]


@dataclass(frozen=True)
class JointOrigin:
    """Fixed part of one URDF joint: child pose in the parent frame at q = 0."""

    name: str
    parent_link: str
    child_link: str
    xyz_m: tuple[float, float, float]
    quat_xyzw: tuple[float, float, float, float]
    movable: bool


def _build_model(urdf: str) -> pin.Model:
    try:
        return pin.buildModelFromXML(urdf)
    except (RuntimeError, ValueError) as err:
        raise RobotError(f"pinocchio cannot load the robot description: {err}") from err


@dataclass
class ArmKinematics:
    """Pinocchio kinematics of an arm URDF (default: the packaged twin).

    Not thread-safe (it owns one `pinocchio.Data`); create one per worker.
    """

    urdf: str = field(default_factory=urdf_text)
    ee_frame: str = EE_LINK

    def __post_init__(self) -> None:
        self.model = _build_model(self.urdf)
        if self.model.nq != N_JOINTS:
            raise RobotError(
                f"expected a {N_JOINTS}-DoF arm, the description has nq={self.model.nq}"
            )
        self.data = self.model.createData()
        if not self.model.existFrame(self.ee_frame):
            raise RobotError(f"robot description has no frame {self.ee_frame!r}")
        self.ee_frame_id = self.model.getFrameId(self.ee_frame)
        self.lower_rad = np.array(self.model.lowerPositionLimit, dtype=np.float64)
        self.upper_rad = np.array(self.model.upperPositionLimit, dtype=np.float64)
        self.joint_origins = _joint_origins(self.urdf)

    def _check(self, q: Array) -> Array:
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (N_JOINTS,):
            raise RobotError(f"joint vector must have shape (7,), got {q.shape}")
        return q

    def ee_pose(self, q: Array) -> tuple[Array, Array]:
        """(position (3,), rotation (3, 3)) of the EE frame in world for joint angles q (7,)."""
        pin.framesForwardKinematics(self.model, self.data, self._check(q))
        placement = self.data.oMf[self.ee_frame_id]
        return np.array(placement.translation), np.array(placement.rotation)

    def ee_position(self, q: Array) -> Array:
        """EE position (3,) in world, metres."""
        return self.ee_pose(q)[0]

    def ee_positions(self, qs: Array) -> Array:
        """EE positions (N, 3) for joint angles (N, 7)."""
        qs = np.asarray(qs, dtype=np.float64)
        return np.array([self.ee_pose(q)[0] for q in qs]).reshape(len(qs), 3)

    def ee_poses(self, qs: Array) -> tuple[Array, Array]:
        """EE positions (N, 3) and rotations (N, 3, 3) for joint angles (N, 7)."""
        qs = np.asarray(qs, dtype=np.float64)
        pos = np.empty((len(qs), 3))
        rot = np.empty((len(qs), 3, 3))
        for i, q in enumerate(qs):
            pos[i], rot[i] = self.ee_pose(q)
        return pos, rot

    def jacobian(self, q: Array) -> Array:
        """6x7 EE Jacobian (LOCAL_WORLD_ALIGNED) at q (7,)."""
        q = self._check(q)
        return np.array(
            pin.computeFrameJacobian(
                self.model, self.data, q, self.ee_frame_id, pin.LOCAL_WORLD_ALIGNED
            )
        )

    def pose_and_jacobian(self, q: Array) -> tuple[Array, Array, Array]:
        """EE position (3,), rotation (3, 3) and 6x7 Jacobian at q, in one kinematics pass."""
        jac = self.jacobian(q)
        placement = self.data.oMf[self.ee_frame_id]
        return np.array(placement.translation), np.array(placement.rotation), jac

    def ee_poses_and_jacobians(self, qs: Array) -> tuple[Array, Array, Array]:
        """Batched `pose_and_jacobian`: positions (N, 3), rotations (N, 3, 3), Jacobians (N, 6, 7).

        Same frames and Jacobian form as `jacobian` (LOCAL_WORLD_ALIGNED). When every joint of
        the pinocchio model is a revolute joint about its local z (the twin), the chain is
        evaluated as one vectorised product over the pinocchio model's joint placements (equal
        to pinocchio's `computeFrameJacobian` to ~1e-15, ~5x faster than one pinocchio call
        per configuration at N = 120, which is what the trajectory optimiser needs); otherwise
        it loops over pinocchio.
        """
        qs = np.asarray(qs, dtype=np.float64)
        if qs.ndim != 2 or qs.shape[1] != N_JOINTS:
            raise RobotError(f"joint array must have shape (N, 7), got {qs.shape}")
        chain = self._rz_chain
        if chain is None:
            n = len(qs)
            pos, rot, jac = np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 6, N_JOINTS))
            for i, q in enumerate(qs):
                pos[i], rot[i], jac[i] = self.pose_and_jacobian(q)
            return pos, rot, jac
        pos, rot, axes, origins = _rz_chain_frames(chain, qs)
        return pos, rot, _rz_chain_jacobian(pos, axes, origins)

    def ee_poses_batched(self, qs: Array) -> tuple[Array, Array]:
        """EE positions (N, 3) and rotations (N, 3, 3) for qs (N, 7): `ee_poses`, vectorised
        like `ee_poses_and_jacobians` (no Jacobians)."""
        qs = np.asarray(qs, dtype=np.float64)
        if qs.ndim != 2 or qs.shape[1] != N_JOINTS:
            raise RobotError(f"joint array must have shape (N, 7), got {qs.shape}")
        chain = self._rz_chain
        if chain is None:
            return self.ee_poses(qs)
        pos, rot, _, _ = _rz_chain_frames(chain, qs)
        return pos, rot

    @cached_property
    def _rz_chain(self) -> Array | None:
        """Homogeneous placements (8, 4, 4): joints 1-7 in their parent joint, then the EE frame
        in joint 7, read from the pinocchio model; None unless it is a serial z-revolute chain.
        """
        m = self.model
        serial = all(m.parents[j] == j - 1 for j in range(1, m.njoints))
        if not serial or any(m.joints[j].shortname() != "JointModelRZ" for j in range(1, 8)):
            return None
        frame = m.frames[self.ee_frame_id]
        if frame.parentJoint != N_JOINTS:
            return None
        placements = [m.jointPlacements[j] for j in range(1, N_JOINTS + 1)] + [frame.placement]
        return np.array([np.array(p.homogeneous) for p in placements])

    def joint_quaternions(self, qs: Array) -> Array:
        """Rotation of every movable joint's child link in its parent frame, (N, 7, 4) xyzw.

        The child pose in the parent is ``origin * Rz(q)``; its translation is the constant
        ``joint_origins[j].xyz_m``. Vectorised over N samples (for /tf at >= 100 Hz).
        """
        qs = np.asarray(qs, dtype=np.float64).reshape(-1, N_JOINTS)
        origins = np.array([o.quat_xyzw for o in self.joint_origins if o.movable])  # (7, 4)
        half = 0.5 * qs
        rz = np.zeros((len(qs), N_JOINTS, 4))
        rz[..., 2] = np.sin(half)
        rz[..., 3] = np.cos(half)
        return quat_mul(origins, rz)  # every joint at once, the same products per element


def _rz_chain_frames(placements: Array, qs: Array) -> tuple[Array, Array, Array, Array]:
    """Vectorised FK of a serial z-revolute chain at qs (N, 7): EE position (N, 3), rotation
    (N, 3, 3), and every joint's world axis (7, N, 3) and origin (7, N, 3).

    Poses are kept as (N, 3, 4) [R | p] blocks and multiplied by each fixed joint placement
    (4, 4) as one (3N, 4) GEMM; the joint rotation Rz(q) then only mixes the x/y columns, which
    is one complex multiply of (col_x + i col_y) by exp(-i q) on a complex view of the array.
    """
    n = len(qs)
    phase = np.exp(-1j * qs)  # (N, 7)
    # frames[j] = pose of joint j's frame: before its own rotation, columns 2 (axis) and 3
    # (origin) are final; the in-place rotation leaves them unchanged.
    frames = np.empty((N_JOINTS + 1, n, 3, 4))
    frames[0] = placements[0, :3]  # identity @ placement_1
    for j in range(N_JOINTS + 1):
        if j > 0:
            out = frames[j].reshape(3 * n, 4)
            np.matmul(frames[j - 1].reshape(3 * n, 4), placements[j], out=out)
        if j < N_JOINTS:
            frames[j].view(np.complex128)[:, :, 0] *= phase[:, j, None]
    pos = frames[N_JOINTS, :, :, 3].copy()
    rot = frames[N_JOINTS, :, :, :3].copy()
    return pos, rot, frames[:N_JOINTS, :, :, 2], frames[:N_JOINTS, :, :, 3]


def _rz_chain_jacobian(pos: Array, axes: Array, origins: Array) -> Array:
    """LOCAL_WORLD_ALIGNED Jacobians (N, 6, 7): [z_j × (p − o_j); z_j] per joint j."""
    n = len(pos)
    lever = pos[None] - origins  # (7, N, 3)
    jac = np.empty((n, 6, N_JOINTS))
    ax, ay, az = axes[..., 0], axes[..., 1], axes[..., 2]
    lx, ly, lz = lever[..., 0], lever[..., 1], lever[..., 2]
    jac[:, 0, :] = (ay * lz - az * ly).T
    jac[:, 1, :] = (az * lx - ax * lz).T
    jac[:, 2, :] = (ax * ly - ay * lx).T
    jac[:, 3:, :] = axes.transpose(1, 2, 0)
    return jac


def _joint_origins(urdf: str) -> tuple[JointOrigin, ...]:
    """Every URDF joint: movable ones in JOINT_NAMES order, then fixed ones in file order."""
    root = ElementTree.fromstring(urdf)
    by_name: dict[str, JointOrigin] = {}
    for joint in root.iter("joint"):
        origin = joint.find("origin")
        xyz = _floats(origin.get("xyz", "0 0 0") if origin is not None else "0 0 0")
        rpy = _floats(origin.get("rpy", "0 0 0") if origin is not None else "0 0 0")
        quat = quat_from_rpy(np.asarray(rpy))
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None:
            raise RobotError(f"URDF joint {joint.get('name')!r} lacks a parent or child link")
        name = joint.get("name", "")
        by_name[name] = JointOrigin(
            name=name,
            parent_link=parent.get("link", ""),
            child_link=child.get("link", ""),
            xyz_m=(xyz[0], xyz[1], xyz[2]),
            quat_xyzw=(float(quat[0]), float(quat[1]), float(quat[2]), float(quat[3])),
            movable=joint.get("type") != "fixed",
        )
    movable = [by_name[n] for n in JOINT_NAMES]
    fixed = [o for o in by_name.values() if not o.movable]
    return (*movable, *fixed)


def _floats(text: str) -> list[float]:
    return [float(v) for v in text.split()]
