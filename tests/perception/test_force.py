import pickle

import numpy as np
import pytest

from aerotact.perception.force import (
    ESTIMATORS,
    KnnEstimator,
    load_model,
    make_estimator,
    save_model,
)


def _data(n, seed):
    """A smooth synthetic marker-motion -> force map with 39 markers (78 features)."""
    rng = np.random.default_rng(seed)
    F = np.column_stack([rng.uniform(-4, 4, n), rng.uniform(-4, 4, n), -rng.uniform(0, 15, n)])
    ref = np.stack(np.meshgrid(np.arange(-3, 4), np.arange(-3, 3)), -1).reshape(-1, 2)[:39] * 31.0
    r = ref / 100.0
    shear = F[:, None, :2] * np.exp(-np.sum(r**2, 1))[None, :, None] * 2.0
    spread = (np.abs(F[:, 2]) ** (2 / 3))[:, None, None] * r[None] * 1.5
    D = shear + spread + rng.normal(0, 0.05, (n, 39, 2))
    return D.reshape(n, 78), F, ref


def test_fast_single_frame_knn_equals_scikit_learn():
    X, F, _ = _data(600, 0)
    m = KnnEstimator(k=50).fit(X, F)
    Xq, _, _ = _data(20, 1)
    batch = m.predict(Xq).force  # scikit-learn path
    single = np.vstack([m.predict(x).force for x in Xq])  # float32 brute-force path
    np.testing.assert_allclose(single, batch, atol=1e-9)


@pytest.mark.parametrize("name", list(ESTIMATORS))
def test_every_estimator_learns_and_reports_uncertainty(name):
    X, F, ref = _data(1500, 2)
    Xt, Ft, _ = _data(300, 3)
    kw = {"ref_px": ref} if name == "ridge" else ({"members": 2} if name == "mlp" else {})
    m = make_estimator(name, **kw).fit(X, F)
    p = m.predict(Xt)
    rmse = np.sqrt(np.mean(np.sum((p.force - Ft) ** 2, axis=1)))
    spread = np.sqrt(np.mean(np.sum((Ft - Ft.mean(0)) ** 2, axis=1)))
    assert rmse < 0.35 * spread, rmse
    assert p.std.shape == (300, 3) and np.all(p.std >= 0) and np.all(np.isfinite(p.std))


def test_save_load_round_trip_and_format_check(tmp_path):
    X, F, _ = _data(200, 4)
    m = KnnEstimator(k=10).fit(X, F)
    path = tmp_path / "m.force"
    save_model(m, path, {"pixel_pitch_mm": 0.055}, n_markers=39, metadata={"n_train": 200})
    m2, header = load_model(path)
    np.testing.assert_array_equal(m2.predict(X[:5]).force, m.predict(X[:5]).force)
    assert header["estimator"] == "knn" and header["n_markers"] == 39
    blob = pickle.loads(path.read_bytes())
    blob["format"] = "aerotact.force-model/0"
    path.write_bytes(pickle.dumps(blob))
    with pytest.raises(ValueError, match="model format"):
        load_model(path)
    (tmp_path / "junk").write_bytes(b"not a pickle")
    with pytest.raises(ValueError, match="not an aerotact force model"):
        load_model(tmp_path / "junk")


def test_bad_features_rejected():
    X, F, _ = _data(100, 5)
    m = KnnEstimator(k=5).fit(X, F)
    bad = X[:1].copy()
    bad[0, 7] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        m.predict(bad)
    with pytest.raises(ValueError, match="78"):
        m.predict(X[:, :40])
    with pytest.raises(ValueError, match="unknown force estimator"):
        make_estimator("svm")
