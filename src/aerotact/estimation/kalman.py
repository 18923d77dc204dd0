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

The update runs as one compiled loop (numba, :func:`_joseph_update`) where numba loads: the
fusion filter makes ~18,600 of them a push flight, each some 15 small NumPy calls (~15 us)
before. Its sums run in plain loop order rather than BLAS's, so ``x`` and ``P`` differ from
the NumPy formulation (``update_numpy``, kept as the reference) at the rounding level only
(tests/app/bench/test_equivalence.py; docs/performance.md for the flights' statistics).
The fusion filter's prediction and update run as one call (:func:`_predict_joseph`, the same
arithmetic: its results are the two steps' bit for bit, tests/estimation/test_fusion.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aerotact.jit import register
from aerotact.smallvec import all_finite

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


try:  # numba is a dependency; the NumPy update stands in where it cannot load
    import numba as _nb
except Exception:  # noqa: BLE001 - missing, or an LLVM/Python mismatch  # pragma: no cover
    _nb = None


def _lu(a):  # pragma: no cover - compiled
    """LU with partial pivoting of a (m, m) in place: (lu, row order, ok: no zero pivot)."""
    m = a.shape[0]
    piv = np.arange(m)
    for c in range(m):
        p = c
        for r in range(c + 1, m):
            if abs(a[r, c]) > abs(a[p, c]):
                p = r
        if a[p, c] == 0.0:
            return a, piv, False
        if p != c:
            for j in range(m):
                a[c, j], a[p, j] = a[p, j], a[c, j]
            piv[c], piv[p] = piv[p], piv[c]
        for r in range(c + 1, m):
            f = a[r, c] / a[c, c]
            a[r, c] = f
            for j in range(c + 1, m):
                a[r, j] -= f * a[c, j]
    return a, piv, True


def _lu_solve(lu, piv, b):  # pragma: no cover - compiled
    """Solve a w = b from :func:`_lu`'s factors."""
    m = b.shape[0]
    w = np.empty(m)
    for r in range(m):
        w[r] = b[piv[r]]
    for r in range(m):
        for j in range(r):
            w[r] -= lu[r, j] * w[j]
    for r in range(m - 1, -1, -1):
        for j in range(r + 1, m):
            w[r] -= lu[r, j] * w[j]
        w[r] /= lu[r, r]
    return w


def _joseph_update(x, P, z, H, R):  # pragma: no cover - compiled
    """The Joseph-form update of the module docstring in loops, for float64 x (n,), P (n, n),
    z (m,), H (m, n), R (m, m). Returns (x, P, y, S, nis, ok); ok False where S is singular or
    anything came out non-finite (the caller then runs the NumPy update, for its error)."""
    n, m = x.shape[0], z.shape[0]
    y = np.empty(m)
    for i in range(m):
        acc = z[i]
        for j in range(n):
            acc -= H[i, j] * x[j]
        y[i] = acc
    PHt = np.empty((n, m))
    for i in range(n):
        for k in range(m):
            acc = 0.0
            for j in range(n):
                acc += P[i, j] * H[k, j]
            PHt[i, k] = acc
    S = np.empty((m, m))
    for i in range(m):
        for k in range(m):
            acc = R[i, k]
            for j in range(n):
                acc += H[i, j] * PHt[j, k]
            S[i, k] = acc
    # K = P- H^T S^-1: the rows k_i of K solve S^T k_i = PHt[i] (as np.linalg.solve(S.T, PHt.T))
    luT, pivT, ok = _lu(S.T.copy())
    lu, piv, ok2 = _lu(S.copy())
    ok = ok and ok2
    K = np.empty((n, m))
    Sy = np.empty(m)
    if ok:
        for i in range(n):
            K[i] = _lu_solve(luT, pivT, PHt[i])
        Sy = _lu_solve(lu, piv, y)
    x2 = np.empty(n)
    A = np.empty((n, n))
    P2 = np.empty((n, n))
    nis = 0.0
    if ok:
        for i in range(n):
            acc = x[i]
            for k in range(m):
                acc += K[i, k] * y[k]
            x2[i] = acc
        for i in range(n):
            for j in range(n):
                acc = 1.0 if i == j else 0.0
                for k in range(m):
                    acc -= K[i, k] * H[k, j]
                A[i, j] = acc
        # P = A P A^T + K R K^T, with T = A P
        T = np.empty((n, n))
        for i in range(n):
            for j in range(n):
                acc = 0.0
                for k in range(n):
                    acc += A[i, k] * P[k, j]
                T[i, j] = acc
        KR = np.empty((n, m))
        for i in range(n):
            for k in range(m):
                acc = 0.0
                for j in range(m):
                    acc += K[i, j] * R[j, k]
                KR[i, k] = acc
        for i in range(n):
            for j in range(n):
                acc = 0.0
                for k in range(n):
                    acc += T[i, k] * A[j, k]
                for k in range(m):
                    acc += KR[i, k] * K[j, k]
                P2[i, j] = acc
        for r in range(m):
            nis += y[r] * Sy[r]
        for i in range(n):
            ok = ok and np.isfinite(x2[i])
            for j in range(n):
                ok = ok and np.isfinite(P2[i, j])
        ok = ok and np.isfinite(nis)
    return x2, P2, y, S, nis, ok


def _predict_joseph(x, P, Q_rate, dt, z, H, R):  # pragma: no cover - compiled
    """``P + Q_rate * dt`` (unless ``dt <= 0``: no prediction) and then :func:`_joseph_update`
    in one dispatch, for float64 x (n,), P and Q_rate (n, n), z (m,), H (m, n), R (m, m).

    Returns (x, P, ok), fresh arrays; ok False where z or R is not finite or the update's own
    ok is False (the caller then runs the two steps in Python, for their errors). The
    prediction is NumPy's two elementwise products in the same order, so the results are
    those of the two steps bit for bit."""
    m = z.shape[0]
    ok = True
    for i in range(m):
        ok = ok and np.isfinite(z[i])
        for j in range(m):
            ok = ok and np.isfinite(R[i, j])
    if not ok:
        return x, P, False
    if not (dt <= 0.0):
        n = x.shape[0]
        Pp = np.empty((n, n))
        for i in range(n):
            for j in range(n):
                Pp[i, j] = P[i, j] + Q_rate[i, j] * dt
    else:
        Pp = P
    x2, P2, _, _, _, ok = _joseph_update(x, Pp, z, H, R)
    return x2, P2, ok


if _nb is not None:
    _lu = register(_nb.njit(cache=True, nogil=True)(_lu))
    _lu_solve = register(_nb.njit(cache=True, nogil=True)(_lu_solve))
    _joseph_update = register(_nb.njit(cache=True, nogil=True)(_joseph_update))
    _joseph_update_c = _joseph_update
    _predict_joseph_c = register(_nb.njit(cache=True, nogil=True)(_predict_joseph))
else:  # pragma: no cover
    _joseph_update_c = _predict_joseph_c = None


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
        # the update by the compiled loop when numba loads; False: NumPy's products
        self.compiled = True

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
        skip such measurements check first), ``numpy.linalg.LinAlgError`` for a singular
        innovation covariance.
        """
        z = np.asarray(z, dtype=float)
        if z.ndim != 1:
            z = z.reshape(-1)
        H = np.asarray(H, dtype=float)
        R = np.asarray(R, dtype=float)
        if not (all_finite(z) and all_finite(R)):
            raise ValueError(f"measurement {z.tolist()} or its covariance is not finite")
        if self.compiled and _joseph_update_c is not None and H.shape == (z.shape[0], self.x.shape[0]) \
                and R.shape == (z.shape[0], z.shape[0]):
            x, P, y, S, nis, ok = _joseph_update_c(self.x, self.P, z, H, R)
            if ok:
                self.x, self.P = x, P
                return Innovation(y, S, nis)
        return self.update_numpy(z, H, R)

    def update_numpy(self, z, H, R) -> Innovation:
        """:meth:`update` by NumPy's products (the reference of the compiled update; it
        raises numpy's errors for a singular ``S`` or non-finite results)."""
        z = np.asarray(z, dtype=float).reshape(-1)
        H = np.asarray(H, dtype=float)
        R = np.asarray(R, dtype=float)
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
        kf.x, kf.P, kf._I, kf.compiled = self.x.copy(), self.P.copy(), self._I, self.compiled
        return kf
