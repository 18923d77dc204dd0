import csv

import cv2
import h5py
import numpy as np
import pytest
from pydantic import ValidationError

from aerotact.configbase import ConfigError, with_fields
from aerotact.datasets.force import (
    RigConfig,
    generate_dataset,
    generate_split,
    load_dataset,
    load_recording,
    save_dataset,
)
from aerotact.sensors.gelsight import GelContact, GelSightModel


@pytest.fixture(scope="module")
def small():
    return generate_dataset(n_train=40, n_test=15, seed=3)


def test_rig_samples_are_physical_and_tracked_accurately(small):
    tr = small.train
    assert tr.features.shape == (40, 78) and tr.forces.shape == (40, 3)
    assert np.all(tr.valid)
    assert np.all(tr.forces[:, 2] <= 0.05) and np.all(tr.forces[:, 2] >= -15.1)
    # shear within the friction cone (mu = 1), up to F/T noise and hysteresis
    assert np.all(np.hypot(tr.forces[:, 0], tr.forces[:, 1]) <= -tr.forces[:, 2] * 1.0 + 0.05)
    err = np.linalg.norm((tr.features - tr.true_disp).reshape(40, 39, 2), axis=2)
    assert np.median(err) <= 0.2
    assert small.reference_px.shape == (39, 2)


def test_splits_have_disjoint_seeds_and_are_deterministic(small):
    assert small.train.seed != small.test.seed
    again, _ = generate_split(15, small.test.seed)
    np.testing.assert_array_equal(again.features, small.test.features)
    assert not np.allclose(small.train.forces[:15], small.test.forces)


def test_both_splits_in_one_pool_are_the_presses_of_each_alone(small):
    """generate_dataset runs train and test chunks in one pool: the presses are those of each
    split built alone, in place."""
    pooled = generate_dataset(n_train=40, n_test=15, seed=3, workers=2)
    for name in ("train", "test"):
        a, b = getattr(small, name), getattr(pooled, name)
        assert a.seed == b.seed
        for k in ("features", "forces", "torque_nm", "texture_id", "valid", "true_disp"):
            assert np.array_equal(getattr(a, k), getattr(b, k)), (name, k)
    assert np.array_equal(small.reference_px, pooled.reference_px)
    alone, ref = generate_split(40, small.train.seed)  # train built on its own
    assert np.array_equal(alone.features, pooled.train.features) and np.array_equal(alone.forces, pooled.train.forces)
    assert np.array_equal(ref, pooled.reference_px)
    with pytest.raises(ValueError, match="n_test"):
        generate_dataset(n_train=5, n_test=0)


def test_hdf5_round_trip_and_version_check(small, tmp_path):
    p = tmp_path / "f.h5"
    save_dataset(small, p)
    back = load_dataset(p)
    np.testing.assert_array_equal(back.train.features, small.train.features)
    np.testing.assert_array_equal(back.test.texture_id, small.test.texture_id)
    assert back.meta["train_seed"] == small.train.seed
    assert back.sensor_config["pixel_pitch_mm"] == pytest.approx(0.055)
    with h5py.File(p, "a") as f:
        f.attrs["format"] = "aerotact.force-dataset/1"
    with pytest.raises(ValueError, match="dataset format 'aerotact.force-dataset/1'.*reads 'aerotact.force-dataset/2'"):
        load_dataset(p)
    with pytest.raises(ValueError, match="does not exist"):
        load_dataset(tmp_path / "nope.h5")


@pytest.mark.parametrize("edit, where", [
    (lambda f: f["train"]["forces"].__setitem__((3, 2), -7.0), "the train split"),
    (lambda f: f["test"]["valid"].__setitem__(0, False), "the test split"),
    (lambda f: f["test"].attrs.__setitem__("seed", 123), "the test split"),
    (lambda f: f["reference_px"].__setitem__((0, 0), 1.0), "the file's header"),
    (lambda f: f.attrs.__setitem__("sensor_config", "{}"), "the file's header"),
    (lambda f: f["train"].attrs.__delitem__("sha256"), "the train split has no sha256"),
])
def test_tampered_dataset_fails_its_checksum(small, tmp_path, edit, where):
    p = tmp_path / "f.h5"
    save_dataset(small, p)
    with h5py.File(p, "a") as f:
        edit(f)
    with pytest.raises(ValueError, match=where) as e:
        load_dataset(p)
    assert str(p) in str(e.value)


def test_save_is_atomic(small, tmp_path, monkeypatch):
    from aerotact.datasets import storage

    p = tmp_path / "f.h5"
    save_dataset(small, p)
    good = p.read_bytes()

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(storage, "seal", boom)
    with pytest.raises(KeyboardInterrupt):
        save_dataset(small, p)
    with pytest.raises(KeyboardInterrupt):
        save_dataset(small, tmp_path / "new.h5")
    assert p.read_bytes() == good and sorted(tmp_path.iterdir()) == [p]


def _recording(tmp_path, video: bool):
    m = GelSightModel(seed=4)
    rng = np.random.default_rng(0)
    frames = [m.reference_frame(rng)]
    forces = [(0.0, 0.0, 0.0)]
    for k in range(1, 8):
        f = 1.5 * k
        img, _ = m.frame(GelContact(normal_force_n=f, shear_force_n=(0.2 * f, 0.0)), rng)
        frames.append(img)
        forces.append((0.2 * f, 0.0, -f))
    rows = [{"frame": (str(i) if video else f"f{i:03d}.png"), "t_s": i / 30, "fx_n": fx, "fy_n": fy,
             "fz_n": fz, "texture": "flat"} for i, (fx, fy, fz) in enumerate(forces)]
    if video:
        src = tmp_path / "rec.avi"
        vw = cv2.VideoWriter(str(src), cv2.VideoWriter_fourcc(*"MJPG"), 30, (320, 240))
        for im in frames:
            vw.write(im[..., ::-1])
        vw.release()
    else:
        src = tmp_path / "frames"
        src.mkdir()
        for i, im in enumerate(frames):
            cv2.imwrite(str(src / f"f{i:03d}.png"), im[..., ::-1])
    lab = tmp_path / "labels.csv"
    with open(lab, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return src, lab


@pytest.mark.parametrize("video", [False, True])
def test_real_recording_loader(tmp_path, video):
    src, lab = _recording(tmp_path, video)
    split, ref = load_recording(src, lab)
    assert len(split) == 7  # the first frame is the reference
    assert np.all(split.valid) and ref.shape == (39, 2)
    mean_dx = split.features[:, 0::2].mean(axis=1)
    assert np.all(np.diff(mean_dx) > 0)  # growing shear along +x moves the markers along +x
    np.testing.assert_allclose(split.forces[-1], [2.1, 0.0, -10.5], atol=1e-5)


def test_recording_errors(tmp_path):
    src, lab = _recording(tmp_path, False)
    bad = tmp_path / "bad.csv"
    bad.write_text("frame,t_s,fx_n\nf001.png,0,1\n")
    with pytest.raises(ValueError, match="must have the columns"):
        load_recording(src, bad)
    bad.write_text("frame,t_s,fx_n,fy_n,fz_n\nf001.png,0,1,nan,2\n")
    with pytest.raises(ValueError, match="NaN"):
        load_recording(src, bad)
    with pytest.raises(ValueError, match="neither a folder"):
        load_recording(tmp_path / "missing", lab)
    (tmp_path / "broken.avi").write_bytes(b"junk")
    with pytest.raises(ValueError, match="cannot open video|no readable frames"):
        load_recording(tmp_path / "broken.avi", lab)


def test_rig_config_validation():
    for bad, field in ((dict(max_force_n=0.0), "max_force_n"), (dict(max_shear_fraction=1.5), "max_shear_fraction"),
                       (dict(textures=("brick",)), "brick"), (dict(textures=()), "textures"),
                       (dict(ft_noise_n=-0.1), "ft_noise_n"), (dict(n_markers=0), "n_markers"),
                       (dict(max_force=5.0), "max_force")):
        with pytest.raises(ValueError, match=field):
            RigConfig(**bad)
    rig = RigConfig(textures=["wood_grain"])
    assert rig.textures == ("wood_grain",)
    with pytest.raises(ValidationError):
        rig.max_force_n = 5.0
    assert with_fields(rig, max_force_n=5.0).max_force_n == 5.0
    with pytest.raises(ConfigError, match="RigConfig.max_force_n"):
        with_fields(rig, max_force_n=-1.0)
