"""Smoke runs of every CLI verb, through the installed console script's entry point."""

import json

import pytest
from typer.testing import CliRunner

from aerotact.cli import app

runner = CliRunner()


def _json(result):
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


@pytest.mark.parametrize("verb", ["vehicle", "scenarios", "fly", "scene", "render"])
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
