"""Simulated train/val/test splits of the texture rig, frame by frame in chunks (in worker
processes when asked), each frame from its own seeded stream."""

from __future__ import annotations

import json
import os
import tempfile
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
    cfg, gel, seed, code, items, tile_dir = args
    rig = rig_for(cfg, gel, seed, code, tile_dir)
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
        Processes (each builds its sensors once, ~0.5 s per sensor; the split's panel tiles,
        ~0.3 s each, are built once between them in a shared temporary folder).
    executor : aerotact.executor.Executor, optional
        Where the chunks of frames run instead (a Ray cluster, a pool the caller keeps); the
        frames are the same on any.

    Returns
    -------
    TextureSplit
        Frames ordered class by class, then ``round(config.indenters * per_class)`` untextured
        indenter presses (label ``CONTACT_LABEL``; frame i from stream ``(seed, code, 1000, i)``).
    """
    _check_counts(per_class=per_class)
    if split not in SPLIT_CODES:
        raise ValueError(f"split={split!r}; allowed: {tuple(SPLIT_CODES)}")
    _check_workers(workers)
    cfg = config or TextureGenConfig()
    gel = gel or GelSightConfig()
    code = SPLIT_CODES[split]
    jobs = _split_jobs(per_class, seed, code, cfg, gel, 64)
    return _assemble(_run_jobs([jobs], progress, workers, executor)[0], seed, code)


def _check_counts(**counts) -> None:
    """``ValueError`` naming the first of ``counts`` (frames per class) that is not a positive
    integer (a bool is not one)."""
    for name, n in counts.items():
        if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n <= 0:
            raise ValueError(f"{name} must be a positive integer, got {n!r}")


def _check_workers(workers) -> None:
    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")


def _split_jobs(per_class: int, seed: int, code: int, cfg: TextureGenConfig, gel: GelSightConfig,
                step: int) -> list:
    """The chunks of one split: ``_chunk``'s arguments but its tile folder (``_run_jobs`` adds
    it), ``step`` frames each (classes in order, then the indenter presses)."""
    items = [(c, i) for c in range(len(TEXTURE_CLASSES)) for i in range(per_class)]
    items += [(CONTACT_LABEL, i) for i in range(n_indenters(cfg, per_class))]
    return [(cfg, gel, int(seed), code, items[lo:lo + step]) for lo in range(0, len(items), step)]


def _run_jobs(groups: list[list], progress, workers: int, executor) -> list[list]:
    """Run groups of chunks (one group per split) in one pool of ``workers`` (in place for
    one), or on ``executor``; returns each group's rows in its chunks' order."""
    from aerotact.executor import make_executor

    w = executor.workers if executor is not None else workers
    rows: list[list] = [[] for _ in groups]
    ex = executor or make_executor("local", workers)  # one worker: in this process
    # A split in several chunks on several workers: its tiles are built once between them, in
    # a folder they share (rig.shared_tiles; a worker that cannot see it builds its own).
    with tempfile.TemporaryDirectory(prefix="aerotact-tiles-") as tmp:
        flat = []
        for g, jobs in enumerate(groups):
            share = None
            if w > 1 and len(jobs) > 1:
                share = os.path.join(tmp, str(g))
                os.mkdir(share)
            flat += [(g, (*job, share)) for job in jobs]
        try:
            for o in ex.map(_chunk, [job for _, job in flat], ordered=True):
                rows[flat[o.index][0]].extend(o.value)
                if progress is not None:
                    progress(len(o.value))
        finally:
            if executor is None:
                ex.close()
    return rows


def _assemble(rows: list, seed: int, code: int) -> TextureSplit:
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
        As :func:`generate_split`; the three splits run in one pool (or on ``executor``), val
        and test first, each in a piece per two workers, so that fewer workers build each
        split's sensors and panels. The frames are those :func:`generate_split` gives.
    """
    from aerotact import __version__

    cfg = config or TextureGenConfig()
    gel = gel or GelSightConfig()
    nv = val_per_class if val_per_class is not None else max(8, per_class // 5)
    nt = test_per_class if test_per_class is not None else max(8, per_class // 5)
    _check_counts(per_class=per_class, val_per_class=nv, test_per_class=nt)
    _check_workers(workers)
    # One pool for the three splits, the small ones first in a piece per pair of workers: a
    # worker builds the sensors and panels of each split it renders (~7 s a split at the
    # default sizes), so two workers render val and test each alone, then share train, whose
    # tiles they build once between them (rig.shared_tiles).
    w = executor.workers if executor is not None else workers
    sizes = {"train": per_class, "val": nv, "test": nt}
    groups = {}
    for name in ("val", "test", "train"):
        n_items = len(TEXTURE_CLASSES) * sizes[name] + n_indenters(cfg, sizes[name])
        step = 64 if name == "train" else max(1, -(-n_items // max(1, w // 2)))
        groups[name] = _split_jobs(sizes[name], seed, SPLIT_CODES[name], cfg, gel, step)
    rows = dict(zip(groups, _run_jobs(list(groups.values()), progress, workers, executor)))
    splits = {name: _assemble(rows[name], seed, SPLIT_CODES[name]) for name in ("train", "val", "test")}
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
