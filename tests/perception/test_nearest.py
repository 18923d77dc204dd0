"""The pruned k-NN search returns exactly the brute-force neighbours, in the same order."""

import numpy as np
import pytest

from aerotact.perception import nearest
from aerotact.perception.nearest import NearestTable, nearest_numpy


def _manifold(n, seed, dim=78, latent=4, noise=0.05):
    """Rows near a ``latent``-dimensional curved set in ``dim`` dimensions (as marker features are)."""
    rng = np.random.default_rng(seed)
    u = rng.uniform(-1, 1, (n, latent))
    A = rng.normal(0, 3, (latent, dim))
    B = rng.normal(0, 1, (latent, dim))
    return u @ A + np.sin(2 * u) @ B + rng.normal(0, noise, (n, dim))


@pytest.mark.parametrize("compiled", [True, False])
@pytest.mark.parametrize("kind", ["manifold", "isotropic", "few_columns", "few_rows"])
def test_every_query_gives_the_brute_force_neighbours_in_order(kind, compiled):
    rng = np.random.default_rng(1)
    if kind == "manifold":
        X = _manifold(3000, 2)
    elif kind == "isotropic":  # no low-dimensional structure: the bound prunes little, the result is still exact
        X = rng.normal(0, 1, (1500, 78))
    elif kind == "few_columns":  # fewer columns than principal directions
        X = rng.normal(0, 1, (800, 6))
    else:  # fewer rows than directions
        X = rng.normal(0, 1, (12, 78))
    T = NearestTable(X, compiled=compiled)
    assert T.compiled == (compiled and nearest.jit.AVAILABLE)
    n = len(X)
    near = X[rng.integers(0, n, 40)] + rng.normal(0, 0.02, (40, X.shape[1]))
    far = rng.normal(0, 5, (10, X.shape[1]))  # jumps: the last query's neighbours bound nothing well
    queries = np.concatenate([near, far, X[:3]])  # and training rows themselves (distance 0)
    rng.shuffle(queries)
    # each query twice in a row: the second's threshold is the exact k-th distance (the tightest)
    queries = np.repeat(queries, 2, axis=0)
    for k in sorted({1, 2, min(10, n), min(50, n), n}):
        for x in queries:
            got = T.query(x, k)
            assert got.dtype == np.int64 and got.tolist() == nearest_numpy(X, x, k).tolist()


@pytest.mark.parametrize("compiled", [True, False])
def test_ties_go_to_the_lower_index_and_a_constant_table_works(compiled):
    rng = np.random.default_rng(3)
    base = rng.normal(0, 1, (200, 78))
    X = np.concatenate([base, base[:50], base[:50]])  # every one of the first 50 rows three times
    T = NearestTable(X, compiled=compiled)
    for i in (0, 7, 49):
        assert T.query(X[i], 3).tolist() == [i, 200 + i, 250 + i]
        assert T.query(X[i], 3).tolist() == nearest_numpy(X, X[i], 3).tolist()
    same = NearestTable(np.ones((60, 78)), compiled=compiled)
    assert same.query(np.zeros(78), 5).tolist() == [0, 1, 2, 3, 4]


def test_the_result_does_not_depend_on_the_queries_before():
    X = _manifold(2000, 4)
    rng = np.random.default_rng(5)
    queries = X[rng.integers(0, 2000, 60)] + rng.normal(0, 0.3, (60, 78))
    warm = NearestTable(X)
    seq = [warm.query(x, 50).tolist() for x in queries]
    cold = [NearestTable(X).query(x, 50).tolist() for x in queries]
    assert seq == cold


def test_bad_queries_are_refused():
    T = NearestTable(np.random.default_rng(0).normal(0, 1, (100, 78)))
    with pytest.raises(ValueError, match="78"):
        T.query(np.zeros(40), 5)
    with pytest.raises(ValueError, match="k=0"):
        T.query(np.zeros(78), 0)
    with pytest.raises(ValueError, match="k=101"):
        T.query(np.zeros(78), 101)
    with pytest.raises(ValueError, match=r"\(n, d\)"):
        NearestTable(np.zeros(78))
    with pytest.raises(ValueError, match=r"\(n, d\)"):
        NearestTable(np.zeros((5, 0)))
    with pytest.raises(ValueError, match=r"shape \(6, 13\); allowed: \(78,\)"):
        T.query(np.zeros((6, 13)), 3)
    with pytest.raises(ValueError, match="k=2.0; allowed: a whole number"):
        T.query(np.zeros(78), 2.0)
    for F in (np.zeros((10, 3)), np.zeros((100, 2)), np.zeros((100, 4))):
        with pytest.raises(ValueError, match=r"F has shape .*; allowed: \(100, 3\)"):
            T.mean_std(np.zeros(78), 5, F)
    for bad in (np.nan, np.inf, -np.inf):  # refused, never searched (a NaN bound passes no threshold)
        x = np.zeros(78)
        x[7] = bad
        with pytest.raises(ValueError, match=f"{bad} at 7; allowed: finite"):
            T.query(x, 5)
        with pytest.raises(ValueError, match=f"{bad} at 7; allowed: finite"):
            T.mean_std(x, 5, np.zeros((100, 3)))
    X = np.zeros((10, 4))
    X[3, 2] = np.nan
    with pytest.raises(ValueError, match="nan at row 3, column 2"):
        NearestTable(X)


@pytest.mark.parametrize("compiled", [True, False])
def test_mean_and_std_are_numpys_of_the_neighbours(compiled):
    X = _manifold(1500, 6)
    F = np.random.default_rng(7).normal(0, 3, (1500, 3))
    T = NearestTable(X, compiled=compiled)
    for x in X[::97] + 0.1:
        m, s = T.mean_std(x, 50, F)
        nb = F[nearest_numpy(X, x, 50)]
        assert m.tobytes() == nb.mean(axis=0).tobytes() and s.tobytes() == nb.std(axis=0).tobytes()


@pytest.mark.parametrize("compiled", [True, False])
def test_a_bound_that_passes_too_few_presses_falls_back_to_all_of_them(compiled):
    # the remainders' lengths made far too large: every bound exceeds the threshold, so the
    # guard computes every distance, and the result is still the brute force's
    X = _manifold(300, 3)
    T = NearestTable(X, compiled=compiled)
    T.rho[:] = 1e6
    rng = np.random.default_rng(2)
    for x in X[rng.integers(0, 300, 5)] + rng.normal(0, 0.1, (5, 78)):
        assert T.query(x, 20).tolist() == nearest_numpy(X, x, 20).tolist()


@pytest.mark.parametrize("compiled", [True, False])
def test_the_table_and_its_hint_are_its_own(compiled):
    # the caller's arrays are theirs: changing the table given, or a result returned, does not
    # reach the next query (the hint is indexed unchecked in the compiled search)
    X = _manifold(500, 6)
    Y = X.copy()
    T = NearestTable(Y, compiled=compiled)
    Y[:250] += 100.0
    x = X[3] + 0.01
    idx = T.query(x, 20)
    assert idx.tolist() == nearest_numpy(X, x, 20).tolist()
    idx[:] = 10**12
    assert T.query(x, 20).tolist() == nearest_numpy(X, x, 20).tolist()


@pytest.mark.parametrize("compiled", [True, False])
def test_any_magnitude_gives_the_brute_force_neighbours(compiled):
    # the bound works on the table scaled by a power of two: float32 coordinates that would
    # overflow (above ~1.8e19 their squares do) or fall into the subnormals (~1e-22) do not occur
    X = np.array([[-1e20, 0.0], [1e20, 0.0], [0.0, -1e19], [1.9e19, 1e19]])
    assert NearestTable(X, n_directions=1, compiled=compiled).query(np.array([0.0, 1e19]), 1).tolist() == [3]
    X = np.array([[-3e38, 0.0], [3e38, 0.0], [-3e38, 0.0], [3e38, 0.0], [0.0, 5e38]])  # beyond float32
    assert NearestTable(X, n_directions=1, compiled=compiled).query(X[4], 1).tolist() == [4]
    rng = np.random.default_rng(5)
    for _ in range(40):
        n, d = int(rng.integers(2, 60)), int(rng.integers(1, 9))
        X = rng.normal(0, 1, (n, d)) * 10.0 ** rng.choice([0, 10, 19, 20, 38, 39, 150, 160, -22, -44], size=(n, 1))
        queries = [X[rng.integers(0, n)], X[rng.integers(0, n)] * 1.0001,
                   rng.normal(0, 1, d) * 10.0 ** rng.choice([0, 19, 39])]
        T = NearestTable(X, n_directions=int(rng.integers(1, 4)), compiled=compiled)
        for x in [q for q in queries for _ in range(2)]:  # each twice: the last result's threshold
            for k in {1, max(1, n // 3), n}:
                assert T.query(x, k).tolist() == nearest_numpy(X, x, k).tolist()
    X = rng.normal(0, 1, (300, 3)) * 1e-22
    T = NearestTable(X, n_directions=2, compiled=compiled)
    for x in X[:20] + rng.normal(0, 1e-23, (20, 3)):
        for _ in range(2):
            assert T.query(x, 1).tolist() == nearest_numpy(X, x, 1).tolist()
