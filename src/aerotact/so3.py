"""Rotation helpers (NumPy; ``quat_to_R_c`` and ``expm_so3_xyz_c`` compiled for the per-tick
kernels). Quaternions are (w, x, y, z) as MuJoCo stores them; Euler angles are roll-pitch-yaw
with ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (ZYX)."""

from __future__ import annotations

import math

import numpy as np

from aerotact import jit
from aerotact.smallvec import floats, norm

__all__ = [
    "cross",
    "hat",
    "vee",
    "quat_to_R",
    "quat_to_R_c",
    "R_to_quat",
    "rpy_to_R",
    "R_to_rpy",
    "expm_so3",
    "expm_so3_xyz",
    "expm_so3_xyz_c",
    "rotation_angle",
    "euler_rates_to_body",
]


_I3 = np.eye(3)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two 3-vectors (``np.cross`` costs ~40 us on small arrays)."""
    # in Python floats: the same products as on NumPy scalars, cheaper
    a0, a1, a2 = floats(a, 3)
    b0, b1, b2 = floats(b, 3)
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def hat(w: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrix ``[w]_x`` with ``[w]_x v = w x v``."""
    x, y, z = w
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def vee(S: np.ndarray) -> np.ndarray:
    """Inverse of ``hat`` for a skew-symmetric matrix."""
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


def quat_to_R(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion (w, x, y, z)."""
    # in Python floats: the same products as on NumPy scalars, at a fraction of their cost (the
    # physics' attitude is converted several times a tick)
    w, x, y, z = floats(q, 4)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _quat_to_R_kernel(w, x, y, z):  # pragma: no cover - compiled
    """:func:`quat_to_R` of the quaternion's four floats, for compiled callers (``quat_to_R_c``):
    its products in its order, a new (3, 3) array."""
    R = np.empty((3, 3))
    R[0, 0] = 1 - 2 * (y * y + z * z)
    R[0, 1] = 2 * (x * y - w * z)
    R[0, 2] = 2 * (x * z + w * y)
    R[1, 0] = 2 * (x * y + w * z)
    R[1, 1] = 1 - 2 * (x * x + z * z)
    R[1, 2] = 2 * (y * z - w * x)
    R[2, 0] = 2 * (x * z - w * y)
    R[2, 1] = 2 * (y * z + w * x)
    R[2, 2] = 1 - 2 * (x * x + y * y)
    return R


# numba's form (None where numba does not load), called from the compiled per-tick kernels
quat_to_R_c = jit.njit(_quat_to_R_kernel)


def R_to_quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (Shepperd's method)."""
    # on Python floats: the same IEEE operations as on the array's float64 elements, without
    # NumPy's cost per element read (the flight log converts two attitudes a record tick)
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = (
        R.tolist() if isinstance(R, np.ndarray) and R.dtype == np.float64 else np.asarray(R, dtype=float).tolist())
    t = r00 + r11 + r22
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        q = [0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s]
    elif r00 > r11 and r00 > r22:
        s = math.sqrt(1.0 + r00 - r11 - r22) * 2
        q = [(r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s]
    elif r11 > r22:
        s = math.sqrt(1.0 + r11 - r00 - r22) * 2
        q = [(r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s]
    else:
        s = math.sqrt(1.0 + r22 - r00 - r11) * 2
        q = [(r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s]
    q = np.array(q)
    q /= norm(q)
    return q if q[0] >= 0 else -q


def rpy_to_R(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """``R = Rz(yaw) Ry(pitch) Rx(roll)`` [rad]."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def R_to_rpy(R: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw [rad] of ``R = Rz Ry Rx``; pitch in [-pi/2, pi/2]."""
    if type(R) is np.ndarray and R.dtype == np.float64 and R.shape == (3, 3):
        (r00, _, _), (r10, _, _), (r20, r21, r22) = R.tolist()  # the same floats as R[i, j]
    else:
        r00, r10, r20, r21, r22 = R[0, 0], R[1, 0], R[2, 0], R[2, 1], R[2, 2]
    pitch = math.asin(max(-1.0, min(1.0, -r20)))
    roll = math.atan2(r21, r22)
    yaw = math.atan2(r10, r00)
    return np.array([roll, pitch, yaw])


def expm_so3(w: np.ndarray) -> np.ndarray:
    """Rotation matrix ``exp([w]_x)`` (Rodrigues) of a rotation vector [rad]."""
    return expm_so3_xyz(*floats(w, 3))


def expm_so3_xyz(x: float, y: float, z: float) -> np.ndarray:
    """:func:`expm_so3` of the rotation vector ``(x, y, z)`` [rad] given as Python floats."""
    th2 = x * x + y * y + z * z
    if th2 < 1e-18:
        a, b = 1.0, 0.5
    else:
        th = math.sqrt(th2)
        a = math.sin(th) / th
        b = (1.0 - math.cos(th)) / th2
    # I + a K + b K^2 with K = [w]_x, K^2 = w w^T - |w|^2 I
    return np.array(
        [
            [1.0 - b * (y * y + z * z), b * x * y - a * z, b * x * z + a * y],
            [b * x * y + a * z, 1.0 - b * (x * x + z * z), b * y * z - a * x],
            [b * x * z - a * y, b * y * z + a * x, 1.0 - b * (x * x + y * y)],
        ]
    )


# numba's form (None where numba does not load), called from the compiled per-tick kernels:
# the same bits (tests/app/bench/test_equivalence.py)
expm_so3_xyz_c = jit.njit(expm_so3_xyz)


def rotation_angle(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Geodesic angle between two rotations [rad]."""
    c = (np.trace(R_a.T @ R_b) - 1.0) / 2.0
    return math.acos(max(-1.0, min(1.0, c)))


def euler_rates_to_body(rpy: np.ndarray, rpy_dot: np.ndarray) -> np.ndarray:
    """Body angular velocity [rad/s] from ZYX Euler angles and their rates."""
    r, p, _ = rpy
    dr, dp, dy = rpy_dot
    sr, cr = math.sin(r), math.cos(r)
    sp, cp = math.sin(p), math.cos(p)
    return np.array([dr - dy * sp, dp * cr + dy * cp * sr, -dp * sr + dy * cp * cr])
