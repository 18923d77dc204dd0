"""Exact K-nearest-neighbour search in a calibration table, pruned by a principal-subspace bound.

The paper's force estimator averages the forces of the K = 50 training presses nearest to a
frame's 78-dim marker feature. A brute-force search reads the whole table for every frame
(10,000 presses: 6 MB in float64, 3 MB in float32), which costs more than the tracking it
follows once the table no longer fits the cache. The features of real presses lie close to a
low-dimensional set (a few force components and contact positions move 39 markers), so
:class:`NearestTable` keeps each training feature's coordinates in its top principal
directions (``m`` of them) and the length of its remainder; with those,

    |X_i - x|^2 = |Z_i - z|^2 + |R_i - r|^2 >= |Z_i - z|^2 + (|R_i| - |r|)^2 = lb_i

(``Z``, ``R``: the coordinates and the remainder of ``X_i - mu``; ``z``, ``r`` of ``x - mu``),
a lower bound of every distance from ``m + 1`` numbers a press. A query needs a threshold
``tau`` at least the K-th nearest distance: the largest exact distance of any K presses gives
one, those of the last query's neighbours (consecutive frames are alike), else those of the K
presses of smallest bound. Only presses whose bound is at most ``tau`` can be among the K
nearest: their exact distances are computed and ranked. On the bench's push frames against
10,000 simulated presses that is some 70-120 exact distances instead of 10,000 (``m = 16``).

The result is exact for the distance as defined here, not approximate: ``d_i = sum_j (X_ij -
x_j)^2`` in float64, in a fixed order (four partial sums over j mod 4, then their pairs), and
the K smallest ordered by (d, index), ties to the lower index. The bound and the threshold
only decide which distances are computed (the bound with a margin far above its rounding, so
that rounding cannot drop a press); the result depends on neither, nor on the queries before.
The same numbers on every machine: no BLAS product, a fixed order of IEEE operations. The bound
works on the centred table scaled by a power of two to below 1 (exact), so that its float32
coordinates neither overflow nor fall into the subnormals whatever the table's units; a table
beyond 1e150 or below 1e-150, or a query far outside it, is searched without pruning.
:func:`nearest_numpy` is the brute-force reference, operation for operation the same
distances; where numba does not load, the pruned search runs in NumPy (the bound from a BLAS
product, the distances in that order). A table is not for concurrent queries (its scratch
arrays and the last result are shared).
"""

from __future__ import annotations

import math

import numpy as np

from aerotact import jit

__all__ = ["NearestTable", "nearest_numpy", "neighbour_mean_std"]

# The principal directions kept (fewer when the table has fewer columns or rows): 16 prunes the
# 10,000-press table to ~70 exact distances; 8 leaves ~165, 4 ~340 (docs/performance.md).
N_DIRECTIONS = 16
# The bound's margin, relative to the largest squared distance from the mean plus the query's:
# the bound is summed in float32 from float32 coordinates, its rounding below 1e-6 of that;
# 1e-5 of it is 0.2 px^2 on the 10,000-press table, whose 50th nearest lie ~250 px^2 away.
_MARGIN = 1e-5
# Prune only tables whose centred values lie within these magnitudes (their largest one): the bound
# works on the table scaled by a power of two to O(1), whose square and the threshold's must stay in
# range. Other tables, and queries whose scaled squared distance from the mean exceeds _FAR (the
# float32 bound would overflow), compute every distance (the same result).
_PRUNE_RANGE = (1e-150, 1e150)
_FAR = 1e30


def _exact_numpy(X: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The squared distances (n,) of the rows of ``X`` (n, d) to ``x`` (d,), summed as the
    compiled search sums them: four partial sums over the columns j mod 4, each in column
    order, then (s0 + s1) + (s2 + s3)."""
    acc = np.zeros((4, X.shape[0]))
    with np.errstate(over="ignore"):  # beyond float64, a distance is inf (as in the compiled sum)
        for j in range(X.shape[1]):
            t = X[:, j] - x[j]
            acc[j % 4] += t * t
        return (acc[0] + acc[1]) + (acc[2] + acc[3])


def nearest_numpy(X: np.ndarray, x: np.ndarray, k: int) -> np.ndarray:
    """Brute-force reference: indices (k,) of the k rows of ``X`` (n, d) float64 nearest ``x``
    (d,) float64, in (distance, index) order, every distance computed."""
    return np.argsort(_exact_numpy(X, x), kind="stable")[:k]


def neighbour_mean_std(F: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard deviation (ddof 0) of the rows ``F[idx]`` ((k, 3) [N]), as NumPy's
    ``mean``/``std`` along the first axis compute them."""
    nb = F[idx]
    return nb.mean(axis=0), nb.std(axis=0)


def _exact(X, x, i):  # pragma: no cover - compiled
    """d_i = sum_j (X_ij - x_j)^2: four partial sums over the columns j = 0, 1, 2, 3 (mod 4),
    each in column order, then (s0 + s1) + (s2 + s3) (four chains of additions at once)."""
    dim = X.shape[1]
    row = X[i]
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    s3 = 0.0
    j = 0
    while j + 4 <= dim:
        t0 = row[j] - x[j]
        t1 = row[j + 1] - x[j + 1]
        t2 = row[j + 2] - x[j + 2]
        t3 = row[j + 3] - x[j + 3]
        s0 += t0 * t0
        s1 += t1 * t1
        s2 += t2 * t2
        s3 += t3 * t3
        j += 4
    if j < dim:
        t = row[j] - x[j]
        s0 += t * t
    if j + 1 < dim:
        t = row[j + 1] - x[j + 1]
        s1 += t * t
    if j + 2 < dim:
        t = row[j + 2] - x[j + 2]
        s2 += t * t
    return (s0 + s1) + (s2 + s3)


def _bounds(ZT, rho, mu, V, s, x, lb):  # pragma: no cover - compiled
    """The lower bound ``lb`` (n,) float32 of every squared distance to ``x`` (see the module
    docstring) times ``s**2``; ``ZT`` (m, n) float32: the coordinates by direction of the table
    centred and scaled by ``s`` (a power of two), so that the loop over the presses vectorises;
    ``rho`` (n,) float32 their remainders' lengths. The query is centred and scaled alike (exact:
    a power of two)."""
    m, n = ZT.shape
    dim = x.shape[0]
    xc = np.empty(dim)
    for j in range(dim):
        xc[j] = (x[j] - mu[j]) * s
    z = np.zeros(m)
    for a in range(m):
        acc = 0.0
        for j in range(dim):
            acc += xc[j] * V[j, a]
        z[a] = acc
    r2 = 0.0
    for j in range(dim):
        t = xc[j]
        for a in range(m):
            t -= V[j, a] * z[a]
        r2 += t * t
    # in float32, eight presses an instruction (the margin covers its rounding)
    rx = np.float32(np.sqrt(r2))
    for i in range(n):
        t = rho[i] - rx
        lb[i] = t * t
    for a in range(m):
        row = ZT[a]
        za = np.float32(z[a])
        for i in range(n):
            t = row[i] - za
            lb[i] += t * t


def _collect(lb, limit, cand_i):  # pragma: no cover - compiled
    """The indices of the bounds at most ``limit`` into ``cand_i``, ascending; their count."""
    c = 0
    for i in range(lb.shape[0]):
        if lb[i] <= limit:
            cand_i[c] = i
            c += 1
    return c


def _smallest(lb, k, heap_v, heap_i):  # pragma: no cover - compiled
    """The indices of the k smallest bounds (any order) into ``heap_i`` (k,): a max-heap of the
    k smallest so far, replaced at its top when a smaller bound comes."""
    for q in range(k):  # the first k, heapified
        heap_v[q] = lb[q]
        heap_i[q] = q
    for start in range(k // 2 - 1, -1, -1):
        _sift(heap_v, heap_i, start, k)
    for i in range(k, lb.shape[0]):
        if lb[i] < heap_v[0]:
            heap_v[0] = lb[i]
            heap_i[0] = i
            _sift(heap_v, heap_i, 0, k)


def _sift(heap_v, heap_i, q, k):  # pragma: no cover - compiled
    """Move entry q of the max-heap down to its place."""
    while True:
        a = 2 * q + 1
        if a >= k:
            return
        if a + 1 < k and heap_v[a + 1] > heap_v[a]:
            a += 1
        if heap_v[a] <= heap_v[q]:
            return
        heap_v[q], heap_v[a] = heap_v[a], heap_v[q]
        heap_i[q], heap_i[a] = heap_i[a], heap_i[q]
        q = a


def _search(X, ZT, rho, mu, V, s, x, k, scale, warm, n_warm, cand_d, cand_i, lb, out):  # pragma: no cover
    """The k nearest rows of X to x into ``out`` (k,) int64 (see the module docstring). ``s``: the
    power of two that scales the centred table to O(1) (0: no pruning, every distance);
    ``scale``: the scaled table's largest squared distance from ``mu``; ``warm`` (k,): the last
    query's result (``n_warm`` of them valid, 0 or k), whose distances to x bound the k-th nearest
    from above (a hint: the result does not depend on it; every index below n); ``lb`` (n,)
    float32, ``cand_d`` (n,) float64 and ``cand_i`` (n,) int64 scratch."""
    n = X.shape[0]
    xc2 = 0.0
    for j in range(x.shape[0]):
        t = (x[j] - mu[j]) * s
        xc2 += t * t
    c = 0  # the candidates (0: none yet; below k, every press)
    if s != 0.0 and xc2 <= _FAR:
        _bounds(ZT, rho, mu, V, s, x, lb)
        margin = _MARGIN * (scale + xc2)
        s2 = s * s
        c = -1
        tau = np.inf
        if n_warm == k:
            tau = 0.0
            for q in range(k):
                tau = max(tau, _exact(X, x, warm[q]))
            c = _collect(lb, tau * s2 + margin, cand_i)
            if c > 20 * k:  # a jump since the last query: the k smallest bounds give a tighter threshold
                c = -1
        if c < 0:
            heap_v = np.empty(k, np.float32)
            heap_i = np.empty(k, np.int64)
            _smallest(lb, k, heap_v, heap_i)
            t_k = 0.0
            for q in range(k):  # k presses, so the k-th nearest is at most the farthest of them
                t_k = max(t_k, _exact(X, x, heap_i[q]))
            tau = min(tau, t_k)
            c = _collect(lb, tau * s2 + margin, cand_i)
    if c < k:  # never with a sound bound (the k presses within tau pass); a guard: all of them
        for i in range(n):
            cand_i[i] = i
        c = n
    for q in range(c):
        cand_d[q] = _exact(X, x, cand_i[q])
    order = np.argsort(cand_d[:c], kind="mergesort")  # stable: ties keep the lower index first
    for q in range(k):
        out[q] = cand_i[order[q]]


def _mean_std(F, idx, mean, std):  # pragma: no cover - compiled
    """Mean and standard deviation (ddof 0) of the rows ``F[idx]`` (k, 3) into ``mean``, ``std``
    (3,): NumPy's ``mean``/``std`` along the rows, operation for operation (a sum over the rows in
    order, the division, the squared deviations summed in order, the division, the root)."""
    k = idx.shape[0]
    for c in range(3):
        s = F[idx[0], c]
        for q in range(1, k):
            s += F[idx[q], c]
        m = s / k
        v = 0.0
        for q in range(k):
            t = F[idx[q], c] - m
            if q == 0:
                v = t * t
            else:
                v += t * t
        mean[c] = m
        std[c] = np.sqrt(v / k)


def _predict(X, ZT, rho, mu, V, s, F, x, k, scale, warm, n_warm, cand_d, cand_i, lb, out, mean,
             std):  # pragma: no cover - compiled
    """:func:`_search`, then :func:`_mean_std` of its neighbours' rows of ``F``."""
    _search(X, ZT, rho, mu, V, s, x, k, scale, warm, n_warm, cand_d, cand_i, lb, out)
    _mean_std(F, out, mean, std)


if jit.AVAILABLE:
    _exact = jit.njit(_exact)
    _bounds = jit.njit(_bounds)
    _collect = jit.njit(_collect)
    _sift = jit.njit(_sift)
    _smallest = jit.njit(_smallest)
    _search = jit.njit(_search)
    _mean_std = jit.njit(_mean_std)
# None where numba does not load
_search_c = _search if jit.AVAILABLE else None
_predict_c = jit.njit(_predict)


class NearestTable:
    """A training table ``X`` (n, d) and its principal-subspace bound, for exact k-NN queries.

    Parameters
    ----------
    X : ndarray, (n, d)
        Training features (the marker displacements [px]), finite; copied as float64 (a change
        to the caller's array afterwards does not reach the table).
    n_directions : int
        Principal directions kept for the bound (at most d and n).
    compiled : bool
        The compiled search (where numba loads); False: :func:`nearest_numpy`. Both give the
        same indices.
    """

    def __init__(self, X: np.ndarray, n_directions: int = N_DIRECTIONS, compiled: bool = True):
        X = np.array(X, dtype=np.float64, order="C", copy=True)
        if X.ndim != 2 or X.shape[0] < 1 or X.shape[1] < 1:
            raise ValueError(f"the table must be (n, d) with n, d >= 1, got shape {X.shape}")
        if not np.isfinite(X).all():
            bad = np.argwhere(~np.isfinite(X))[0]
            raise ValueError(f"the table holds {X[tuple(bad)]} at row {bad[0]}, column {bad[1]}; "
                             "allowed: finite values")
        self.X = X
        self.compiled = bool(compiled) and _search_c is not None
        self.mu = X.mean(axis=0)
        Xc = X - self.mu
        # the bound on the centred table scaled by a power of two to below 1 (exact): its float32
        # coordinates and their squares then neither overflow nor fall into the subnormals
        top = float(np.max(np.abs(Xc))) if np.isfinite(Xc).all() else math.inf
        if _PRUNE_RANGE[0] < top < _PRUNE_RANGE[1]:
            self._s = math.ldexp(1.0, -math.frexp(top)[1])
        else:  # a constant table, or magnitudes the scaled bound cannot hold: every distance
            self._s = 0.0
        Xs = Xc * self._s if self._s else np.zeros_like(Xc)
        # the bound only prunes: any orthonormal V gives the exact result, LAPACK's bits do not matter
        _, _, Vt = np.linalg.svd(Xs, full_matrices=False)
        m = max(1, min(int(n_directions), Vt.shape[0]))
        self.V = np.ascontiguousarray(Vt[:m].T)
        Z = Xs @ self.V
        self.ZT = np.ascontiguousarray(Z.T, dtype=np.float32)
        self.rho = np.sqrt(np.maximum(np.sum((Xs - Z @ self.V.T) ** 2, axis=1), 0.0)).astype(np.float32)
        self._scale = float(np.max(np.sum(Xs * Xs, axis=1)))
        self._lb = np.empty(X.shape[0], np.float32)
        self._cand = np.empty(X.shape[0])
        self._cand_i = np.empty(X.shape[0], np.int64)
        self._warm = np.zeros(0, np.int64)  # the last result: a hint for the next query's threshold

    def _check(self, x: np.ndarray, k: int) -> np.ndarray:
        xq = np.ascontiguousarray(x, dtype=np.float64)
        n, dim = self.X.shape
        if xq.shape != (dim,):
            raise ValueError(f"the query has shape {xq.shape}; allowed: ({dim},), the table's rows")
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)):
            raise ValueError(f"k={k!r}; allowed: a whole number from 1 to the table's {n} rows")
        if not 1 <= k <= n:
            raise ValueError(f"k={k}; allowed: 1 to the table's {n} rows")
        if not np.isfinite(xq).all():
            j = int(np.flatnonzero(~np.isfinite(xq))[0])
            raise ValueError(f"the query holds {xq[j]} at {j}; allowed: finite values")
        return xq

    def _warm_for(self, k: int) -> tuple[np.ndarray, int]:
        return (self._warm, k) if len(self._warm) == k else (self._cand_i, 0)

    def query(self, x: np.ndarray, k: int) -> np.ndarray:
        """Indices (k,) int64 of the k rows nearest ``x`` (d,), in (distance, index) order."""
        xq = self._check(x, k)
        if not self.compiled:
            return self._query_numpy(xq, k)
        out = np.empty(k, np.int64)
        warm, n_warm = self._warm_for(k)
        _search_c(self.X, self.ZT, self.rho, self.mu, self.V, self._s, xq, k, self._scale, warm, n_warm,
                  self._cand, self._cand_i, self._lb, out)
        self._warm = out.copy()  # the caller's array is theirs to change; the hint is indexed unchecked
        return out

    def mean_std(self, x: np.ndarray, k: int, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mean and standard deviation (3,) each of the rows of ``F`` (n, 3) (the training forces
        [N], as float64) at the k rows nearest ``x``, as :func:`neighbour_mean_std`."""
        xq = self._check(x, k)
        F = np.ascontiguousarray(F, dtype=np.float64)
        if F.shape != (self.X.shape[0], 3):
            raise ValueError(f"F has shape {F.shape}; allowed: ({self.X.shape[0]}, 3), a force per row of the table")
        if not self.compiled:
            return neighbour_mean_std(F, self._query_numpy(xq, k))
        out = np.empty(k, np.int64)
        mean, std = np.empty(3), np.empty(3)
        warm, n_warm = self._warm_for(k)
        _predict_c(self.X, self.ZT, self.rho, self.mu, self.V, self._s, F, xq, k, self._scale, warm, n_warm,
                   self._cand, self._cand_i, self._lb, out, mean, std)
        self._warm = out
        return mean, std

    def _query_numpy(self, x: np.ndarray, k: int) -> np.ndarray:
        """The search of the compiled kernel in NumPy, without the last query's hint: the bound
        (float64 from the float32 coordinates), the k smallest bounds' distances as the
        threshold, the distances of the presses within it."""
        s = self._s
        xc = (x - self.mu) * s
        xc2 = float(xc @ xc)
        if s == 0.0 or not xc2 <= _FAR:  # as in the kernel: every distance
            return nearest_numpy(self.X, x, k)
        z = xc @ self.V
        rx = float(np.sqrt(max(float(np.sum((xc - self.V @ z) ** 2)), 0.0)))
        lb = np.sum((self.ZT.T.astype(np.float64) - z) ** 2, axis=1) + (self.rho.astype(np.float64) - rx) ** 2
        margin = _MARGIN * (self._scale + xc2)
        first = np.argpartition(lb, k - 1)[:k]
        tau = float(np.max(_exact_numpy(self.X[first], x)))
        cand = np.flatnonzero(lb <= tau * s * s + margin)
        if len(cand) < k:  # never with a sound bound; a guard, as in the kernel
            cand = np.arange(len(lb))
        return cand[np.argsort(_exact_numpy(self.X[cand], x), kind="stable")[:k]]
