"""Real sensor frames from an ImageFolder tree (``root/<class>/*.png|jpg``, or
``root/{train,val,test}/<class>/...``), and the one loader for either a folder or an HDF5 file."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from aerotact.datasets.texture.dataset import (
    SPLITS,
    TextureDataset,
    TextureSplit,
    load_dataset,
)
from aerotact.types import TEXTURE_CLASSES

__all__ = ["load_image_folder", "load_texture_data"]

_IMAGE_EXT = (".png", ".jpg", ".jpeg", ".bmp")
MIN_SIDE_PX = 32  # perception.texture.parse_input_size's smallest side


def _check_balance(name: str, counts: dict, max_imbalance: float | None) -> None:
    empty = [c for c, n in counts.items() if n == 0]
    if empty:
        raise ValueError(f"{name}: no images for class(es) {empty}; every class needs images")
    if max_imbalance is not None:
        hi, lo = max(counts.values()), min(counts.values())
        if hi > max_imbalance * lo:
            raise ValueError(
                f"{name} is unbalanced: {counts} (largest/smallest = {hi / lo:.1f} > allowed {max_imbalance}); "
                "collect more frames of the small classes or pass a larger max_imbalance"
            )


def _read_folder(root: Path, classes: Sequence[str], frame_shape) -> tuple[list, list, list, tuple]:
    sub = sorted(p for p in root.iterdir() if p.is_dir())
    unknown = [p.name for p in sub if p.name not in classes]
    if unknown:
        raise ValueError(f"{str(root)!r} has folder(s) {unknown} that are not classes; allowed: {list(classes)}")
    images, labels, sources = [], [], []
    shape = frame_shape
    for p in sub:
        cid = list(classes).index(p.name)
        for fpath in sorted(q for q in p.iterdir() if q.suffix.lower() in _IMAGE_EXT):
            data = np.fromfile(fpath, np.uint8)
            img = cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if data.size else None
            if img is None:
                raise ValueError(f"could not read image {str(fpath)!r}" + (": the file is empty" if not data.size else ""))
            if img.ndim == 2 or img.shape[2] == 1:
                raise ValueError(f"image {str(fpath)!r} is grayscale (one channel); GelSight frames are RGB (the "
                                 "texture model reads colour)")
            if shape is None:
                if min(img.shape[:2]) < MIN_SIDE_PX:
                    raise ValueError(f"image {str(fpath)!r} is {img.shape[1]}x{img.shape[0]} px (W x H); a frame needs "
                                     f"at least {MIN_SIDE_PX} px a side (the classifier's smallest input)")
                shape = img.shape[:2]
            elif img.shape[:2] != tuple(shape):
                raise ValueError(f"image {str(fpath)!r} is {img.shape[1]}x{img.shape[0]} px (W x H); "
                                 f"all frames must be {shape[1]}x{shape[0]} px")
            images.append(data)
            labels.append(cid)
            sources.append(str(fpath))
    return images, labels, sources, shape


def _read_reference(root: Path, shape) -> np.ndarray | None:
    """``root/reference.png`` (or .jpg): the sensor's no-contact frame, encoded; None if absent.
    ``ValueError`` when it is unreadable, grey or of another size than the frames."""
    for ext in _IMAGE_EXT:
        p = root / f"reference{ext}"
        if p.is_file():
            data = np.fromfile(p, np.uint8)
            img = cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if data.size else None
            if img is None:
                raise ValueError(f"could not read the reference frame {str(p)!r}")
            if img.ndim != 3 or img.shape[2] != 3:
                raise ValueError(f"the reference frame {str(p)!r} is not RGB (shape {img.shape}); it must be a frame "
                                 "of the same sensor as the class folders")
            if shape is not None and img.shape[:2] != tuple(shape):
                raise ValueError(f"the reference frame {str(p)!r} is {img.shape[1]}x{img.shape[0]} px (W x H) but the "
                                 f"frames are {shape[1]}x{shape[0]} px: take it with the same sensor and camera mode")
            return data
    return None


def load_image_folder(
    root: str | Path,
    classes: Sequence[str] = TEXTURE_CLASSES,
    val_fraction: float = 0.15,
    test_fraction: float = 0.15,
    seed: int = 0,
    max_imbalance: float | None = 3.0,
) -> TextureDataset:
    """Real sensor frames in an ImageFolder layout -> a :class:`TextureDataset`.

    Layouts: ``root/<class>/*.png|jpg`` (split here, stratified, seeded) or
    ``root/train/<class>/...`` with ``val`` and ``test`` beside it (used as given).
    ``root/reference.png`` (the sensor's frame with nothing touching, as the tracker takes at
    start) is the reference of every frame, which a referenced model needs. Class
    folders are named by ``classes`` (default ``TEXTURE_CLASSES``); every class must have
    images. Files are kept encoded (PNG/JPEG bytes as on disk) and decoded on use.

    Parameters
    ----------
    root : path
    classes : sequence of str
        Class vocabulary in class-id order.
    val_fraction, test_fraction : float
        For the flat layout.
    seed : int
        Split shuffle seed.
    max_imbalance : float or None
        Largest allowed ratio of the biggest to the smallest class in a split (None: no check).

    Raises
    ------
    ValueError
        Missing/empty folder, unknown class folder, an empty class, an unreadable, grayscale or
        tiny frame (under ``MIN_SIDE_PX`` a side), frames of mixed sizes, an unbalanced split.
    """
    root = Path(root)
    if not root.is_dir():
        raise ValueError(f"image folder {str(root)!r} does not exist or is not a folder")
    if not (0 <= val_fraction < 1 and 0 <= test_fraction < 1 and val_fraction + test_fraction < 1):
        raise ValueError(f"val_fraction={val_fraction}, test_fraction={test_fraction} must be >= 0 and sum < 1")
    if max_imbalance is not None and not (math.isfinite(max_imbalance) and max_imbalance >= 1):
        raise ValueError(f"max_imbalance={max_imbalance} must be None or a finite ratio >= 1 (largest class / "
                         "smallest)")
    meta = {"source": "image folder", "root": str(root)}
    if (root / "train").is_dir():
        splits, shape = {}, None
        for name in SPLITS:
            if not (root / name).is_dir():
                continue
            im, lab, src, shape = _read_folder(root / name, classes, shape)
            if not im:
                raise ValueError(f"{str(root / name)!r} holds no images ({', '.join(_IMAGE_EXT)})")
            counts = {c: int(n) for c, n in zip(classes, np.bincount(lab, minlength=len(classes)))}
            _check_balance(f"split {name!r} of {str(root)!r}", counts, max_imbalance if name == "train" else None)
            splits[name] = TextureSplit(im, np.asarray(lab, np.int64), {}, [], src)
        ref = _read_reference(root, shape)
        for sp in splits.values():
            sp.references = [ref] * len(sp) if ref is not None else []
        return TextureDataset(splits, tuple(classes), tuple(shape), meta)
    im, lab, src, shape = _read_folder(root, classes, None)
    if not im:
        raise ValueError(f"{str(root)!r} holds no class folders with images; expected root/<class>/*.png "
                         f"with classes {list(classes)}")
    lab = np.asarray(lab, np.int64)
    counts = {c: int(n) for c, n in zip(classes, np.bincount(lab, minlength=len(classes)))}
    _check_balance(f"image folder {str(root)!r}", counts, max_imbalance)
    rng = np.random.default_rng(seed)
    idx = {s: [] for s in SPLITS}
    for c in range(len(classes)):
        ii = rng.permutation(np.flatnonzero(lab == c))
        nv, nt = int(round(val_fraction * len(ii))), int(round(test_fraction * len(ii)))
        idx["val"] += list(ii[:nv])
        idx["test"] += list(ii[nv:nv + nt])
        idx["train"] += list(ii[nv + nt:])
    ref = _read_reference(root, shape)
    splits = {s: TextureSplit([im[i] for i in ix], lab[ix], {}, [], [src[i] for i in ix],
                              [ref] * len(ix) if ref is not None else [])
              for s, ix in idx.items() if ix}
    meta.update(seed=seed, val_fraction=val_fraction, test_fraction=test_fraction)
    return TextureDataset(splits, tuple(classes), tuple(shape), meta)


def load_texture_data(path: str | Path, **kwargs) -> TextureDataset:
    """An HDF5 texture dataset (a file) or an ImageFolder tree (a folder)."""
    path = Path(path)
    if path.is_dir():
        return load_image_folder(path, **kwargs)
    return load_dataset(path)
