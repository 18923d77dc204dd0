import numpy as np
import pytest

from aerotact.control.dynamics import RigidBodyModel
from aerotact.control.force import ForceControlConfig, ForceLaw
from aerotact.control.geometric import GeometricController, MotionControlConfig
from aerotact.control.hybrid import HybridController, selection_matrix
from aerotact.so3 import rpy_to_R
from aerotact.types import Setpoint, VehicleState
from aerotact.vehicle.allocation import Allocator
from aerotact.vehicle.params import R_B_E, VehicleModel


def test_selection_matrix_projects_onto_the_rod_axis():
    L = selection_matrix(R_B_E, 1.0)
    assert L.shape == (6, 6)
    np.testing.assert_allclose(L[:3, :3], np.diag([1.0, 0, 0]))  # rod = body x
    np.testing.assert_allclose(L[3:, :], 0)
    assert np.allclose(L @ L, L)  # a projector
    np.testing.assert_allclose(selection_matrix(R_B_E, 0.0), 0)
    # rotated end effector: still the projector onto its z axis
    R = rpy_to_R(0.2, -0.3, 0.4)
    L = selection_matrix(R, 1.0)
    z = R[:, 2]
    np.testing.assert_allclose(L[:3, :3] @ z, z)
    np.testing.assert_allclose(L[:3, :3] @ R[:, 0], 0, atol=1e-12)


def test_force_law_steady_state_and_signs():
    law = ForceLaw(ForceControlConfig(F_ref_n=5.0, K_sp=0, K_sd=0, K_fp=0.5, K_fi=2.0))
    law.engage(5.0)
    assert law.update(0.01, 5.0, 0.0, 0.0) == pytest.approx(5.0)
    # pushing too hard -> push less (negative feedback on the push force)
    assert law.update(0.01, 7.0, 0.0, 0.0) < 5.0
    # the spring term pulls back towards the operating point
    law2 = ForceLaw(ForceControlConfig(K_sp=100.0, K_fp=0, K_fi=0))
    law2.engage(5.0)
    assert law2.update(0.01, 5.0, -0.01, 0.0) == pytest.approx(4.0)


def test_force_law_integral_is_bounded_and_frozen_while_saturated():
    c = ForceControlConfig(F_ref_n=5.0, K_fp=0.0, K_fi=10.0, int_limit_n=3.0, u_max_n=8.0)
    law = ForceLaw(c)
    law.engage(5.0)
    for _ in range(1000):  # measured force stuck at zero: the integral winds towards more push
        u = law.update(0.01, 0.0, 0.0, 0.0)
    assert law.I == pytest.approx(-3.0)
    assert u == pytest.approx(8.0)
    law = ForceLaw(ForceControlConfig(F_ref_n=5.0, K_fp=20.0, K_fi=10.0, u_max_n=8.0))
    law.engage(5.0)
    I0 = law.I
    law.update(0.01, 0.0, 0.0, 0.0)  # P term alone saturates: the integral must not move
    assert law.saturated and law.I == I0


def test_bumpless_engagement():
    law = ForceLaw(ForceControlConfig(F_ref_n=5.0, K_sp=0, K_sd=0, K_fp=0.4, K_fi=4.0))
    law.engage(1.2)
    assert law.update(1e-6, 5.0, 0.0, 0.0) == pytest.approx(1.2, abs=1e-4)


def test_force_control_pushes_along_the_wall_normal_in_body_frame():
    vm = VehicleModel.from_config()
    body = RigidBodyModel(vm.mass_kg, vm.inertia_kgm2)
    law = ForceLaw(ForceControlConfig(F_ref_n=5.0, K_sp=0, K_sd=0, K_fp=0, K_fi=0))
    ctl = HybridController(body, GeometricController(body, MotionControlConfig(), 0.01), law, Allocator(vm), R_B_E,
                           np.array([1.0, 0, 0]), 0.01)  # wall normal = world x
    st = VehicleState(0.0, np.zeros(3), rpy_to_R(0, 0, 0.1), np.zeros(3), np.zeros(3))
    sp = Setpoint(0.0, np.zeros(3), np.zeros(3), np.zeros(3), st.R, np.zeros(3))
    ctl.update(st, sp)
    assert ctl.tau[0] == pytest.approx(0.0, abs=1e-9)  # at the setpoint, motion control does not push
    ctl.engage(st)
    assert law.u == 0.0  # bumpless: the law starts from the motion controller's push, none here
    law.engage(5.0)  # start it at 5 N instead
    ctl.update(st, sp, F_meas=5.0)
    # along the rod (body x) the wrench is the push u n_W seen in the (yawed) body frame
    assert ctl.tau[0] == pytest.approx((st.R.T @ [5.0, 0, 0])[0])


def test_bad_force_reference_rejected():
    with pytest.raises(ValueError, match="F_ref_n"):
        ForceControlConfig(F_ref_n=0.0)
    with pytest.raises(ValueError, match="F_ref_n"):
        ForceControlConfig(F_ref_n=-1.0)


def _hybrid(vm, compiled: bool) -> HybridController:
    body = RigidBodyModel(vm.mass_kg, vm.inertia_kgm2)
    ctl = HybridController(body, GeometricController(body, MotionControlConfig(), 1 / 300),
                           ForceLaw(ForceControlConfig(u_max_n=8.0, int_limit_n=0.5)), Allocator(vm), R_B_E,
                           np.array([np.cos(0.3), np.sin(0.3), 0.0]), 1 / 300)
    ctl.compiled = compiled and ctl.compiled
    return ctl


def _numba_blas_is_numpys() -> bool:
    """Whether numba's np.dot (SciPy's BLAS) gives NumPy's bits for the tick's products here:
    the same OpenBLAS kernels do (this project's machines); other builds may round apart."""
    import numba

    dot = numba.njit(lambda a, b: np.dot(a, b))
    rng = np.random.default_rng(0)
    for _ in range(200):
        A, R, x, y = rng.normal(size=(6, 6)), rng.normal(size=(3, 3)), rng.normal(size=6), rng.normal(size=3)
        if (dot(A, x).tobytes() != (A @ x).tobytes() or dot(R.T, y).tobytes() != (R.T @ y).tobytes()
                or dot(y, x[:3]) != float(y @ x[:3])):
            return False
    return True


def test_the_compiled_tick_equals_the_blocks_calls_bit_for_bit():
    """The tick by one compiled call against the blocks' own calls, every tick: motion control,
    force control (with engage and release, the law clipped and its integral bounded), the
    allocation exact, scaled and least squares, and a wrench that is not finite (the same
    error). Bit for bit where numba's BLAS rounds as NumPy's; to the rounding level else."""
    vm = VehicleModel.from_config()
    fast, ref = _hybrid(vm, True), _hybrid(vm, False)
    if not fast.compiled:
        pytest.skip("numba is not available")
    exact = _numba_blas_is_numpys()
    rng = np.random.default_rng(8)
    modes = set()
    law_clipped = 0
    I_seen = set()
    for k in range(600):
        scale = 3.0 if k % 50 < 10 else 0.05  # large errors: the allocation saturates
        R = rpy_to_R(*rng.normal(0, 0.1 * scale, 3))
        st = VehicleState(k / 300, rng.normal(0, scale, 3), R, rng.normal(0, scale, 3), rng.normal(0, scale, 3))
        sp = Setpoint(k / 300, rng.normal(0, 0.1, 3), rng.normal(0, 0.1, 3), rng.normal(0, 0.1, 3),
                      rpy_to_R(*rng.normal(0, 0.05, 3)), rng.normal(0, 0.1, 3))
        F = float(rng.normal(3.0 if k // 100 % 2 else 7.0, 3.0))
        for c in (fast, ref):
            if k % 100 == 20:
                c.engage(st)
            elif k % 100 == 80:
                c.release()
        a, b = fast.update(st, sp, F), ref.update(st, sp, F)
        modes.add(b.mode)
        law_clipped += fast.law.saturated
        I_seen.add(fast.law.I)
        for x, y in ((a.thrusts, b.thrusts), (a.wrench, b.wrench), (fast.tau, ref.tau),
                     (fast.tau_prime, ref.tau_prime), (fast.motion.int_p, ref.motion.int_p),
                     (fast.motion.int_R, ref.motion.int_R), (fast.motion.e_p, ref.motion.e_p),
                     (fast.motion.e_R, ref.motion.e_R), (fast.motion.a_des, ref.motion.a_des)):
            if exact:
                assert x.tobytes() == y.tobytes(), k
            else:
                np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-9, err_msg=str(k))
        assert (a.saturated, a.mode) == (b.saturated, b.mode), k
        if exact:
            assert (np.isnan(a.force_scale) or a.force_scale) == (np.isnan(b.force_scale) or b.force_scale), k
            assert (fast.u, fast.law.I, fast.law.u, fast.law.saturated) == \
                (ref.u, ref.law.I, ref.law.u, ref.law.saturated)
        else:
            for c in (fast, ref):  # the rounded-apart runs follow the reference's state
                c.law.I, c.law.u, c.u = ref.law.I, ref.law.u, ref.u
                c.motion.int_p[:], c.motion.int_R[:] = ref.motion.int_p, ref.motion.int_R
    assert modes == {"exact", "scaled_force", "scaled_lateral", "least_squares"} and law_clipped > 0
    assert {-0.5, 0.5} <= I_seen  # the integral at both bounds
    bad = VehicleState(2.0, np.array([np.nan, 0.0, 0.0]), np.eye(3), np.zeros(3), np.zeros(3))
    for c in (fast, ref):
        with pytest.raises(ValueError, match="wrench must be finite"):
            c.update(bad, sp, 5.0)
    # the motion controller's Python path asked for: the tick goes through the blocks again
    calls = []
    python_path = fast.motion._update_python
    fast.motion._update_python = lambda *a, **k: calls.append(1) or python_path(*a, **k)
    fast.motion.compiled = False
    fast.update(VehicleState(2.0, np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3)), sp, 5.0)
    assert calls == [1]
