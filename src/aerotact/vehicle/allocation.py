"""Control allocation: desired body wrench -> rotor thrusts (bounded) -> rotor speeds.

``B`` is square and full rank, so the unconstrained solution ``f = B^-1 w`` is exact and is
used whenever it respects the thrust bounds ``f_min <= f_i <= f_max`` (the common case, a
6x6 matrix-vector product). When it does not, we solve a prioritised problem in closed form:

1. ``scaled_force``: keep the moments exactly and scale the force along its commanded
   direction. With ``f(s) = B^-1 [s F; M] = f_M + s f_F`` every bound is linear in ``s``, so the
   feasible ``s`` form an interval (a 1-D linear program) and we take the ``s`` in it closest to
   1. Attitude control and the direction of the translational command are preserved.
2. ``scaled_lateral``: when no magnitude along that direction is feasible (the direction lies
   outside the cone of forces the upward-tilted rotors can make, e.g. a large sideways push),
   keep the moments and the body-z force (which carries the weight) and scale the lateral
   force along its direction, the same 1-D problem with ``f(s) = f_M + f_Fz + s f_Fxy``.
3. ``least_squares``: when even that is empty (the moment request alone is infeasible),
   minimise ``||W (B f - w)||`` within the bounds, moments weighted above forces (SciPy
   ``lsq_linear``, bounded-variable least squares).

Steps 1-2 are exact, deterministic and cost microseconds, which matters at the controller
rate; a general QP would give the same answers in the first two cases at a hundred times the
cost.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import lsq_linear

from aerotact.smallvec import all_finite, min_max
from aerotact.types import AllocationResult
from aerotact.vehicle.params import VehicleModel

__all__ = ["Allocator"]

# Fallback weights: moments [N m] count this many times more than forces [N].
_MOMENT_WEIGHT = 10.0
_EPS = 1e-9


class Allocator:
    """Bounded allocation for a square, full-rank effectiveness matrix.

    Parameters
    ----------
    model : VehicleModel
        Provides ``B`` (6 x n) and the thrust bounds.
    """

    def __init__(self, model: VehicleModel):
        B = np.asarray(model.B, dtype=float)
        if B.shape[0] != 6 or B.shape[1] != 6:
            raise ValueError(f"Allocator needs a square 6 x 6 B, got shape {B.shape}")
        self.B = B
        self.B_inv = np.linalg.inv(B)
        self._B_inv_F = np.ascontiguousarray(self.B_inv[:, :3])
        self._B_inv_M = np.ascontiguousarray(self.B_inv[:, 3:])
        self.f_min = float(model.thrust_min_n)
        self.f_max = float(model.thrust_max_n)
        self._W = np.array([1.0, 1.0, 1.0, _MOMENT_WEIGHT, _MOMENT_WEIGHT, _MOMENT_WEIGHT])
        self._model = model

    def allocate(self, wrench: np.ndarray) -> AllocationResult:
        """Rotor thrusts for a body wrench ``[Fx, Fy, Fz, Mx, My, Mz]`` [N, N m] about the CoM.

        Raises
        ------
        ValueError
            If the wrench is not a finite 6-vector.
        """
        w = np.asarray(wrench, dtype=float)
        if w.shape != (6,):
            raise ValueError(f"wrench must have shape (6,), got {w.shape}")
        if not all_finite(w):
            raise ValueError(f"wrench must be finite, got {w.tolist()}")
        f = self.B_inv @ w
        f_lo, f_hi = min_max(f)
        if f_lo >= self.f_min - _EPS and f_hi <= self.f_max + _EPS:
            if f_lo < self.f_min or f_hi > self.f_max:  # rounding only
                f = np.minimum(np.maximum(f, self.f_min), self.f_max)
            return AllocationResult(f, w, False, 1.0, "exact")

        f_M = self._B_inv_M @ w[3:]
        f_F = self._B_inv_F @ w[:3]
        s = self._scale(f_M, f_F)
        if s is not None:
            f = np.clip(f_M + s * f_F, self.f_min, self.f_max)
            return AllocationResult(f, self.B @ f, True, s, "scaled_force")

        f_Fz = self._B_inv_F[:, 2] * w[2]
        f_Fxy = f_F - f_Fz
        base = f_M + f_Fz
        s = self._scale(base, f_Fxy)
        if s is not None:
            f = np.clip(base + s * f_Fxy, self.f_min, self.f_max)
            return AllocationResult(f, self.B @ f, True, s, "scaled_lateral")

        Wd = self._W
        sol = lsq_linear(Wd[:, None] * self.B, Wd * w, bounds=(self.f_min, self.f_max))
        f = np.clip(sol.x, self.f_min, self.f_max)
        return AllocationResult(f, self.B @ f, True, float("nan"), "least_squares")

    def _scale(self, base: np.ndarray, d: np.ndarray) -> float | None:
        """Solve ``f_min <= base + s d <= f_max`` for ``s >= 0`` (an interval, each bound linear
        in ``s``) and return the feasible ``s`` closest to 1, or None if the interval is empty."""
        s_lo, s_hi = 0.0, np.inf
        for fF, fM in zip(d, base):
            if abs(fF) < 1e-12:
                if fM < self.f_min - _EPS or fM > self.f_max + _EPS:
                    return None
                continue
            a = (self.f_min - fM) / fF
            b = (self.f_max - fM) / fF
            if fF < 0:
                a, b = b, a
            s_lo = max(s_lo, a)
            s_hi = min(s_hi, b)
        if s_lo > s_hi:
            return None
        return float(min(max(1.0, s_lo), s_hi))

    def speeds(self, thrusts: np.ndarray) -> np.ndarray:
        """Rotor speeds [rad/s] for thrusts [N] within the bounds."""
        return self._model.thrust_to_speed(np.clip(thrusts, self.f_min, self.f_max))

    def hover_thrusts(self, R_W_B: np.ndarray | None = None, gravity: float = 9.81) -> np.ndarray:
        """Thrusts that balance gravity at attitude ``R_W_B`` (identity: level) with zero moment."""
        R = np.eye(3) if R_W_B is None else np.asarray(R_W_B)
        F = R.T @ np.array([0.0, 0.0, self._model.mass_kg * gravity])
        return self.B_inv @ np.concatenate([F, np.zeros(3)])
