"""Small vectorised quaternion helpers (xyzw, Hamilton convention): the arm's kinematics and
the simulated humans.

Dependency-free (no scipy / pinocchio) so that a `wrench` call stays cheap.
All functions take stacks of shape (N, 4) / (N, 3) and return new arrays, but `quat_from_rpy`
and `quat_from_matrix`, which convert one rotation (the URDF's joint origins, a scene's poses).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]


def quat_normalize(q: F64) -> F64:
    """Unit quaternions (N, 4) with w >= 0 (the same rotation, canonical sign)."""
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., 3:4] < 0.0, -q, q)


def quat_conj(q: F64) -> F64:
    """Conjugate (= inverse for unit quaternions) of (N, 4) xyzw quaternions."""
    out = -q
    out[..., 3] = q[..., 3]
    return out


def quat_mul(a: F64, b: F64) -> F64:
    """Hamilton product a ⊗ b of (N, 4) (or broadcastable) xyzw quaternions."""
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def quat_to_rotvec(q: F64) -> F64:
    """Rotation vectors (N, 3) (axis * angle, rad, angle in [0, pi]) of unit quaternions (N, 4)."""
    w = q[..., 3]
    v = np.where((w < 0.0)[..., None], -q[..., :3], q[..., :3])
    s = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(s, np.abs(w))
    # angle / sin(angle / 2); its limit at 0 is 2 (small-angle series avoids 0 / 0)
    small = s < 1e-8
    scale = np.where(small, 2.0 + angle**2 / 12.0, angle / np.where(small, 1.0, s))
    out: F64 = v * scale[..., None]
    return out


def rotvec_to_quat(r: F64) -> F64:
    """Unit xyzw quaternions (N, 4) of rotation vectors (N, 3) (rad)."""
    angle = np.linalg.norm(r, axis=-1)
    half = 0.5 * angle
    small = angle < 1e-8
    scale = np.where(small, 0.5 - angle**2 / 48.0, np.sin(half) / np.where(small, 1.0, angle))
    return np.concatenate([r * scale[..., None], np.cos(half)[..., None]], axis=-1)


def rotation_error(q_target: F64, q: F64) -> F64:
    """World-frame rotation vector (N, 3) of R_target R^T: the rotation taking q to q_target."""
    return quat_to_rotvec(quat_mul(q_target, quat_conj(q)))


def slerp(q0: F64, q1: F64, u: F64) -> F64:
    """Spherical interpolation between unit quaternions q0, q1 (N, 4) at fractions u (N,) in [0, 1].

    Takes the short way (flips q1 when q0·q1 < 0); falls back to normalised lerp for nearly
    equal rotations.
    """
    dot = np.sum(q0 * q1, axis=-1)
    q1 = np.where((dot < 0.0)[..., None], -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_t = np.sin(theta)
    near = sin_t < 1e-6
    safe = np.where(near, 1.0, sin_t)
    w0 = np.where(near, 1.0 - u, np.sin((1.0 - u) * theta) / safe)
    w1 = np.where(near, u, np.sin(u * theta) / safe)
    out: F64 = w0[..., None] * q0 + w1[..., None] * q1
    out /= np.linalg.norm(out, axis=-1, keepdims=True)
    return out


def _mul_conj_table() -> F64:
    """(16, 4) table T with a ⊗ conj(b) = (a ⊗ b outer product).reshape(16) @ T."""
    eye = np.eye(4)
    table = np.stack([quat_mul(eye[j], quat_conj(eye[k])) for j in range(4) for k in range(4)])
    table.setflags(write=False)
    return table


_MUL_CONJ: F64 = _mul_conj_table()


def rotvec_between(q_target: F64, q: F64) -> F64:
    """Fast `rotation_error` for stacks (N, 4): rotvec (N, 3) of q_target ⊗ q⁻¹, world frame.

    Uses one outer product and a matmul for the quaternion product (few numpy calls), then
    angle = 2 atan2(|v|, |w|) with the sign of w folded into v.
    """
    n = q.shape[0]
    r = (q_target[:, :, None] * q[:, None, :]).reshape(n, 16) @ _MUL_CONJ
    w = r[:, 3]
    vec = r[:, :3] * np.copysign(1.0, w)[:, None]
    s = np.sqrt(np.einsum("ij,ij->i", vec, vec))
    angle = 2.0 * np.arctan2(s, np.abs(w))
    scale = np.divide(angle, s, out=np.full(n, 2.0), where=s > 1e-12)
    out: F64 = vec * scale[:, None]
    return out


def quat_from_rpy(rpy: F64) -> F64:
    """xyzw quaternion (4,) of URDF roll, pitch, yaw (3,) rad: rotations about the fixed x, y
    and z axes in that order (R = Rz Ry Rx). Composed as scipy's ``Rotation.from_euler("xyz",
    rpy)`` does, so bit for bit the same."""
    q = _axis_quat(0, float(rpy[0]))
    for axis in (1, 2):
        q = _compose(_axis_quat(axis, float(rpy[axis])), q)
    return q


def quat_from_matrix(m: F64) -> F64:
    """Unit xyzw quaternion (4,) of a rotation matrix (3, 3) (orthonormal, det +1): from the
    largest of the diagonal and the trace (Shepperd), as scipy's ``Rotation.from_matrix``
    computes it, so bit for bit the same."""
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    choice = int(np.argmax([m[0, 0], m[1, 1], m[2, 2], trace]))
    if choice == 3:
        q = [m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1], 1.0 + trace]
    else:
        i = choice
        j, k = (i + 1) % 3, (i + 2) % 3
        q = [0.0] * 4
        q[i] = 1.0 - trace + 2.0 * m[i, i]
        q[j], q[k], q[3] = m[j, i] + m[i, j], m[k, i] + m[i, k], m[k, j] - m[j, k]
    norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return np.array([float(v) / norm for v in q])


def _axis_quat(axis: int, angle: float) -> F64:
    q = np.zeros(4)
    q[3], q[axis] = np.cos(angle / 2.0), np.sin(angle / 2.0)
    return q


def _compose(p: F64, q: F64) -> F64:
    """p ⊗ q (4,) in scipy's operation order (cross-product form): `quat_mul` is the same
    product rounded differently, which would move the last bits of the URDF's joint origins."""
    cross = np.cross(p[:3], q[:3])
    return np.array(
        [
            p[3] * q[0] + q[3] * p[0] + cross[0],
            p[3] * q[1] + q[3] * p[1] + cross[1],
            p[3] * q[2] + q[3] * p[2] + cross[2],
            p[3] * q[3] - p[0] * q[0] - p[1] * q[1] - p[2] * q[2],
        ]
    )
