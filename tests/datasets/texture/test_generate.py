"""Simulated splits: labelling rule, metadata, seeds and disjoint streams; config validation."""

import numpy as np
import pytest
from pydantic import ValidationError

from aerotact.configbase import ConfigError, with_fields
from aerotact.datasets import texture as td


def test_split_labels_metadata_and_rule(split):
    assert len(split) == 4 * 7 and split.counts().tolist() == [4] * 7
    m = split.meta
    tex = split.labels > 0
    assert np.all(m["normal_force_n"][~tex] < td.NONE_FORCE_N)
    assert np.all((m["normal_force_n"][tex] >= 1.0) & (m["normal_force_n"][tex] <= 10.0))
    assert m["kind"].dtype == np.int8
    assert set(m["kind"][~tex]) <= {td.FrameKind.FREE, td.FrameKind.NEAR, td.FrameKind.RELEASED}
    assert np.all(m["kind"][tex] == td.FrameKind.PRESS)
    f = split.frame(0)
    assert f.shape == (240, 320, 3) and f.dtype == np.uint8
    assert split.seed == [5, 0]


def test_seeded_and_disjoint(split, small_config):
    again = td.generate_split(4, seed=5, split="train", config=small_config)
    assert all(np.array_equal(a, b) for a, b in zip(split.images, again.images))
    test = td.generate_split(4, seed=5, split="test", config=small_config)
    assert test.seed == [5, 2]
    assert not np.allclose(test.meta["normal_force_n"], split.meta["normal_force_n"])
    assert not any(np.array_equal(a, b) for a, b in zip(split.images, test.images))


def test_config_validation(small_config):
    with pytest.raises(ValueError, match="force_range_n"):
        td.TextureGenConfig(force_range_n=(0.1, 5.0))
    with pytest.raises(ValueError, match="encoding"):
        td.TextureGenConfig(encoding="bmp")
    for bad, field in ((dict(none_mix=(0.5, 0.5, 0.5)), "none_mix"), (dict(sensor_seeds=()), "sensor_seeds"),
                       (dict(n_panels=0), "n_panels"), (dict(jpeg_quality=30), "jpeg_quality"),
                       (dict(blur_probability=1.5), "blur_probability"), (dict(gain_range=(1.2, 0.9)), "gain_range"),
                       (dict(panels=2), "panels")):
        with pytest.raises(ValueError, match=field):
            td.TextureGenConfig(**bad)
    with pytest.raises(ValidationError):
        small_config.n_panels = 2
    assert with_fields(small_config, n_panels=2).n_panels == 2 and small_config.n_panels == 1
    with pytest.raises(ConfigError, match="TextureGenConfig.jpeg_quality"):
        with_fields(small_config, jpeg_quality=101)
    with pytest.raises(ValueError, match="per_class"):
        td.generate_split(0, 0)
    with pytest.raises(ValueError, match="split"):
        td.generate_split(1, 0, split="holdout")


def test_dataset_in_one_pool_gives_the_splits_frames(small_config):
    """generate_dataset runs the three splits' chunks in one pool (val and test first, in a
    piece per two workers): every split holds the frames generate_split gives it in place.
    Two workers in a process pool; and four on an in-process executor, where val and test
    come in two pieces each, train in two chunks, and the splits end in indenter presses."""
    from aerotact.configbase import with_fields
    from aerotact.executor import SerialExecutor

    def same(ds, cfg, sizes):
        for name, n in sizes.items():
            alone = td.generate_split(n, 3, name, cfg)
            got = ds[name]
            assert got.seed == alone.seed and np.array_equal(got.labels, alone.labels)
            assert [bytes(a) for a in got.images] == [bytes(a) for a in alone.images]
            assert [bytes(a) for a in got.references] == [bytes(a) for a in alone.references]
            assert all(np.array_equal(got.meta[k], alone.meta[k]) for k in alone.meta)

    same(td.generate_dataset(2, 3, 1, 2, config=small_config, workers=2), small_config,
         {"train": 2, "val": 1, "test": 2})
    # train in two chunks on the two workers: its tiles built once between them (rig.shared_tiles)
    same(td.generate_dataset(10, 3, 1, 1, config=small_config, workers=2), small_config,
         {"train": 10, "val": 1, "test": 1})
    cfg = with_fields(small_config, indenters=0.5)
    seen = []
    ds = td.generate_dataset(10, 3, 2, 2, config=cfg, executor=SerialExecutor(4), progress=seen.append)
    assert (ds["train"].labels == -1).sum() == 5 and (ds["val"].labels == -1).sum() == 1
    assert seen == [8, 7, 8, 7, 64, 11]  # val and test in two pieces each, then train's two chunks
    same(ds, cfg, {"train": 10, "val": 2, "test": 2})
    for bad, field in (({"val_per_class": 0}, "val_per_class"), ({"workers": 0}, "workers")):
        with pytest.raises(ValueError, match=field):
            td.generate_dataset(1, 0, **{"val_per_class": 1, **bad})


def test_shared_tiles_are_built_once_between_processes_and_equal_the_built_ones(tmp_path):
    from aerotact.datasets.texture.rig import shared_tiles

    built = []

    def build(key):
        built.append(key)
        return np.random.default_rng(list(key)).standard_normal((5, 7))

    keys = [(1, 0), (1, 1), (2, 0)]
    own = {k: build(k) for k in keys}
    built.clear()
    first = shared_tiles(keys, build, tmp_path)  # claims and saves every tile
    assert built == keys and sorted(p.name for p in tmp_path.glob("*.npy")) == [
        "tile_1_0.npy", "tile_1_1.npy", "tile_2_0.npy"]
    built.clear()
    second = shared_tiles(keys, build, tmp_path)  # another process on the same folder: loads them
    assert built == [] and list(second) == keys
    assert all(np.array_equal(first[k], own[k]) and np.array_equal(second[k], own[k]) for k in keys)
    # a folder this process cannot see, and a claim whose process never delivered: built here
    assert np.array_equal(shared_tiles(keys, build, tmp_path / "absent")[(2, 0)], own[(2, 0)])
    built.clear()
    (tmp_path / "late").mkdir()
    (tmp_path / "late" / "tile_1_0.claim").touch()
    got = shared_tiles(keys, build, tmp_path / "late", wait_s=0.05)
    assert built == [(1, 1), (2, 0), (1, 0)] and np.array_equal(got[(1, 0)], own[(1, 0)])
