"""A general linear Kalman filter (textbook names, Joseph-form update).

State ``x`` (n,), covariance ``P`` (n, n). Prediction with transition ``F``, optional input
matrix ``B`` and process noise ``Q``; update with measurement matrix ``H`` and noise ``R``:

    x- = F x + B u                      P- = F P F^T + Q
    y  = z - H x-                       S  = H P- H^T + R
    K  = P- H^T S^-1
    x  = x- + K y                       P  = (I - K H) P- (I - K H)^T + K R K^T   (Joseph)

The Joseph form keeps ``P`` symmetric positive semi-definite under rounding and for
suboptimal gains. ``update`` returns the innovation and its covariance so that callers can
gate or log them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["KalmanFilter", "Innovation"]

try:
    # The LAPACK gesv gufuncs behind np.linalg.solve. Called directly they give the same
    # result bit for bit without its argument checks, which cost ~4 us of the ~5 us of a
    # 3 x 3 solve (the fusion filter runs ~600 of these per simulated second).
    from numpy.linalg import _umath_linalg as _ulinalg

    _GESV, _GESV1 = _ulinalg.solve, _ulinalg.solve1
except (ImportError, AttributeError):  # pragma: no cover - a NumPy without them
    _GESV = _GESV1 = None


def _solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.linalg.solve(a, b)`` for float64 ``a`` (m, m) and ``b`` (m,) or (m, k).

    Raises ``numpy.linalg.LinAlgError`` for a singular ``a``, as ``np.linalg.solve`` does.
    """
    if _GESV is None:
        return np.linalg.solve(a, b)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore", under="ignore"):
        x = (_GESV1 if b.ndim == 1 else _GESV)(a, b)
    if not np.isfinite(x).all():
        return np.linalg.solve(a, b)  # singular (or non-finite input): its error, its message
    return x


@dataclass(frozen=True)
class Innovation:
    """Result of one measurement update.

    Attributes
    ----------
    y : (m,) ndarray
        Innovation ``z - H x-``.
    S : (m, m) ndarray
        Innovation covariance.
    nis : float
        Normalised innovation squared ``y^T S^-1 y`` (chi-square with m dof when consistent).
    """

    y: np.ndarray
    S: np.ndarray
    nis: float


class KalmanFilter:
    """Linear Kalman filter.

    Parameters
    ----------
    x0 : (n,) array_like
        Initial state.
    P0 : (n, n) array_like
        Initial covariance (symmetric positive semi-definite).
    """

    def __init__(self, x0, P0):
        x = np.asarray(x0, dtype=float).reshape(-1)
        P = np.asarray(P0, dtype=float)
        n = x.shape[0]
        if P.shape != (n, n):
            raise ValueError(f"P0 must have shape ({n}, {n}), got {P.shape}")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(P))):
            raise ValueError("x0 and P0 must be finite")
        if np.any(np.linalg.eigvalsh(0.5 * (P + P.T)) < -1e-12):
            raise ValueError("P0 must be positive semi-definite")
        self.x = x
        self.P = 0.5 * (P + P.T)
        self._I = np.eye(n)

    @property
    def n(self) -> int:
        return int(self.x.shape[0])

    def predict(self, F, Q, B=None, u=None) -> None:
        """``x = F x + B u``, ``P = F P F^T + Q``."""
        F = np.asarray(F, dtype=float)
        self.x = F @ self.x
        if B is not None and u is not None:
            self.x = self.x + np.asarray(B, dtype=float) @ np.asarray(u, dtype=float)
        self.P = F @ self.P @ F.T + np.asarray(Q, dtype=float)

    def update(self, z, H, R) -> Innovation:
        """Fuse measurement ``z = H x + v``, ``v ~ N(0, R)`` (Joseph form).

        Raises ValueError for a non-finite measurement or covariance (callers that want to
        skip such measurements check first).
        """
        z = np.asarray(z, dtype=float).reshape(-1)
        H = np.asarray(H, dtype=float)
        R = np.asarray(R, dtype=float)
        if not (np.isfinite(z).all() and np.isfinite(R).all()):
            raise ValueError(f"measurement {z.tolist()} or its covariance is not finite")
        # y = z - H x-,  S = H P- H^T + R
        y = z - H @ self.x
        PHt = self.P @ H.T
        S = H @ PHt + R
        # K = P- H^T S^-1   (solve rather than invert)
        K = _solve(S.T, PHt.T).T
        # x = x- + K y
        self.x = self.x + K @ y
        # P = (I - K H) P- (I - K H)^T + K R K^T
        A = self._I - K @ H
        self.P = A @ self.P @ A.T + K @ R @ K.T
        nis = float(y @ _solve(S, y))
        return Innovation(y, S, nis)

    def copy(self) -> KalmanFilter:
        kf = KalmanFilter.__new__(KalmanFilter)
        kf.x, kf.P, kf._I = self.x.copy(), self.P.copy(), self._I
        return kf
