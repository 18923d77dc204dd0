"""The texture dataset in memory (splits of encoded frames, labels and metadata) and its HDF5
file (layout in the package docstring)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from aerotact.datasets.texture.frames import decode_frame
from aerotact.files import atomic_path
from aerotact.types import TEXTURE_CLASSES

__all__ = ["DATASET_FORMAT", "SPLITS", "TextureDataset", "TextureSplit", "load_dataset", "save_dataset"]

DATASET_FORMAT = "aerotact.texture-dataset/3"
SPLITS = ("train", "val", "test")


@dataclass
class TextureSplit:
    """One split: encoded frames, labels and per-frame metadata (all with n rows).

    Attributes
    ----------
    images : list of 1-D uint8 arrays
        Encoded (JPEG/PNG) RGB frames; :meth:`frame` decodes one.
    labels : (n,) int64
        Class index in ``classes``, or ``CONTACT_LABEL`` (-1): contact showing none of the classes
        (an untextured indenter press).
    meta : dict of str -> ndarray
        Per-frame metadata (:data:`META_FIELDS` for simulated data; may be empty for real data).
    seed : list of int
        The random stream of this split (``[seed, split_code]``), empty for real data.
    sources : list of str
        File paths (real data) or empty.
    references : list of 1-D uint8 arrays
        Per frame, the encoded no-contact frame of its sensor (taken at start, as the tracker's
        reference): what a referenced model reads the frame relative to. Frames of one real
        sensor share one array.
    """

    images: list
    labels: np.ndarray
    meta: dict = field(default_factory=dict)
    seed: list = field(default_factory=list)
    sources: list = field(default_factory=list)
    references: list = field(default_factory=list)

    def __len__(self) -> int:
        return int(len(self.labels))

    def frame(self, i: int) -> np.ndarray:
        """Decoded frame ``i``: (H, W, 3) uint8 RGB."""
        return decode_frame(self.images[i])

    def reference(self, i: int) -> np.ndarray:
        """The no-contact reference of frame ``i``: (H, W, 3) uint8 RGB.

        Raises
        ------
        ValueError
            The split has no references (ImageFolder without ``reference.png``).
        """
        if not self.references:
            raise ValueError("this split has no no-contact reference frames (an ImageFolder needs ROOT/reference.png,"
                             " the sensor's frame with nothing touching); a referenced model cannot read it")
        return decode_frame(self.references[i])

    def counts(self, n_classes: int = len(TEXTURE_CLASSES)) -> np.ndarray:
        """Frames per class, (n_classes,) int (contact-only frames, ``CONTACT_LABEL``, not counted)."""
        lab = np.asarray(self.labels, np.int64)
        return np.bincount(lab[lab >= 0], minlength=n_classes)


@dataclass
class TextureDataset:
    """Train/val/test splits and what they came from.

    Attributes
    ----------
    splits : dict str -> TextureSplit
    classes : tuple of str
    frame_shape : (int, int)
        (H, W) of every frame, px.
    meta : dict
        Generator config, seeds, source.
    """

    splits: dict
    classes: tuple = TEXTURE_CLASSES
    frame_shape: tuple = (240, 320)
    meta: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> TextureSplit:
        if name not in self.splits:
            raise KeyError(f"no split {name!r} in this dataset; it has {sorted(self.splits)}")
        return self.splits[name]


def _split_arrays(images, labels, meta: dict, references=()) -> list:
    """A split's arrays in checksum order: every encoded frame, the labels, the metadata columns,
    every encoded reference."""
    return [*((f"image/{i}", b) for i, b in enumerate(images)), ("label", labels), *sorted(meta.items()),
            *((f"reference/{i}", b) for i, b in enumerate(references))]


def save_dataset(ds: TextureDataset, path: str | Path) -> None:
    """Write a dataset to HDF5 (layout in the package docstring) with its checksums (the root's
    and one per split), under a temporary name moved into place when complete."""
    from aerotact.datasets.storage import seal

    vlen = h5py.vlen_dtype(np.uint8)
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format"] = DATASET_FORMAT
        f.attrs["classes"] = json.dumps(list(ds.classes))
        f.attrs["frame_shape"] = np.asarray(ds.frame_shape, np.int64)
        f.attrs["meta"] = json.dumps(ds.meta)
        seal(f, [])
        for name, sp in ds.splits.items():
            g = f.create_group(name)
            images = [np.asarray(b, np.uint8) for b in sp.images]
            d = g.create_dataset("image", (len(sp),), dtype=vlen)
            for i, b in enumerate(images):
                d[i] = b
            labels = np.asarray(sp.labels, np.int8)
            g.create_dataset("label", data=labels)
            meta = {k: np.asarray(v) for k, v in sp.meta.items()}
            for k, v in meta.items():
                g.create_dataset(k, data=v)
            refs = [np.asarray(b, np.uint8) for b in sp.references]
            if refs:
                r = g.create_dataset("reference", (len(refs),), dtype=vlen)
                for i, b in enumerate(refs):
                    r[i] = b
            g.attrs["seed"] = json.dumps(sp.seed)
            g.attrs["sources"] = json.dumps(sp.sources)
            seal(g, _split_arrays(images, labels, meta, refs))


def load_dataset(path: str | Path, splits: Sequence[str] | None = None) -> TextureDataset:
    """Read a dataset written by :func:`save_dataset`; the file's and each loaded split's
    checksum are verified (a split not asked for is not read).

    Raises
    ------
    ValueError
        When the file is missing, not a texture dataset of this format, a requested split is
        absent, or a checksum does not match.
    """
    from aerotact.datasets.storage import open_versioned, verify

    path = Path(path)
    with open_versioned(path, DATASET_FORMAT, "texture dataset", "aerotact dataset texture") as f:
        verify(f, [], path, "the file's header (classes, frame shape, metadata)")
        names = list(splits) if splits is not None else [s for s in f.keys()]
        out = {}
        for name in names:
            if name not in f:
                raise ValueError(f"split {name!r} not in {str(path)!r}; it has {sorted(f.keys())}")
            g = f[name]
            images = list(g["image"][...])
            labels = g["label"][...]
            meta = {k: g[k][...] for k in g.keys() if k not in ("image", "label", "reference")}
            refs = list(g["reference"][...]) if "reference" in g else []
            verify(g, _split_arrays(images, labels, meta, refs), path, f"the {name} split")
            out[name] = TextureSplit(images, labels.astype(np.int64), meta, json.loads(g.attrs.get("seed", "[]")),
                                     json.loads(g.attrs.get("sources", "[]")), refs)
        return TextureDataset(out, tuple(json.loads(f.attrs["classes"])),
                              tuple(int(x) for x in f.attrs["frame_shape"]), json.loads(f.attrs["meta"]))
