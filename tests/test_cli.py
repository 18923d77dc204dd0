"""Smoke runs of every CLI verb, through the installed console script's entry point."""

import json

import pytest
from typer.testing import CliRunner

from aerotact.cli import app

runner = CliRunner()


def _json(result):
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


@pytest.mark.parametrize("verb", ["vehicle", "scenarios", "fly", "scene", "render", "track", "dataset", "train", "eval", "experiment"])
def test_help(verb):
    r = runner.invoke(app, [verb, "--help"])
    assert r.exit_code == 0 and "Usage" in r.output


def test_vehicle_json():
    d = _json(runner.invoke(app, ["vehicle", "--json"]))
    for k in ("mass_kg", "inertia_kgm2", "allocation_matrix", "rank", "condition_number",
              "hover_thrust_n", "max_force_n", "max_moment_nm"):
        assert k in d
    assert d["rank"] == 6 and len(d["allocation_matrix"]) == 6 and len(d["hover_thrust_n"]) == 6
    assert len(d["inertia_kgm2"]) == 3 and len(d["max_force_n"]) == 3


def test_scenarios_json():
    d = _json(runner.invoke(app, ["scenarios", "--json"]))
    assert {"hover", "waypoints"} <= set(d["scenarios"])


def test_fly_json_and_outputs(tmp_path):
    out = tmp_path / "run"
    d = _json(runner.invoke(app, ["fly", "hover", "--duration", "3", "--seed", "1", "--json", "--out", str(out)]))
    assert set(d) >= {"scenario", "duration_s", "pos_rmse_m", "att_rmse_deg", "max_pos_err_m",
                      "real_time_factor", "saturated_fraction", "crashed"}
    assert d["scenario"] == "hover" and d["duration_s"] == 3.0 and d["crashed"] is False
    for f in ("timeseries.npz", "tracking.png", "metrics.json", "config.yaml"):
        assert (out / f).is_file()


def test_bad_inputs_exit_2_with_message(tmp_path):
    r = runner.invoke(app, ["fly", "nosuch"])
    assert r.exit_code == 2 and "unknown scenario 'nosuch'" in r.output
    r = runner.invoke(app, ["fly", "hover", "--duration", "-3"])
    assert r.exit_code == 2 and "--duration" in r.output
    bad = tmp_path / "bad.yaml"
    bad.write_text("vehicle:\n  airframe_mass_kg: -2\n")
    r = runner.invoke(app, ["vehicle", "--config", str(bad)])
    assert r.exit_code == 2 and "airframe_mass_kg" in r.output
    bad.write_text("control:\n  rate_hz: 350\n")
    r = runner.invoke(app, ["fly", "hover", "--config", str(bad)])
    assert r.exit_code == 2 and "350 Hz does not divide" in r.output


def test_scene_png(tmp_path):
    out = tmp_path / "scene.png"
    r = runner.invoke(app, ["scene", "--out", str(out)])
    if r.exit_code == 2 and "OpenGL" in r.output:
        pytest.skip("no OpenGL context on this machine (MUJOCO_GL=egl/osmesa unavailable)")
    assert r.exit_code == 0, r.output
    import matplotlib.image

    img = matplotlib.image.imread(out)
    assert img.shape[:2] == (640, 960) and img.std() > 0.05


def test_render_press_json_and_png(tmp_path):
    out = tmp_path / "press.png"
    d = _json(runner.invoke(app, ["render", "--texture", "wood_grain", "--force", "8", "--shear", "2,-1",
                                  "--torque", "0.01", "--out", str(out), "--repeat", "3", "--json"]))
    assert d["renderer"] == "fast" and d["frames"] == 3 and d["ms_per_frame_median"] > 0
    assert d["in_contact"] and d["max_marker_disp_px"] > 1.0
    import cv2

    assert cv2.imread(str(out)).shape == (240, 320, 3)


def test_render_sheet(tmp_path):
    out = tmp_path / "sheet.png"
    r = runner.invoke(app, ["render", "--sheet", "--out", str(out)])
    assert r.exit_code == 0, r.output
    import cv2

    assert cv2.imread(str(out)).shape == (7 * 240, 6 * 320, 3)


def test_render_bad_inputs():
    for args, msg in ((["--texture", "brick"], "unknown texture 'brick'"), (["--force", "-2"], "--force"),
                      (["--shear", "1"], "--shear"), (["--renderer", "povray"], "povray")):
        r = runner.invoke(app, ["render", *args])
        assert r.exit_code == 2 and msg in r.output, r.output


def test_force_dataset_train_eval_track(tmp_path):
    h5 = tmp_path / "f.h5"
    d = _json(runner.invoke(app, ["dataset", "force", "--train", "60", "--test", "20", "--seed", "2",
                                  "--out", str(h5), "--json"]))
    assert d["n_train"] == 60 and d["valid_fraction"] == 1.0
    model = tmp_path / "knn.force"
    d = _json(runner.invoke(app, ["train", "force", "--data", str(h5), "--model", "knn", "--out", str(model), "--json"]))
    assert d["n_train"] == 60
    d = _json(runner.invoke(app, ["eval", "force", "--model", str(model), "--data", str(h5), "--json"]))
    assert set(d) >= {"model", "n_train", "n_test", "rmse_n", "rmse_xyz_n", "mae_n", "ms_per_sample"}
    assert d["model"] == "knn" and d["n_test"] == 20 and d["rmse_n"] > 0 and len(d["rmse_xyz_n"]) == 3
    r = runner.invoke(app, ["eval", "force", "--data", str(h5)])
    assert r.exit_code == 2 and "--compare" in r.output
    r = runner.invoke(app, ["train", "force", "--data", str(h5), "--model", "svm", "--out", str(model)])
    assert r.exit_code == 2 and "unknown force estimator" in r.output


def test_track_folder_json_and_out(tmp_path):
    import cv2
    import numpy as np

    from aerotact.sensors.gelsight import GelContact, GelSightModel

    m = GelSightModel(seed=1)
    rng = np.random.default_rng(0)
    src = tmp_path / "frames"
    src.mkdir()
    cv2.imwrite(str(src / "000.png"), m.reference_frame(rng)[..., ::-1])
    for k in range(1, 5):
        img, _ = m.frame(GelContact(normal_force_n=2.0 * k, shear_force_n=(0.5 * k, 0)), rng)
        cv2.imwrite(str(src / f"{k:03d}.png"), img[..., ::-1])
    out = tmp_path / "vis"
    d = _json(runner.invoke(app, ["track", str(src), "--json", "--out", str(out)]))
    assert d["frames"] == 4 and d["markers_tracked"] == 39 and d["markers_detected"] >= 70
    assert [f["index"] for f in d["per_frame"]] == [0, 1, 2, 3]
    assert all(f["valid"] for f in d["per_frame"])
    assert d["per_frame"][-1]["mean_disp_px"] > d["per_frame"][0]["mean_disp_px"]
    assert (out / "track.avi").is_file() and (out / "track_00003.png").is_file()
    r = runner.invoke(app, ["track", str(tmp_path / "nope.avi")])
    assert r.exit_code == 2 and "neither a folder" in r.output


def test_fly_push_and_experiment_errors(tmp_path):
    r = runner.invoke(app, ["fly", "push", "--force-model", str(tmp_path / "none.force")])
    assert r.exit_code == 2 and "aerotact train force" in r.output
    r = runner.invoke(app, ["fly", "push", "--force-ref", "0"])
    assert r.exit_code == 2 and "--force-ref" in r.output
    r = runner.invoke(app, ["experiment", "force-tracking", "--seeds", "0"])
    assert r.exit_code == 2 and "--seeds" in r.output
    r = runner.invoke(app, ["fly", "push", "--tactile-noise", "bogus"])
    assert r.exit_code == 2 and "calibration, estimator, jitter" in r.output and "'bogus'" in r.output
    r = runner.invoke(app, ["experiment", "force-tracking", "--bias-state", "all"])
    assert r.exit_code == 2 and "none, ft, tactile, both" in r.output
    d = _json(runner.invoke(app, ["scenarios", "--json"]))
    assert "push" in d["scenarios"]
