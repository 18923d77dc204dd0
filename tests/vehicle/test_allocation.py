import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from aerotact.vehicle import Allocator, VehicleModel

VM = VehicleModel.from_config()
ALLOC = Allocator(VM)
G = 9.81

finite = st.floats(-1.0, 1.0, allow_nan=False)


def test_hover_thrusts_balance_gravity():
    f = ALLOC.hover_thrusts(gravity=G)
    w = VM.B @ f
    np.testing.assert_allclose(w, [0, 0, VM.mass_kg * G, 0, 0, 0], atol=1e-9)
    assert np.all(f > 0) and np.all(f < VM.thrust_max_n)
    res = ALLOC.allocate(w)
    assert not res.saturated
    np.testing.assert_allclose(res.thrusts, f, atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0.05, 0.95), min_size=6, max_size=6))
def test_round_trip_inside_feasible_set(frac):
    f = np.array(frac) * VM.thrust_max_n
    w = VM.B @ f
    res = ALLOC.allocate(w)
    assert not res.saturated and res.force_scale == 1.0
    np.testing.assert_allclose(res.thrusts, f, atol=1e-9)
    np.testing.assert_allclose(res.wrench, w, atol=1e-9)


@settings(max_examples=300, deadline=None)
@given(st.lists(finite, min_size=6, max_size=6), st.floats(1.0, 30.0))
@example([0.0, 4.635111507764801e-11, 0.0, 0.0, 0.0, 4.635111507764801e-11], 1.0)  # the clip's largest gap seen
def test_bounded_allocation_never_out_of_range(direction, scale):
    w = np.array(direction) * np.array([60, 60, 250, 20, 20, 20]) * scale / 3
    res = ALLOC.allocate(w)
    assert np.all(res.thrusts >= VM.thrust_min_n) and np.all(res.thrusts <= VM.thrust_max_n)
    # "exact" reports the request after clipping B^-1 w's rounding (up to 1e-9 N a rotor, e.g.
    # -7e-10 N for a wrench of 1e-9) into the bounds: B times that clip, at most 1e-9 times B's
    # largest absolute row sum, apart (a Hypothesis example found 1.15e-9 N in Fz)
    clip = 1e-9 * float(np.abs(VM.B).sum(axis=1).max())
    np.testing.assert_allclose(res.wrench, VM.B @ res.thrusts, atol=clip + 1e-12)


def _cos(a, b):
    return a @ b / np.linalg.norm(a) / np.linalg.norm(b)


def test_saturated_request_keeps_moments_and_force_direction():
    # More climb force than the rotors have, with a small lateral part and moments.
    w = np.array([3.0, -2.0, 250.0, 0.3, -0.2, 0.1])
    res = ALLOC.allocate(w)
    assert res.saturated and res.mode == "scaled_force" and 0 < res.force_scale < 1
    np.testing.assert_allclose(res.wrench[3:], w[3:], atol=1e-9)
    assert _cos(res.wrench[:3], w[:3]) == pytest.approx(1.0, abs=1e-12)
    assert np.all(res.thrusts <= VM.thrust_max_n + 1e-12) and np.all(res.thrusts >= 0)
    assert res.thrusts.max() == pytest.approx(VM.thrust_max_n)  # as much as the bounds allow


def test_sideways_push_outside_force_cone_keeps_weight_and_moments():
    # Hovering weight plus a sideways force no magnitude of which is reachable in that direction.
    w = np.array([0.0, 40.0, VM.mass_kg * G, 0.3, -0.2, 0.1])
    res = ALLOC.allocate(w)
    assert res.saturated and res.mode == "scaled_lateral" and 0 < res.force_scale < 1
    np.testing.assert_allclose(res.wrench[2:], w[2:], atol=1e-9)
    assert res.wrench[1] > 10.0 and abs(res.wrench[0]) < 1e-9


def test_infeasible_moment_falls_back_to_bounded_least_squares():
    w = np.array([0.0, 0.0, 10.0, 0.0, 0.0, 60.0])  # yaw moment far beyond the rotors
    res = ALLOC.allocate(w)
    assert res.saturated and np.isnan(res.force_scale) and res.mode == "least_squares"
    assert np.all(res.thrusts >= 0) and np.all(res.thrusts <= VM.thrust_max_n)
    assert res.wrench[5] > 5.0  # pushes yaw as far as it can, in the right direction


@pytest.mark.parametrize("bad", [[np.nan, 0, 0, 0, 0, 0], [0, 0, np.inf, 0, 0, 0]])
def test_nan_request_rejected(bad):
    with pytest.raises(ValueError, match="finite"):
        ALLOC.allocate(np.array(bad, dtype=float))


def test_wrong_shape_rejected():
    with pytest.raises(ValueError, match=r"shape \(6,\)"):
        ALLOC.allocate(np.zeros(4))
