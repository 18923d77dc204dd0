import io
import json
import pickle
import zipfile

import numpy as np
import pytest

from aerotact.perception.force import (
    ESTIMATORS,
    KnnEstimator,
    MlpEstimator,
    load_model,
    make_estimator,
    save_model,
)
from tests.planted import RunsOnUnpickle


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


def test_knn_equals_scikit_learns_and_one_frame_equals_a_batch():
    from sklearn.neighbors import KNeighborsRegressor

    X, F, _ = _data(600, 0)
    m = KnnEstimator(k=50).fit(X, F)
    Xq, _, _ = _data(20, 1)
    batch = m.predict(Xq)
    single = [m.predict(x) for x in Xq]
    # the same neighbours frame by frame and in a batch: the same numbers, bit for bit
    assert np.vstack([p.force for p in single]).tobytes() == batch.force.tobytes()
    assert np.vstack([p.std for p in single]).tobytes() == batch.std.tobytes()
    # an independent search (scikit-learn's tree) finds the same neighbours: the same mean force
    sk = KNeighborsRegressor(n_neighbors=50).fit(X, F)
    np.testing.assert_allclose(batch.force, sk.predict(Xq), rtol=0, atol=1e-12)
    assert [sorted(m.neighbours(x)) for x in Xq] == [sorted(i) for i in sk.kneighbors(Xq, return_distance=False)]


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


def _fitted(name, n=400, seed=4):
    X, F, ref = _data(n, seed)
    kw = {"ref_px": ref} if name == "ridge" else ({"members": 2, "hidden": (16, 8)} if name == "mlp" else {})
    if name == "knn":
        kw = {"k": 10}
    return make_estimator(name, **kw).fit(X, F)


def _save(m, path, **meta):
    save_model(m, path, {"pixel_pitch_mm": 0.055}, n_markers=39,
               metadata={"n_train": 400, "test_rmse_xyz_n": [0.1, 0.2, 0.3], **meta})


@pytest.mark.parametrize("name", list(ESTIMATORS))
def test_round_trip_predicts_bit_for_bit(tmp_path, name):
    m = _fitted(name)
    Xq, _, _ = _data(30, 9)
    before = m.predict(Xq)
    before_single = [m.predict(x) for x in Xq[:5]]
    path = tmp_path / f"{name}.force"
    _save(m, path)
    m2, header = load_model(path)
    assert type(m2) is type(m) and m2.n_features == 78
    after = m2.predict(Xq)
    np.testing.assert_array_equal(after.force, before.force)
    np.testing.assert_array_equal(after.std, before.std)
    for x, b in zip(Xq[:5], before_single):  # the online single-frame path too
        a = m2.predict(x)
        np.testing.assert_array_equal(a.force, b.force)
        np.testing.assert_array_equal(a.std, b.std)
    assert header["format"] == "aerotact.force-model/2" and header["estimator"] == name
    assert header["n_markers"] == 39 and header["metadata"]["n_train"] == 400
    assert header["params"] == m.params()
    assert m2.test_rmse_xyz_n == (0.1, 0.2, 0.3)
    with zipfile.ZipFile(path) as zf:  # plain arrays and a JSON header, nothing else
        assert all(n == "header.json" or n.endswith(".npy") for n in zf.namelist())


@pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")
def test_ridge_and_mlp_compute_as_scikit_learn():
    from sklearn.linear_model import RidgeCV
    from sklearn.neural_network import MLPRegressor

    X, F, ref = _data(300, 6)
    r = make_estimator("ridge", ref_px=ref).fit(X, F)
    Z = r._standardise(r._design(X))
    np.testing.assert_array_equal(r._linear(Z), RidgeCV(alphas=r.alphas).fit(Z, F).predict(Z))
    net = MLPRegressor(hidden_layer_sizes=(16, 8), max_iter=50, random_state=0).fit(X, F)
    layers = list(zip(net.coefs_, net.intercepts_))
    np.testing.assert_array_equal(MlpEstimator._forward(layers, X), net.predict(X))


def test_pickle_model_is_refused_without_unpickling(tmp_path):
    marker = tmp_path / "pwned"
    planted = tmp_path / "old.force"
    planted.write_bytes(pickle.dumps({"format": "aerotact.force-model/1", "model": RunsOnUnpickle(marker)},
                                     protocol=pickle.HIGHEST_PROTOCOL))
    with pytest.raises(ValueError, match="format 1 .*used pickle and is not loaded for safety; retrain"):
        load_model(planted)
    assert not marker.exists()
    other = tmp_path / "other.force"
    other.write_bytes(pickle.dumps([RunsOnUnpickle(marker)]))
    with pytest.raises(ValueError, match="is a pickle, which is not loaded for safety"):
        load_model(other)
    assert not marker.exists()
    pickle.loads(planted.read_bytes())  # the planted file is live: unpickling it would have run the command
    assert marker.exists()


def _rewrite(path, edit):
    """Rewrite a model archive with ``edit(members)`` applied (a valid zip: only our checks can object)."""
    with zipfile.ZipFile(path) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    edit(members)
    with zipfile.ZipFile(path, "w") as zf:
        for n, b in members.items():
            zf.writestr(n, b)


def _edit_header(**changes):
    def edit(members):
        h = json.loads(members["header.json"])
        h.update(changes)
        members["header.json"] = json.dumps(h).encode()
    return edit


def _edit_array(members):
    a = np.lib.format.read_array(io.BytesIO(members["F.npy"]))
    a[3, 1] += 1e-3
    buf = io.BytesIO()
    np.lib.format.write_array(buf, a)
    members["F.npy"] = buf.getvalue()


@pytest.mark.parametrize("edit, match", [
    (_edit_array, "fails its checksum"),
    (_edit_header(metadata={"test_rmse_xyz_n": [0.0, 0.0, 0.0]}), "fails its checksum"),
    (_edit_header(format="aerotact.force-model/3"), "format version '3'.*reads 'aerotact.force-model/2'"),
    (_edit_header(format="someone.else/2"), "not an aerotact force model"),
    (lambda m: m.pop("F.npy"), "lacks \\['F.npy'\\]"),
    (lambda m: m.update({"extra.pkl": b"x"}), "holds \\['extra.pkl'\\]"),
    (lambda m: m.update({"F.npy": m["F.npy"].replace(b"(400, 3)", b"(9999999999, 3)")}), "declares .* holds"),
    (_edit_header(arrays="F"), "arrays must be a list of names"),
])
def test_tampered_model_is_refused_naming_the_file(tmp_path, edit, match):
    path = tmp_path / "m.force"
    _save(_fitted("knn"), path)
    _rewrite(path, edit)
    with pytest.raises(ValueError, match=match) as e:
        load_model(path)
    assert str(path) in str(e.value)


def test_damaged_truncated_foreign_and_wrong_marker_count(tmp_path):
    path = tmp_path / "m.force"
    _save(_fitted("knn"), path)
    data = path.read_bytes()
    flipped = tmp_path / "flipped.force"
    i = data.index(b"F.npy") + 400  # inside the stored array bytes
    flipped.write_bytes(data[:i] + bytes([data[i] ^ 0xFF]) + data[i + 1:])
    cut = tmp_path / "cut.force"
    cut.write_bytes(data[: len(data) // 2])
    junk = tmp_path / "junk.force"
    junk.write_bytes(b"not a model")
    for p, match in ((flipped, "damaged or truncated"), (cut, "damaged or truncated"),
                     (junk, "not an aerotact force model"), (tmp_path / "none.force", "does not exist")):
        with pytest.raises(ValueError, match=match) as e:
            load_model(p)
        assert str(p) in str(e.value)
    with pytest.raises(ValueError, match="model of 39 markers; 20 are tracked"):
        load_model(path, n_markers=20)
    m, _ = load_model(path, n_markers=39)
    with pytest.raises(ValueError, match="n_markers=20 does not match"):
        save_model(m, tmp_path / "bad.force", {}, n_markers=20)


def test_save_is_atomic(tmp_path, monkeypatch):
    path = tmp_path / "m.force"
    _save(_fitted("knn"), path)
    good = path.read_bytes()

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(np.lib.format, "write_array", boom)
    with pytest.raises(OSError, match="disk full"):
        _save(_fitted("ridge"), path)
    assert path.read_bytes() == good and sorted(tmp_path.iterdir()) == [path]
    with pytest.raises(OSError, match="disk full"):
        _save(_fitted("ridge"), tmp_path / "new.force")
    assert sorted(tmp_path.iterdir()) == [path]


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
