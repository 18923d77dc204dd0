"""HDF5 round trip of a texture dataset and the errors of a bad file or split."""

import numpy as np
import pytest

from aerotact.datasets import texture as td
from aerotact.types import TEXTURE_CLASSES


def test_hdf5_roundtrip(tmp_path, split):
    ds = td.TextureDataset({"train": split, "val": split}, TEXTURE_CLASSES, (240, 320), {"seed": 5})
    td.save_dataset(ds, tmp_path / "d.h5")
    back = td.load_dataset(tmp_path / "d.h5")
    assert sorted(back.splits) == ["train", "val"] and back.meta == {"seed": 5}
    np.testing.assert_array_equal(back["train"].labels, split.labels)
    np.testing.assert_array_equal(back["train"].frame(3), split.frame(3))
    np.testing.assert_allclose(back["train"].meta["panel_mm"], split.meta["panel_mm"])
    with pytest.raises(ValueError, match="split 'test'"):
        td.load_dataset(tmp_path / "d.h5", splits=["test"])
    with pytest.raises(KeyError, match="no split"):
        back["test"]
    (tmp_path / "x.h5").write_bytes(b"nope")
    with pytest.raises(ValueError, match="not an HDF5"):
        td.load_dataset(tmp_path / "x.h5")
    with pytest.raises(ValueError, match="does not exist"):
        td.load_dataset(tmp_path / "missing.h5")


def _tamper(path, edit):
    import h5py

    with h5py.File(path, "a") as f:
        edit(f)


@pytest.mark.parametrize("edit, where", [
    (lambda f: f["train"]["image"].__setitem__(2, np.r_[f["train"]["image"][2][:-1], 0].astype(np.uint8)),
     "the train split"),
    (lambda f: f["val"]["label"].__setitem__(0, 6), "the val split"),
    (lambda f: f["val"]["normal_force_n"].__setitem__(1, 99.0), "the val split"),
    (lambda f: f["val"].attrs.__setitem__("seed", "[9, 9]"), "the val split"),
    (lambda f: f.attrs.__setitem__("classes", '["none", "a", "b", "c", "d", "e", "f"]'), "the file's header"),
])
def test_tampered_split_or_header_fails_its_checksum(tmp_path, split, edit, where):
    path = tmp_path / "d.h5"
    td.save_dataset(td.TextureDataset({"train": split, "val": split}, TEXTURE_CLASSES, (240, 320), {}), path)
    _tamper(path, edit)
    with pytest.raises(ValueError, match=f"{where}.* fails its checksum") as e:
        td.load_dataset(path)
    assert str(path) in str(e.value)


def test_only_the_splits_loaded_are_verified_and_old_format_refused(tmp_path, split):
    path = tmp_path / "d.h5"
    td.save_dataset(td.TextureDataset({"train": split, "val": split}, TEXTURE_CLASSES, (240, 320), {}), path)
    _tamper(path, lambda f: f["train"]["label"].__setitem__(0, 6))
    assert len(td.load_dataset(path, splits=["val"])["val"]) == len(split)
    _tamper(path, lambda f: f.attrs.__setitem__("format", "aerotact.texture-dataset/1"))
    with pytest.raises(ValueError, match="format 'aerotact.texture-dataset/1'.*reads 'aerotact.texture-dataset/3'"):
        td.load_dataset(path, splits=["val"])
