"""``so3.R_to_quat`` on Python floats gives the bits of the NumPy-element formulation it replaced;
``so3.quat_to_R_c`` (compiled) gives ``quat_to_R``'s."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from aerotact.so3 import R_to_quat, quat_to_R


def _reference(R: np.ndarray) -> np.ndarray:
    """Shepperd's method on the array's float64 elements (the implementation before 2026-12-24)."""
    t = R[0, 0] + R[1, 1] + R[2, 2]
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif R[1, 1] > R[2, 2]:
        s = math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2]) * 2
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1]) * 2
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def test_same_bits_as_the_numpy_formulation_in_every_branch():
    Rs = list(Rotation.random(4000, random_state=0).as_matrix())
    # half-turns about each axis and near them: the three branches beside the trace's
    for axis in np.eye(3):
        for a in (math.pi, math.pi - 1e-9, math.pi - 0.3):
            Rs.append(Rotation.from_rotvec(a * axis).as_matrix())
    Rs += [np.eye(3), np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])]
    branches = set()
    for R in Rs:
        got, want = R_to_quat(R), _reference(R)
        assert got.tobytes() == want.tobytes(), (R, got, want)
        t = np.trace(R)
        branches.add(0 if t > 0 else 1 + int(np.argmax(np.diag(R))))
    assert branches == {0, 1, 2, 3}


def test_round_trip_and_input_forms():
    R = Rotation.from_euler("xyz", [0.3, -0.2, 1.1]).as_matrix()
    q = R_to_quat(R)
    assert q[0] >= 0 and np.allclose(quat_to_R(q), R, atol=1e-12)
    assert R_to_quat(R.tolist()).tobytes() == q.tobytes()  # nested lists, as floats
    with pytest.raises(ValueError):
        R_to_quat(np.eye(4))


def test_compiled_quaternion_rotation_is_quat_to_r_bit_for_bit():
    from aerotact.so3 import quat_to_R_c

    if quat_to_R_c is None:
        pytest.skip("numba does not load")
    rng = np.random.default_rng(8)
    for _ in range(500):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        assert quat_to_R_c(*q.tolist()).tobytes() == quat_to_R(q).tobytes()
