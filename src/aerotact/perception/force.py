"""Contact force from marker motion: the paper's kNN (K = 50) and stronger alternatives.

In: the marker feature, ``(n, 2N)`` float (dx, dy per tracked marker, px, interleaved as
``MarkerField.feature()`` gives it; N = 39 in the paper: 78 dimensions).
Out: ``ForcePrediction``: the 3-axis contact force in the GelSight sensor frame S [N]
(x right, y down the image, z out of the gel: pressing gives negative z) with a per-axis
standard deviation that the fusion filter uses as measurement noise.

Estimators (one interface: ``fit(features, forces)`` / ``predict(features)``):

- ``knn``: the paper's. Euclidean kNN on the raw feature, K = 50, uniform weights; the
  uncertainty is the spread of the neighbours' forces (``std / sqrt(K)`` is the error of
  their mean; we report the plain std, which also carries the label noise). The search
  (``perception.nearest``) is exact, for one frame and for a batch alike, and pruned by a
  principal-subspace bound: a frame against 10,000 presses computes some 70 distances.
- ``knn_weighted``: kNN on standardised features with inverse-distance weights and K chosen
  by cross-validation on the training set.
- ``ridge``: ridge regression on physically motivated features: mean motion (shear),
  mean radial spread and divergence (normal force, with its powers 1/2 and 2/3 because force
  grows with indentation^1.5), curl (torque), plus the raw feature.
- ``mlp``: an ensemble of five small multilayer perceptrons on standardised features; the
  ensemble spread is the uncertainty.

Saved models are a single file (``save_model`` / ``load_model``, format
``aerotact.force-model/2``): a zip archive of ``header.json`` (format, estimator and its
hyper-parameters, marker count, sensor config, metadata, the SHA-256 of the payload) and one
``.npy`` file per array of the fitted state (read with ``allow_pickle=False``). Nothing in it is
code: each estimator writes its fitted state as plain arrays (:meth:`ForceEstimator.state`) and
reads it back (:meth:`ForceEstimator.load_state`), and predicts bit for bit as before the save.
Format 1 was a pickle and is refused without being unpickled (docs/force.md).
"""

from __future__ import annotations

import json
import math
import zipfile
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aerotact.files import atomic_path, header_text, payload_sha256
from aerotact.smallvec import all_finite

__all__ = [
    "ForcePrediction",
    "ForceEstimator",
    "KnnEstimator",
    "WeightedKnnEstimator",
    "RidgeEstimator",
    "MlpEstimator",
    "ESTIMATORS",
    "make_estimator",
    "save_model",
    "load_model",
    "MODEL_FORMAT",
]

MODEL_FORMAT = "aerotact.force-model/2"
_PICKLE_FORMAT = "aerotact.force-model/1"  # a pickle: refused, never unpickled


@dataclass(frozen=True)
class ForcePrediction:
    """Predicted contact force.

    Attributes
    ----------
    force : (n, 3) ndarray
        Force the surface exerts on the gel, sensor frame S [N].
    std : (n, 3) ndarray
        Per-axis standard deviation of that estimate [N].
    """

    force: np.ndarray
    std: np.ndarray


def _check_xy(X: np.ndarray, F: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    X = np.asarray(X, dtype=np.float64)
    if X.ndim == 1:
        X = X[None, :]
    if X.ndim != 2 or X.shape[1] % 2 or X.shape[1] == 0:
        raise ValueError(f"features must have shape (n, 2N) with (dx, dy) per marker, got {X.shape}")
    if not all_finite(X):
        bad = np.argwhere(~np.isfinite(X))[0]
        raise ValueError(
            f"features contain NaN or inf (first at sample {bad[0]}, column {bad[1]}); "
            "drop invalid frames before predicting"
        )
    if F is not None:
        F = np.asarray(F, dtype=np.float64)
        if F.shape != (X.shape[0], 3):
            raise ValueError(f"forces must have shape ({X.shape[0]}, 3), got {F.shape}")
        if not np.all(np.isfinite(F)):
            raise ValueError("forces contain NaN or inf")
    return X, F


class ForceEstimator(ABC):
    """Feature -> force regressor with an uncertainty.

    ``test_rmse_xyz_n``: per-axis RMSE on the test split of the calibration it was fitted on
    [N] (sensor frame S), when known: :func:`load_model` sets it from the model file; the
    onboard stack takes it as the tactile noise of the paper's filter.
    """

    name: str = ""
    test_rmse_xyz_n: tuple[float, float, float] | None = None

    def __init__(self) -> None:
        self.n_features: int | None = None

    def fit(self, features: np.ndarray, forces: np.ndarray) -> ForceEstimator:
        """Fit on ``features`` (n, 2N) [px] and ``forces`` (n, 3) [N]."""
        X, F = _check_xy(features, forces)
        if X.shape[0] < 2:
            raise ValueError(f"need at least 2 training samples, got {X.shape[0]}")
        self.n_features = X.shape[1]
        self._fit(X, F)
        return self

    def predict(self, features: np.ndarray) -> ForcePrediction:
        """Predict for ``features`` (n, 2N) or one (2N,) vector [px]."""
        if self.n_features is None:
            raise RuntimeError(f"{self.name} estimator is not fitted")
        X, _ = _check_xy(features)
        if X.shape[1] != self.n_features:
            raise ValueError(
                f"features have {X.shape[1]} columns; this model was trained on {self.n_features} "
                f"({self.n_features // 2} markers)"
            )
        return self._predict(X)

    def params(self) -> dict:
        """The hyper-parameters (JSON values): ``make_estimator(name, **params)`` builds the
        same estimator unfitted."""
        return {}

    def state(self) -> dict[str, np.ndarray]:
        """The fitted state as plain arrays (what a model file stores)."""
        if self.n_features is None:
            raise ValueError(f"{self.name} estimator is not fitted; fit it before saving")
        return self._state()

    def load_state(self, arrays: Mapping[str, np.ndarray], n_features: int) -> ForceEstimator:
        """Restore the fitted state written by :meth:`state` (of a model fitted on ``n_features``
        columns); predictions are then bit-identical to the saved estimator's.

        Raises
        ------
        KeyError
            An array of the state is missing.
        """
        self._load_state(arrays)
        self.n_features = int(n_features)
        return self

    @abstractmethod
    def _fit(self, X: np.ndarray, F: np.ndarray) -> None: ...

    @abstractmethod
    def _predict(self, X: np.ndarray) -> ForcePrediction: ...

    @abstractmethod
    def _state(self) -> dict[str, np.ndarray]: ...

    @abstractmethod
    def _load_state(self, arrays: Mapping[str, np.ndarray]) -> None: ...


class KnnEstimator(ForceEstimator):
    """The paper's kNN: K nearest training samples (Euclidean, raw feature), mean force.

    The search is exact (:class:`~aerotact.perception.nearest.NearestTable`: float64 squared
    distances summed in column order, ties to the lower training index), pruned by a bound so
    that a 10,000-press table costs a frame some 70 distances, not 10,000; the same neighbours
    for one frame and for a batch, on every machine.

    Parameters
    ----------
    k : int
        Neighbours (paper: 50).
    """

    name = "knn"

    def __init__(self, k: int = 50):
        super().__init__()
        if k < 1:
            raise ValueError(f"k must be >= 1, got {k}")
        self.k = int(k)

    def params(self) -> dict:
        return {"k": self.k}

    def _fit(self, X: np.ndarray, F: np.ndarray) -> None:
        if X.shape[0] < self.k:
            raise ValueError(f"k={self.k} needs at least {self.k} training samples, got {X.shape[0]}")
        self._table(X, F)

    def _table(self, X: np.ndarray, F: np.ndarray) -> None:
        """The training table and its search structure (deterministic in ``X`` and ``F``)."""
        from aerotact.perception.nearest import NearestTable

        self._nearest = NearestTable(X)
        self._X = self._nearest.X  # the table's own float64 copy (saved as the model's X)
        self._F = np.ascontiguousarray(F, dtype=np.float64)

    def _state(self) -> dict[str, np.ndarray]:
        return {"X": self._X, "F": self._F}

    def _load_state(self, arrays: Mapping[str, np.ndarray]) -> None:
        self._table(arrays["X"], arrays["F"])

    def neighbours(self, x: np.ndarray) -> np.ndarray:
        """Indices (K,) of the K nearest training samples of one feature vector (2N,), nearest
        first (exact search; ties to the lower index)."""
        return self._nearest.query(x, self.k)

    def _predict(self, X: np.ndarray) -> ForcePrediction:
        # the mean and the spread of the neighbours' forces, one frame at a time (as NumPy's
        # mean and std compute them): a frame alone and in a batch give the same bits
        if X.shape[0] == 1:  # the onboard path: one frame
            m, s = self._nearest.mean_std(X[0], self.k, self._F)
            return ForcePrediction(m[None], s[None])
        rows = [self._nearest.mean_std(x, self.k, self._F) for x in X]
        return ForcePrediction(np.stack([m for m, _ in rows]), np.stack([s for _, s in rows]))


class _Standardised(ForceEstimator):
    def _standardise_fit(self, X: np.ndarray) -> np.ndarray:
        self.mu = X.mean(axis=0)
        self.sigma = X.std(axis=0) + 1e-6
        return (X - self.mu) / self.sigma

    def _standardise(self, X: np.ndarray) -> np.ndarray:
        return (X - self.mu) / self.sigma


class WeightedKnnEstimator(_Standardised):
    """kNN on standardised features, inverse-distance weights, K by 3-fold cross-validation.

    Parameters
    ----------
    k_grid : tuple of int
        Candidate K.
    """

    name = "knn_weighted"

    def __init__(self, k_grid: tuple[int, ...] = (5, 10, 20, 35, 50)):
        super().__init__()
        self.k_grid = tuple(int(k) for k in k_grid)

    def _fit(self, X: np.ndarray, F: np.ndarray) -> None:
        from sklearn.model_selection import KFold
        from sklearn.neighbors import KNeighborsRegressor

        Z = self._standardise_fit(X)
        ks = [k for k in self.k_grid if k < 0.6 * len(Z)] or [1]
        best, best_err = ks[0], math.inf
        for k in ks:
            err = 0.0
            for tr, va in KFold(3, shuffle=True, random_state=0).split(Z):
                m = KNeighborsRegressor(k, weights="distance").fit(Z[tr], F[tr])
                err += float(np.mean(np.sum((m.predict(Z[va]) - F[va]) ** 2, axis=1)))
            if err < best_err:
                best, best_err = k, err
        self._table(best, Z, F)

    def params(self) -> dict:
        return {"k_grid": list(self.k_grid)}

    def _table(self, k: int, Z: np.ndarray, F: np.ndarray) -> None:
        from sklearn.neighbors import KNeighborsRegressor

        self.k = int(k)
        self.sk = KNeighborsRegressor(self.k, weights="distance").fit(Z, F)
        self._Z, self._F = Z, F

    def _state(self) -> dict[str, np.ndarray]:
        return {"mu": self.mu, "sigma": self.sigma, "k": np.array(self.k), "Z": self._Z, "F": self._F}

    def _load_state(self, arrays: Mapping[str, np.ndarray]) -> None:
        self.mu, self.sigma = arrays["mu"], arrays["sigma"]
        self._table(int(arrays["k"]), arrays["Z"], arrays["F"])

    def _predict(self, X: np.ndarray) -> ForcePrediction:
        Z = self._standardise(X)
        dist, idx = self.sk.kneighbors(Z)
        w = 1.0 / np.maximum(dist, 1e-9)
        w /= w.sum(axis=1, keepdims=True)
        nb = self._F[idx]
        mean = np.einsum("nk,nkd->nd", w, nb)
        var = np.einsum("nk,nkd->nd", w, (nb - mean[:, None, :]) ** 2)
        return ForcePrediction(mean, np.sqrt(var))


def physical_features(X: np.ndarray, ref_px: np.ndarray | None = None) -> np.ndarray:
    """Physically motivated summary of the marker motion.

    Parameters
    ----------
    X : (n, 2N) ndarray
        Interleaved (dx, dy) per marker [px].
    ref_px : (N, 2) ndarray, optional
        Reference marker positions [px]; without them a square-ish layout centred on the mean
        is not available, so only translation-type features are formed.

    Returns
    -------
    (n, m) ndarray: mean dx, dy; mean radial spread, its |.|^(1/2) and |.|^(2/3) (normal force
    grows like indentation^1.5 while spread grows like the contact radius); divergence and
    curl estimates; RMS motion.
    """
    n, d2 = X.shape
    D = X.reshape(n, d2 // 2, 2)
    mean = D.mean(axis=1)
    rel = D - mean[:, None, :]
    feats = [mean, np.sqrt((D**2).sum(axis=2).mean(axis=1, keepdims=True))]
    if ref_px is not None:
        r = ref_px - ref_px.mean(axis=0)
        rn = np.linalg.norm(r, axis=1) + 1e-6
        er = r / rn[:, None]
        et = np.stack([-er[:, 1], er[:, 0]], axis=1)
        radial = (rel * er[None]).sum(axis=2).mean(axis=1, keepdims=True)
        tangential = (rel * et[None]).sum(axis=2).mean(axis=1, keepdims=True)
        feats += [
            radial,
            np.sign(radial) * np.abs(radial) ** 0.5,
            np.sign(radial) * np.abs(radial) ** (2.0 / 3.0),
            tangential,
            radial**2,
        ]
    return np.concatenate(feats, axis=1)


class RidgeEstimator(_Standardised):
    """Ridge regression on the raw feature plus ``physical_features``; residual std as the
    uncertainty.

    Parameters
    ----------
    ref_px : (N, 2) ndarray, optional
        Reference positions of the tracked markers (for the radial/tangential features).
    alphas : tuple of float
        Regularisation grid (chosen by efficient leave-one-out, scikit-learn ``RidgeCV``).
    """

    name = "ridge"

    def __init__(self, ref_px: np.ndarray | None = None, alphas=(0.1, 1.0, 10.0, 100.0)):
        super().__init__()
        self.ref_px = None if ref_px is None else np.asarray(ref_px, dtype=float)
        self.alphas = tuple(alphas)

    def _design(self, X: np.ndarray) -> np.ndarray:
        return np.concatenate([X, physical_features(X, self.ref_px)], axis=1)

    def _fit(self, X: np.ndarray, F: np.ndarray) -> None:
        from sklearn.linear_model import RidgeCV

        if self.ref_px is not None and self.ref_px.shape != (X.shape[1] // 2, 2):
            raise ValueError(f"ref_px must have shape ({X.shape[1] // 2}, 2), got {self.ref_px.shape}")
        Z = self._standardise_fit(self._design(X))
        sk = RidgeCV(alphas=self.alphas).fit(Z, F)
        self.alpha, self.coef, self.intercept = float(sk.alpha_), sk.coef_, sk.intercept_
        self.resid_std = (self._linear(Z) - F).std(axis=0)

    def _linear(self, Z: np.ndarray) -> np.ndarray:
        # F = Z W^T + b, as scikit-learn's linear models compute it
        return Z @ self.coef.T + self.intercept

    def params(self) -> dict:
        return {"alphas": list(self.alphas)}

    def _state(self) -> dict[str, np.ndarray]:
        st = {"mu": self.mu, "sigma": self.sigma, "alpha": np.array(self.alpha), "coef": self.coef,
              "intercept": self.intercept, "resid_std": self.resid_std}
        return st if self.ref_px is None else {**st, "ref_px": self.ref_px}

    def _load_state(self, arrays: Mapping[str, np.ndarray]) -> None:
        self.ref_px = arrays.get("ref_px")
        self.mu, self.sigma, self.alpha = arrays["mu"], arrays["sigma"], float(arrays["alpha"])
        self.coef, self.intercept, self.resid_std = arrays["coef"], arrays["intercept"], arrays["resid_std"]

    def _predict(self, X: np.ndarray) -> ForcePrediction:
        Z = self._standardise(self._design(X))
        f = self._linear(Z)
        return ForcePrediction(f, np.broadcast_to(self.resid_std, f.shape).copy())


class MlpEstimator(_Standardised):
    """Ensemble of small MLPs (scikit-learn ``MLPRegressor``) on standardised features.

    Parameters
    ----------
    hidden : tuple of int
        Hidden layer widths.
    members : int
        Ensemble size; the spread of the members is the uncertainty (plus the validation
        residual, so it never collapses to zero).
    seed : int
    """

    name = "mlp"

    def __init__(self, hidden: tuple[int, ...] = (128, 64), members: int = 5, seed: int = 0):
        super().__init__()
        self.hidden = tuple(hidden)
        self.members = int(members)
        self.seed = int(seed)

    def _fit(self, X: np.ndarray, F: np.ndarray) -> None:
        from sklearn.neural_network import MLPRegressor

        Z = self._standardise_fit(X)
        self.f_mu, self.f_sigma = F.mean(axis=0), F.std(axis=0) + 1e-6
        T = (F - self.f_mu) / self.f_sigma
        self.layers = []
        for i in range(self.members):
            net = MLPRegressor(
                hidden_layer_sizes=self.hidden,
                alpha=1e-4,
                learning_rate_init=2e-3,
                max_iter=300,
                early_stopping=True,
                validation_fraction=0.1,
                n_iter_no_change=15,
                random_state=self.seed + i,
            )
            net.fit(Z, T)
            self.layers.append(list(zip(net.coefs_, net.intercepts_)))
        pred = self._members(Z).mean(axis=0)
        self.resid_std = (pred - F).std(axis=0)

    @staticmethod
    def _forward(layers: list, Z: np.ndarray) -> np.ndarray:
        """One member's output: ReLU hidden layers, identity output (scikit-learn's forward
        pass, operation for operation, so the numbers are its own)."""
        a = Z
        for j, (W, b) in enumerate(layers):
            a = a @ W
            a += b
            if j < len(layers) - 1:
                np.maximum(a, 0, out=a)
        return a

    def _members(self, Z: np.ndarray) -> np.ndarray:
        return np.stack([self._forward(m, Z).reshape(len(Z), 3) * self.f_sigma + self.f_mu for m in self.layers])

    def params(self) -> dict:
        return {"hidden": list(self.hidden), "members": self.members, "seed": self.seed}

    def _state(self) -> dict[str, np.ndarray]:
        st = {"mu": self.mu, "sigma": self.sigma, "f_mu": self.f_mu, "f_sigma": self.f_sigma,
              "resid_std": self.resid_std}
        for i, m in enumerate(self.layers):
            for j, (W, b) in enumerate(m):
                st[f"member{i}.W{j}"], st[f"member{i}.b{j}"] = W, b
        return st

    def _load_state(self, arrays: Mapping[str, np.ndarray]) -> None:
        self.mu, self.sigma = arrays["mu"], arrays["sigma"]
        self.f_mu, self.f_sigma, self.resid_std = arrays["f_mu"], arrays["f_sigma"], arrays["resid_std"]
        n_layers = len(self.hidden) + 1
        self.layers = [[(arrays[f"member{i}.W{j}"], arrays[f"member{i}.b{j}"]) for j in range(n_layers)]
                       for i in range(self.members)]

    def _predict(self, X: np.ndarray) -> ForcePrediction:
        P = self._members(self._standardise(X))
        std = np.sqrt(P.var(axis=0) + self.resid_std**2)
        return ForcePrediction(P.mean(axis=0), std)


ESTIMATORS: dict[str, type[ForceEstimator]] = {
    "knn": KnnEstimator,
    "knn_weighted": WeightedKnnEstimator,
    "ridge": RidgeEstimator,
    "mlp": MlpEstimator,
}


def make_estimator(name: str, **kwargs) -> ForceEstimator:
    """Build an estimator by name; unknown names list the known ones."""
    try:
        cls = ESTIMATORS[name]
    except KeyError:
        raise ValueError(f"unknown force estimator {name!r}; known: {', '.join(ESTIMATORS)}") from None
    return cls(**kwargs)


def _format_parts(fmt: str) -> tuple[str, str]:
    name, _, version = fmt.rpartition("/")
    return name, version


def _payload_sha256(header: dict, arrays: Mapping[str, np.ndarray]) -> str:
    """SHA-256 of a model file's payload: its header (without the checksum) and every array."""
    return payload_sha256([("header", header_text(header)), *((n, arrays[n]) for n in sorted(arrays))])


def save_model(
    estimator: ForceEstimator,
    path: str | Path,
    sensor_config: dict,
    n_markers: int,
    metadata: dict | None = None,
) -> None:
    """Write a fitted estimator with its format version, marker count and sensor config.

    The file (format ``aerotact.force-model/2``) is a zip archive of ``header.json`` and one
    ``.npy`` per array of :meth:`ForceEstimator.state`; it is written under a temporary name
    and moved into place when complete.
    """
    if estimator.n_features is None:
        raise ValueError("cannot save an unfitted estimator")
    if 2 * int(n_markers) != estimator.n_features:
        raise ValueError(f"n_markers={n_markers} does not match the estimator's {estimator.n_features} feature "
                         "columns (2 per marker)")
    from aerotact import __version__

    arrays = {k: np.asarray(v) for k, v in estimator.state().items()}
    header = json.loads(json.dumps({
        "format": MODEL_FORMAT,
        "estimator": estimator.name,
        "params": estimator.params(),
        "n_features": int(estimator.n_features),
        "n_markers": int(n_markers),
        "feature": "dx,dy per marker interleaved, px, sensor image frame",
        "sensor_config": sensor_config,
        "package_version": __version__,
        "metadata": metadata or {},
        "arrays": sorted(arrays),
    }))
    header["sha256"] = _payload_sha256(header, arrays)
    with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_STORED) as zf:
        zf.writestr("header.json", json.dumps(header, indent=1) + "\n")
        for name in header["arrays"]:
            with zf.open(f"{name}.npy", "w", force_zip64=True) as fh:
                np.lib.format.write_array(fh, arrays[name], allow_pickle=False)  # keeps C or Fortran order


def _refuse_non_zip(p: Path) -> None:
    """Raise for a file that is not a zip archive, telling a format-1 pickle by its bytes (it is
    never unpickled)."""
    with open(p, "rb") as fh:
        head = fh.read(4096)
    if head.startswith(b"PK\x03\x04"):
        return
    if _PICKLE_FORMAT.encode() in head:
        raise ValueError(f"{str(p)!r} is a force model of format 1 ({_PICKLE_FORMAT!r}), which used pickle and is "
                         f"not loaded for safety; retrain it with `aerotact train force` (format {MODEL_FORMAT!r})")
    if head[:1] == b"\x80":
        raise ValueError(f"{str(p)!r} is a pickle, which is not loaded for safety; a force model is a zip archive "
                         f"of format {MODEL_FORMAT!r} (`aerotact train force`)")
    raise ValueError(f"{str(p)!r} is not an aerotact force model (not a zip archive of format {MODEL_FORMAT!r})")


def _read_archive(p: Path) -> tuple[dict, dict[str, np.ndarray]]:
    """The header and the arrays of a model file, format and member list checked."""
    with zipfile.ZipFile(p) as zf:
        names = set(zf.namelist())
        if "header.json" not in names:
            raise ValueError(f"{str(p)!r} is not an aerotact force model (its zip archive has no header.json)")
        try:
            header = json.loads(zf.read("header.json"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ValueError(f"{str(p)!r} has an unreadable header.json ({exc})") from None
        fmt = header.get("format") if isinstance(header, dict) else None
        if not isinstance(fmt, str) or _format_parts(fmt)[0] != _format_parts(MODEL_FORMAT)[0]:
            raise ValueError(f"{str(p)!r} is not an aerotact force model (format {fmt!r}; expected {MODEL_FORMAT!r})")
        if fmt != MODEL_FORMAT:
            raise ValueError(f"{str(p)!r} has force model format version {_format_parts(fmt)[1]!r} ({fmt!r}); this "
                             f"aerotact reads {MODEL_FORMAT!r} (retrain with `aerotact train force`)")
        missing = [k for k in ("estimator", "params", "n_features", "n_markers", "arrays", "sha256") if k not in header]
        if missing:
            raise ValueError(f"{str(p)!r}: header.json lacks {missing}")
        if not (isinstance(header["arrays"], list) and all(isinstance(n, str) for n in header["arrays"])
                and isinstance(header["params"], dict)):
            raise ValueError(f"{str(p)!r}: header.json's arrays must be a list of names and its params a mapping")
        expected = {"header.json", *(f"{n}.npy" for n in header["arrays"])}
        if names != expected:
            raise ValueError(f"{str(p)!r}: the archive holds {sorted(names - expected)} beyond its header's arrays, "
                             f"or lacks {sorted(expected - names)}")
        arrays = {n: _read_npy(zf, f"{n}.npy", p) for n in header["arrays"]}
    return header, arrays


def _read_npy(zf: zipfile.ZipFile, member: str, p: Path) -> np.ndarray:
    """One ``.npy`` member, ``allow_pickle=False``; its header must not declare more data than the
    member holds (no allocation on a forged shape)."""
    fmt = np.lib.format
    info = zf.getinfo(member)
    try:
        with zf.open(info) as fh:
            version = fmt.read_magic(fh)
            read_header = fmt.read_array_header_1_0 if version == (1, 0) else fmt.read_array_header_2_0
            shape, _, dtype = read_header(fh)
        if dtype.itemsize * math.prod(shape) > info.file_size:
            raise ValueError(f"its header declares {shape} {dtype} but the member holds {info.file_size} bytes")
        with zf.open(info) as fh:
            return fmt.read_array(fh, allow_pickle=False)
    except ValueError as exc:
        raise ValueError(f"{str(p)!r}: array {member!r} is unreadable ({exc})") from None


def load_model(path: str | Path, n_markers: int | None = None) -> tuple[ForceEstimator, dict]:
    """Read a model written by ``save_model``; return the estimator and its header.

    Nothing in the file is executed: the header is JSON, the arrays are ``.npy`` read with
    ``allow_pickle=False``, and the checksum is verified before the estimator is built.

    Parameters
    ----------
    path : path
    n_markers : int, optional
        The marker count the caller tracks; a model for another count is refused.

    Raises
    ------
    ValueError
        Naming the file: missing; not a force model; a format-1 (pickle) file or another
        format version; damaged or truncated; a checksum mismatch; a wrong marker count.
    """
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"force model {str(p)!r} does not exist")
    _refuse_non_zip(p)
    try:
        header, arrays = _read_archive(p)
    except (zipfile.BadZipFile, EOFError) as exc:
        raise ValueError(f"{str(p)!r} is damaged or truncated ({exc}); retrain or copy it again") from None
    if _payload_sha256(header, arrays) != header["sha256"]:
        raise ValueError(f"{str(p)!r} fails its checksum: the payload was changed or damaged after it was written "
                         "(header sha256 does not match)")
    kind = header["estimator"]
    if kind not in ESTIMATORS:
        raise ValueError(f"{str(p)!r} holds an unknown estimator {kind!r}; known: {', '.join(ESTIMATORS)}")
    n_feat = int(header["n_features"])
    if 2 * int(header["n_markers"]) != n_feat:
        raise ValueError(f"{str(p)!r}: header says {header['n_markers']} markers but the model has {n_feat} "
                         "feature columns (2 per marker)")
    if n_markers is not None and int(header["n_markers"]) != int(n_markers):
        raise ValueError(f"{str(p)!r} is a model of {header['n_markers']} markers; {n_markers} are tracked "
                         "(train a model on the markers tracked)")
    try:
        est = make_estimator(kind, **header["params"]).load_state(arrays, n_feat)
    except (KeyError, TypeError) as exc:
        raise ValueError(f"{str(p)!r}: the {kind} state is incomplete or its parameters are wrong ({exc!r})") from None
    rmse = header.get("metadata", {}).get("test_rmse_xyz_n")
    if rmse is not None:
        est.test_rmse_xyz_n = tuple(float(v) for v in rmse)
    return est, header
