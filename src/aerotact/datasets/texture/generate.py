"""Simulated train/val/test splits of the texture rig, frame by frame in chunks (in worker
processes when asked), each frame from its own seeded stream."""

from __future__ import annotations

import json
from collections.abc import Callable

import numpy as np

from aerotact.datasets.texture.config import (
    META_FIELDS,
    NONE_FORCE_N,
    SPLIT_CODES,
    TextureGenConfig,
)
from aerotact.datasets.texture.dataset import TextureDataset, TextureSplit
from aerotact.datasets.texture.frames import encode_frame
from aerotact.datasets.texture.rig import rig_for
from aerotact.sensors.gelsight.config import GelSightConfig
from aerotact.types import CONTACT_LABEL, TEXTURE_CLASSES

__all__ = ["generate_dataset", "generate_split", "n_indenters"]

# Random stream of the indenter presses, in the place of a class id: (seed, code, 1000, index).
_INDENT_STREAM = 1000


def _chunk(args):
    cfg, gel, seed, code, items = args
    rig = rig_for(cfg, gel, seed, code)
    out = []
    for label, idx in items:
        stream = _INDENT_STREAM if label == CONTACT_LABEL else int(label)
        rng = np.random.default_rng([int(seed), code, stream, int(idx)])
        s = cfg.sensor_seeds[idx % len(cfg.sensor_seeds)]
        img, ref, meta = rig.sample(int(label), rng, s)
        out.append((encode_frame(img, cfg.encoding, cfg.jpeg_quality), int(label), meta,
                    encode_frame(ref, cfg.encoding, cfg.jpeg_quality)))
    return out


def generate_split(
    per_class: int,
    seed: int,
    split: str = "train",
    config: TextureGenConfig | None = None,
    gel: GelSightConfig | None = None,
    progress: Callable[[int], None] | None = None,
    workers: int = 1,
    executor=None,
) -> TextureSplit:
    """Simulate ``per_class`` frames of every class of ``TEXTURE_CLASSES``.

    Parameters
    ----------
    per_class : int
        Frames per class (> 0).
    seed : int
        Dataset seed; the split's random stream is ``(seed, split_code)``. Frame ``(c, i)``
        depends only on ``seed``, ``split``, ``c`` and ``i`` (not on ``workers``).
    split : str
        ``"train"``, ``"val"``, ``"test"`` (or ``"sequence"``): selects the stream and panels.
    config : TextureGenConfig
    gel : GelSightConfig
    progress : callable(k)
        Called with the number of frames just finished.
    workers : int
        Processes (each builds its sensors and panels once, ~0.5 s per sensor, ~0.4 s per tile).
    executor : aerotact.executor.Executor, optional
        Where the chunks of frames run instead (a Ray cluster, a pool the caller keeps); the
        frames are the same on any.

    Returns
    -------
    TextureSplit
        Frames ordered class by class, then ``round(config.indenters * per_class)`` untextured
        indenter presses (label ``CONTACT_LABEL``; frame i from stream ``(seed, code, 1000, i)``).
    """
    if not isinstance(per_class, (int, np.integer)) or isinstance(per_class, bool) or per_class <= 0:
        raise ValueError(f"per_class must be a positive integer, got {per_class!r}")
    if split not in SPLIT_CODES:
        raise ValueError(f"split={split!r}; allowed: {tuple(SPLIT_CODES)}")
    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    cfg = config or TextureGenConfig()
    gel = gel or GelSightConfig()
    code = SPLIT_CODES[split]
    items = [(c, i) for c in range(len(TEXTURE_CLASSES)) for i in range(per_class)]
    items += [(CONTACT_LABEL, i) for i in range(n_indenters(cfg, per_class))]
    step = 64
    jobs = [(cfg, gel, int(seed), code, items[lo:lo + step]) for lo in range(0, len(items), step)]
    rows: list = []
    if executor is None and workers == 1:
        for job in jobs:
            r = _chunk(job)
            rows.extend(r)
            if progress is not None:
                progress(len(r))
    else:
        from aerotact.executor import make_executor

        ex = executor or make_executor("local", workers)
        try:
            for o in ex.map(_chunk, jobs, ordered=True):
                rows.extend(o.value)
                if progress is not None:
                    progress(len(o.value))
        finally:
            if executor is None:
                ex.close()
    meta = {k: np.array([r[2][k] for r in rows], dtype=dt).reshape((len(rows),) + shp)
            for k, (dt, shp) in META_FIELDS.items()}
    return TextureSplit(images=[r[0] for r in rows], labels=np.array([r[1] for r in rows], np.int64),
                        meta=meta, seed=[int(seed), code], references=[r[3] for r in rows])


def n_indenters(cfg: TextureGenConfig, per_class: int) -> int:
    """Indenter presses of a split of ``per_class`` frames per class."""
    return int(round(cfg.indenters * per_class))


def generate_dataset(
    per_class: int,
    seed: int = 0,
    val_per_class: int | None = None,
    test_per_class: int | None = None,
    config: TextureGenConfig | None = None,
    gel: GelSightConfig | None = None,
    progress: Callable[[int], None] | None = None,
    workers: int = 1,
    executor=None,
) -> TextureDataset:
    """Train, val and test splits (disjoint seeds and panels; see the package docstring).

    Parameters
    ----------
    per_class : int
        Training frames per class (paper: 3,000).
    seed : int
    val_per_class, test_per_class : int, optional
        Default ``max(8, per_class // 5)`` each.
    config, gel, progress, workers, executor
        As :func:`generate_split`.
    """
    from aerotact import __version__

    cfg = config or TextureGenConfig()
    gel = gel or GelSightConfig()
    nv = val_per_class if val_per_class is not None else max(8, per_class // 5)
    nt = test_per_class if test_per_class is not None else max(8, per_class // 5)
    splits = {}
    for name, n in (("train", per_class), ("val", nv), ("test", nt)):
        splits[name] = generate_split(n, seed, name, cfg, gel, progress, workers, executor)
    meta = {
        "source": "simulated texture rig (aerotact.datasets.texture)",
        "seed": int(seed),
        "split_seeds": {k: v.seed for k, v in splits.items()},
        "per_class": {"train": per_class, "val": nv, "test": nt},
        "indenters": {"train": n_indenters(cfg, per_class), "val": n_indenters(cfg, nv),
                      "test": n_indenters(cfg, nt)},
        "none_force_n": NONE_FORCE_N,
        "generator": cfg.model_dump(mode="json"),
        "gel": json.loads(gel.model_dump_json()),
        "aerotact_version": __version__,
    }
    return TextureDataset(splits, TEXTURE_CLASSES, tuple(gel.shape), meta)
