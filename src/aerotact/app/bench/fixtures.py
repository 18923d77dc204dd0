"""Inputs and models the benchmark stages run on, built once per run and on demand.

* ``contacts``: a push as the GelSight sees it -- the wall texture under a moving view, the
  normal force rising to ~8 N and falling (the push flight holds 5 N), a shear of up to
  ~1.5 N drifting in direction, a small twist; 48 frames, seeded.
* ``frames``: those contacts through the simulated sensor (320 x 240 RGB, camera noise).
* force models: four estimators (knn, knn_weighted, ridge, mlp) fitted on a small simulated
  calibration set (``aerotact.datasets.force``, ``n_presses`` presses), or a given model file
  for its kind. Speed does not depend much on the training size beyond the kNN search
  (O(n) per query): the paper's 10,000 presses make knn slower than these few hundred, so
  pass ``--force-model`` to time a full-size model.
* texture models: an *untrained* ResNet18 per input size (inference time does not depend on
  the weights), exported to ONNX (fp32) and quantised (int8, static, calibrated on a few of
  the frames; as ``texture.quantize_onnx`` does it, and after onnxruntime's quantisation
  pre-processing); or a given ``.pt`` / ``.onnx`` model file at its own input size.
"""

from __future__ import annotations

import math
import tempfile
import time
from collections.abc import Callable
from functools import cached_property
from pathlib import Path

import numpy as np

__all__ = ["Fixtures", "TEXTURE_SIZES"]

# Texture network input sizes (H, W): the quick preset, the paper preset, the full frame.
TEXTURE_SIZES = ((64, 80), (120, 160), (240, 320))


class Fixtures:
    """Lazily built benchmark inputs (see the module docstring).

    Parameters
    ----------
    workdir : path, optional
        Where exported models go; default: a temporary folder removed by :meth:`close`.
    n_presses : int
        Calibration presses for the on-the-fly force models.
    force_model : path, optional
        A trained force model (``aerotact train force``) used for its estimator kind and in
        the push flights.
    texture_model : path, optional
        A trained texture model (``.pt`` or ``.onnx``).
    progress : callable(str), optional
        Told what is being built.
    """

    def __init__(
        self,
        workdir: str | Path | None = None,
        n_presses: int = 300,
        force_model: str | Path | None = None,
        texture_model: str | Path | None = None,
        progress: Callable[[str], None] | None = None,
    ) -> None:
        if n_presses < 60:
            raise ValueError(f"n_presses={n_presses}; allowed: >= 60 (knn uses K = 50 neighbours)")
        self._tmp = None
        if workdir is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="aerotact-bench-")
            workdir = self._tmp.name
        self.workdir = Path(workdir)
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.n_presses = int(n_presses)
        self.force_model_path = Path(force_model) if force_model else None
        self.texture_model_path = Path(texture_model) if texture_model else None
        if self.force_model_path is not None and not self.force_model_path.is_file():
            raise ValueError(f"--force-model {str(self.force_model_path)!r} does not exist")
        if self.texture_model_path is not None and not self.texture_model_path.is_file():
            raise ValueError(f"--texture-model {str(self.texture_model_path)!r} does not exist")
        self._progress = progress or (lambda _msg: None)
        self.calibration_s: float | None = None
        self.notes: dict[str, str] = {}

    def close(self) -> None:
        """Remove the temporary folder (when this object made one)."""
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    # ------------------------------------------------------------------ sensor inputs

    @cached_property
    def sensor(self):
        """The simulated GelSight (fast renderer, seed 0)."""
        from aerotact.sensors.gelsight import GelSightModel

        return GelSightModel(seed=0)

    @cached_property
    def contacts(self) -> list:
        """48 :class:`GelContact` of one push on a textured wall (see the module docstring)."""
        from aerotact.sensors.gelsight import GelContact, make_texture, sample_patch

        cfg = self.sensor.config
        rng = np.random.default_rng(4)
        tile = make_texture("diamond_vinyl", rng, 40.0, cfg.pixel_pitch_mm)
        out = []
        n = 48
        for i in range(n):
            s = math.sin(math.pi * (i + 0.5) / n)
            ang = 0.4 + 1.5 * i / n
            patch = sample_patch(tile, cfg.pixel_pitch_mm, (20.0 + 0.05 * i, 18.0 - 0.03 * i), 0.3,
                                 cfg.shape, cfg.pixel_pitch_mm)
            out.append(GelContact(
                normal_force_n=0.5 + 7.5 * s,
                shear_force_n=(1.5 * s * math.cos(ang), 1.5 * s * math.sin(ang)),
                torque_nm=0.003 * s,
                centre_mm=(0.3 * math.cos(ang), -0.2 * math.sin(ang)),
                texture_mm=patch,
            ))
        return out

    @cached_property
    def frames(self) -> list[np.ndarray]:
        """The contacts as camera frames, (240, 320, 3) uint8 RGB each (camera noise seeded)."""
        rng = np.random.default_rng(1)
        return [self.sensor.frame(c, rng)[0] for c in self.contacts]

    @cached_property
    def reference_frame(self) -> np.ndarray:
        """The no-contact frame (tracking reference)."""
        return self.sensor.reference_frame(np.random.default_rng(2))

    def tracker(self):
        """A fresh :class:`MarkerTracker` on the reference frame (39 markers)."""
        from aerotact.perception.markers import MarkerTracker

        return MarkerTracker(self.reference_frame)

    @cached_property
    def features(self) -> np.ndarray:
        """The tracked features of ``frames``, (48, 78) float32 px."""
        tr = self.tracker()
        return np.stack([tr.update(f).feature() for f in self.frames])

    # ------------------------------------------------------------------ force models

    @cached_property
    def calibration(self):
        """(ForceSplit, reference_px) of ``n_presses`` simulated presses; the wall time goes
        to ``calibration_s`` (the throughput measurement)."""
        from aerotact.datasets.force import generate_split

        self._progress(f"calibration data: {self.n_presses} presses")
        t0 = time.perf_counter()
        split, ref = generate_split(self.n_presses, seed=11)
        self.calibration_s = time.perf_counter() - t0
        return split, ref

    def force_model(self, name: str):
        """A fitted estimator of kind ``name`` (the given model file when it is of that kind,
        else fitted on the calibration presses), built once."""
        cache = self.__dict__.setdefault("_force", {})
        if name in cache:
            return cache[name]
        from aerotact.perception.force import load_model, make_estimator

        if self.force_model_path is not None and "_given" not in cache:
            cache["_given"] = load_model(self.force_model_path)[0]
        given = cache.get("_given")
        if given is not None and given.name == name:
            est = given
            self.notes[f"force_{name}"] = f"given model {str(self.force_model_path)!r}"
        else:
            split, ref = self.calibration
            X, F = split.features[split.valid], split.forces[split.valid]
            self._progress(f"fit force estimator {name} on {len(X)} presses")
            est = make_estimator(name, ref_px=ref) if name == "ridge" else make_estimator(name)
            est.fit(X, F)
            self.notes[f"force_{name}"] = f"fitted on the fly on {len(X)} simulated presses"
        cache[name] = est
        return est

    @property
    def force_models(self) -> dict:
        """name -> fitted estimator, for every registered estimator."""
        from aerotact.perception.force import ESTIMATORS

        return {n: self.force_model(n) for n in ESTIMATORS}

    @property
    def push_estimator(self):
        """The estimator of the push flights: the given model's kind, else the paper's knn."""
        name = "knn"
        if self.force_model_path is not None:
            from aerotact.perception.force import load_model

            cache = self.__dict__.setdefault("_force", {})
            cache.setdefault("_given", load_model(self.force_model_path)[0])
            name = cache["_given"].name
        est = self.force_model(name)
        if getattr(est, "test_rmse_xyz_n", None) is None:
            # The push flight sets the filter's tactile noise from the test RMSE; a typical
            # value for a small training set (docs/force.md) keeps the flight like the tests'.
            est.test_rmse_xyz_n = (0.8, 0.8, 2.0)
        return est

    # ------------------------------------------------------------------ texture models

    def texture_models(self, hw: tuple[int, int]) -> dict:
        """Texture models at input size ``hw``: ``eager`` (a :class:`TextureClassifier`),
        ``onnx`` (fp32) and ``onnx_int8`` (``texture.quantize_onnx``: onnxruntime's
        pre-processing, then static QDQ): paths of ONNX files (a session is built per thread
        count by the stage)."""
        cache = self.__dict__.setdefault("_texture", {})
        if hw in cache:
            return cache[hw]
        import torch

        from aerotact.perception.texture import (
            OnnxTextureModel,
            TextureClassifier,
            build_resnet18,
            export_onnx,
            quantize_onnx,
        )

        tag = f"{hw[0]}x{hw[1]}"
        given = self.texture_model_path
        models: dict = {}
        if given is not None and given.suffix.lower() == ".pt":
            clf = TextureClassifier.load(given)
            if tuple(clf.input_size) == tuple(hw):
                models["eager"] = clf
                self.notes[f"texture_{tag}"] = f"given model {str(given)!r}"
        if "eager" not in models:
            self._progress(f"texture model {tag}: untrained ResNet18, ONNX export, int8 quantisation")
            torch.manual_seed(0)
            models["eager"] = TextureClassifier(build_resnet18(), input_size=hw)
            self.notes.setdefault(f"texture_{tag}", "untrained ResNet18 (inference time does not depend on the weights)")
        models["eager"].model.eval()
        fp32 = self.workdir / f"texture_{tag}.onnx"
        if given is not None and given.suffix.lower() == ".onnx":
            probe = OnnxTextureModel(given, num_threads=1)
            if tuple(probe.input_size) == tuple(hw):
                fp32 = given
                self.notes[f"texture_{tag}"] = f"given model {str(given)!r}"
        if not fp32.is_file():
            export_onnx(models["eager"], fp32)
        calib = np.stack(self.frames[::6] + [self.reference_frame])
        int8 = self.workdir / f"texture_{tag}_int8.onnx"
        if not int8.is_file():
            ref = self.reference_frame if models["eager"].referenced else None
            quantize_onnx(fp32, int8, calib, mode="static", reference=ref)
        models["onnx"], models["onnx_int8"] = fp32, int8
        cache[hw] = models
        return models
