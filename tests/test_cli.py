"""Smoke runs of every CLI verb, the flag -> configuration field contract, the config verb,
and the errors (exit status 2 naming the bad value; Ctrl-C: 130)."""

import json
import subprocess
import sys

import numpy as np
import pytest
import typer
import yaml
from typer.testing import CliRunner

from aerotact.cli import app
from aerotact.cli.common import FLAG_FIELDS
from aerotact.cli.experiment import PUSH_KEYS, TOUR_KEYS
from aerotact.config import Config, build_config, load_config

runner = CliRunner()


def _json(result):
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def _fails(args, *needles):
    r = runner.invoke(app, args)
    assert r.exit_code == 2, r.output
    for n in needles:
        assert n in r.output, r.output
    return r.output


def _yaml(tmp_path, text, name="c.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _verbs(cmd=None, path=()):
    """Every command path of the app: ("fly",), ("dataset",), ("dataset", "force"), ..."""
    for name, sub in getattr(cmd or typer.main.get_command(app), "commands", {}).items():
        yield (*path, name)
        yield from _verbs(sub, (*path, name))


@pytest.fixture(scope="module")
def force_data(tmp_path_factory):
    """A tiny force dataset and kNN model made with the CLI (``dataset force``, ``train force``)."""
    root = tmp_path_factory.mktemp("force")
    h5, model = root / "f.h5", root / "knn.force"
    d = _json(runner.invoke(app, ["dataset", "force", "--train", "60", "--test", "20", "--seed", "2",
                                  "--out", str(h5), "--json"]))
    assert d["n_train"] == 60 and d["valid_fraction"] == 1.0
    d = _json(runner.invoke(app, ["train", "force", "--data", str(h5), "--model", "knn", "--out", str(model),
                                  "--json"]))
    assert d["n_train"] == 60
    return h5, model


@pytest.mark.parametrize("verb", sorted(_verbs()))
def test_every_verb_has_help(verb):
    r = runner.invoke(app, [*verb, "--help"])
    assert r.exit_code == 0 and "Usage" in r.output


def test_verb_groups_and_fast_import():
    assert {("config",), ("fly",), ("experiment", "texture-tour"), ("dataset", "force-import"), ("replay",),
            ("demo",), ("bench",)} <= set(_verbs())
    # heavy imports stay inside the command functions: `aerotact --help` loads none of them
    code = ("import sys; from aerotact.cli import main; "
            "print(sorted(m for m in ('numpy', 'mujoco', 'torch', 'pydantic', 'aerotact.config') if m in sys.modules))")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert loaded.strip() == "[]"


def test_every_flag_is_a_field_of_the_config_tree():
    for flag, path in FLAG_FIELDS.items():
        node = Config()
        for part in path.split("."):
            assert part in type(node).model_fields, f"{flag}: {path} is not a configuration field"
            node = getattr(node, part)
    help_text = " ".join(runner.invoke(app, ["fly", "--help"]).output.split())
    for flag in ("--seed", "--duration", "--force-ref", "--bias-state", "--tactile-bias-n"):
        assert f"Sets {FLAG_FIELDS[flag]}." in help_text, flag


def test_vehicle_json():
    d = _json(runner.invoke(app, ["vehicle", "--json"]))
    for k in ("mass_kg", "inertia_kgm2", "allocation_matrix", "rank", "condition_number",
              "hover_thrust_n", "max_force_n", "max_moment_nm"):
        assert k in d
    assert d["rank"] == 6 and len(d["allocation_matrix"]) == 6 and len(d["hover_thrust_n"]) == 6
    assert len(d["inertia_kgm2"]) == 3 and len(d["max_force_n"]) == 3


def test_scenarios_come_from_the_registry():
    from aerotact.sim.scenarios import SCENARIOS

    d = _json(runner.invoke(app, ["scenarios", "--json"]))["scenarios"]
    assert set(d) == set(SCENARIOS) >= {"hover", "waypoints", "push", "texture_tour"}
    assert d["push"]["duration_s"] is None and d["push"]["contact"] and not d["hover"]["contact"]
    assert d["texture_tour"]["description"] == SCENARIOS["texture_tour"].description
    assert "texture_tour mission" in runner.invoke(app, ["scenarios"]).output


def test_config_dump_json_round_trips(tmp_path):
    d = _json(runner.invoke(app, ["config", "--dump", "--json"]))
    assert build_config(d) == Config()
    f = _yaml(tmp_path, "onboard:\n  force:\n    F_ref_n: 7.0\nsim:\n  seed: 5\n")
    d = _json(runner.invoke(app, ["config", "--dump", "--json", "--config", str(f)]))
    assert d["onboard"]["force"]["F_ref_n"] == 7.0 and d["sim"]["seed"] == 5
    assert build_config(d) == load_config(f)


def test_config_dump_yaml_shows_the_file_and_is_a_config_file(tmp_path):
    f = _yaml(tmp_path, "onboard:\n  force:\n    F_ref_n: 7.0\n")
    r = runner.invoke(app, ["config", "--dump", "--config", str(f)])
    assert r.exit_code == 0, r.output
    assert "    F_ref_n: 7.0  # Reference push force" in r.stdout
    assert build_config(yaml.safe_load(r.stdout)) == load_config(f)
    assert runner.invoke(app, ["config"]).stdout == runner.invoke(app, ["config", "--dump"]).stdout
    d = _json(runner.invoke(app, ["config", "--json", "--scenario", "texture_tour"]))
    assert len(d["onboard"]["mission"]["contacts_uv_m"]) == 12  # the tour plans 2 contacts on each panel
    _fails(["config", "--scenario", "nosuch"], "unknown scenario 'nosuch'")


def test_config_file_errors_exit_2_naming_the_field(tmp_path):
    bad = _yaml(tmp_path, "onboard:\n  force:\n    F_ref: 7.0\n")
    for verb in (["fly", "hover"], ["config"], ["vehicle"], ["experiment", "force-tracking"],
                 ["experiment", "texture-tour"], ["scene"]):
        _fails([*verb, "--config", str(bad)], "onboard.force.F_ref: unknown field")
    _fails(["fly", "push", "--config", str(_yaml(tmp_path, "control:\n  rate_hz: 300\n"))], "control: unknown field")
    _fails(["config", "--config", str(tmp_path / "nope.yaml")], "nope.yaml", "does not exist")
    _fails(["fly", "hover", "--config", str(_yaml(tmp_path, "sim: [1, 2\n"))], "not valid YAML")
    _fails(["vehicle", "--config", str(_yaml(tmp_path, "- 1\n- 2\n"))], "must hold a mapping")
    _fails(["vehicle", "--config", str(_yaml(tmp_path, "vehicle:\n  airframe_mass_kg: -2\n"))], "airframe_mass_kg")
    _fails(["fly", "hover", "--duration", "1", "--config", str(_yaml(tmp_path, "onboard:\n  rate_hz: 350\n"))],
           "350 Hz does not divide")
    # a bad value from the file names its field, not a flag that was not given
    out = _fails(["fly", "push", "--config", str(_yaml(tmp_path, "onboard:\n  force:\n    F_ref_n: 0\n"))],
                 "onboard.force.F_ref_n:")
    assert "--force-ref" not in out


def test_bad_flag_values_exit_2_naming_the_flag():
    _fails(["fly", "nosuch"], "unknown scenario 'nosuch'", "hover")
    _fails(["fly", "hover", "--duration", "-3"], "sim.duration_s (--duration)")
    _fails(["fly", "push", "--force-ref", "0"], "onboard.force.F_ref_n (--force-ref)", "greater than 0")
    _fails(["fly", "push", "--force-ref", "30"], "F_ref_n=30.0 (--force-ref)", "onboard.force.u_max_n")
    _fails(["fly", "push", "--force-source", "gps"], "onboard.force_source (--force-source)", "'gps'", "'fused'")
    _fails(["fly", "push", "--tactile-noise", "bogus"], "(--tactile-noise)", "'calibration', 'estimator' or 'jitter'",
           "'bogus'")
    _fails(["experiment", "force-tracking", "--bias-state", "all"], "onboard.fusion.bias_states (--bias-state)",
           "'none', 'ft', 'tactile' or 'both'")
    _fails(["experiment", "force-tracking", "--seeds", "0"], "--seeds")
    _fails(["experiment", "force-tracking", "--wall-tilt-deg", "60"], "world.wall.tilt_deg (--wall-tilt-deg)")
    _fails(["fly", "push", "--wind-mps", "-1"], "disturbances.wind_mps (--wind-mps)")
    _fails(["fly", "hover", "--live", "--live-port", "70000"], "--live-port 70000")


def test_fly_hover_flags_over_the_file_and_outputs(tmp_path):
    from aerotact.logs import read_log

    f = _yaml(tmp_path, "sim:\n  duration_s: 9.0\n  seed: 4\n")
    out = tmp_path / "run"
    d = _json(runner.invoke(app, ["fly", "hover", "--config", str(f), "--duration", "2", "--json", "--out", str(out)]))
    assert set(d) >= {"scenario", "duration_s", "pos_rmse_m", "att_rmse_deg", "max_pos_err_m",
                      "real_time_factor", "saturated_fraction", "crashed"}
    assert d["scenario"] == "hover" and d["duration_s"] == 2.0 and d["crashed"] is False  # the flag wins
    for name in ("timeseries.npz", "tracking.png", "metrics.json", "config.yaml", "flight.mcap"):
        assert (out / name).is_file(), name
    cfg = load_config(out / "config.yaml")
    assert cfg.sim.duration_s == 2.0 and cfg.sim.seed == 4  # the file's seed, the flag's duration
    assert json.loads((out / "metrics.json").read_text())["duration_s"] == 2.0
    assert len(read_log(out / "flight.mcap").vehicle.t) > 100
    assert len(np.load(out / "timeseries.npz")["t"]) == 200
    r = runner.invoke(app, ["fly", "hover", "--duration", "1"])
    assert r.exit_code == 0 and r.output.startswith("flying 'hover'") and "hover: 1.0 s" in r.output
    _fails(["fly", "hover", "--duration", "1", "--out", str(out / "metrics.json")], "is not a folder")


def test_fly_push_with_the_reference_from_a_config_file(tmp_path, force_data):
    _, model = force_data
    f = _yaml(tmp_path, "onboard:\n  force:\n    F_ref_n: 7.0\n  mission:\n    force_time_s: 2.0\n    hover_s: 0.5\n")
    out = tmp_path / "push"
    d = _json(runner.invoke(app, ["fly", "push", "--config", str(f), "--force-model", str(model), "--force-source",
                                  "ft", "--json", "--out", str(out)]))
    assert tuple(d) == PUSH_KEYS and d["force_source"] == "ft" and not d["aborted"]
    assert d["contact_time_s"] == pytest.approx(2.0, abs=0.1)
    cfg = load_config(out / "config.yaml")
    assert cfg.onboard.force.F_ref_n == 7.0 and cfg.onboard.tactile.force_model == str(model)
    assert cfg.onboard.force.u_max_n == Config().onboard.force.u_max_n  # a flag sets its field, nothing more
    m = json.loads((out / "metrics.json").read_text())
    assert m["force_source"] == "ft" and m["mission"]["phase"] == "DONE"
    ts = np.load(out / "timeseries.npz")
    t1 = m["mission"]["t_force_end"]
    late = (ts["t"] > t1 - 1.0) & (ts["t"] < t1)  # the last second of force control
    assert np.mean(ts["push_true"][late]) == pytest.approx(7.0, abs=0.5)
    for name in ("force.png", "flight.mcap"):
        assert (out / name).stat().st_size > 1000, name


def test_experiment_force_tracking_one_seed(tmp_path, force_data):
    _, model = force_data
    f = _yaml(tmp_path, "onboard:\n  mission:\n    force_time_s: 1.0\n    hover_s: 0.5\n    standoff_m: 0.1\n")
    out = tmp_path / "ft"
    d = _json(runner.invoke(app, ["experiment", "force-tracking", "--seeds", "1", "--config", str(f), "--force-ref",
                                  "6", "--force-model", str(model), "--out", str(out), "--json"]))
    assert d["seeds"] == 1 and [r["force_source"] for r in d["per_seed"]] == ["ft", "tactile", "fused"]
    assert set(d["fused"]) >= {"force_rmse_n", "force_rmse_n_std", "pos_rmse_mm", "aborted"}
    assert load_config(out / "config.yaml").onboard.force.F_ref_n == 6.0
    assert {p.name for p in (out / "logs").iterdir()} == {f"push_{s}_seed0.mcap" for s in ("ft", "tactile", "fused")}
    for name in ("table.md", "force_traces.png", "results.json"):
        assert (out / name).is_file(), name


def test_fly_texture_tour_on_a_one_panel_wall(tmp_path, force_data):
    _, force_model = force_data
    data, tex = tmp_path / "t.h5", tmp_path / "tex.pt"
    _json(runner.invoke(app, ["dataset", "texture", "--per-class", "3", "--val-per-class", "2", "--test-per-class",
                              "2", "--sensor-seeds", "0", "--panels", "1", "--out", str(data), "--json"]))
    _json(runner.invoke(app, ["train", "texture", "--data", str(data), "--preset", "quick", "--epochs", "1",
                              "--out", str(tex), "--json"]))
    f = _yaml(tmp_path, "world:\n  wall:\n    panels: [{texture: wood_grain, center_m: [0.0, 0.0]}]\n"
                        "onboard:\n  mission:\n    force_time_s: 1.5\n")
    out = tmp_path / "tour"
    d = _json(runner.invoke(app, ["fly", "texture_tour", "--config", str(f), "--force-model", str(force_model),
                                  "--texture-model", str(tex.with_suffix(".onnx")), "--texture-batch", "3",
                                  "--out", str(out), "--json"]))
    assert set(d) == set(TOUR_KEYS) and d["contacts_reached"] == 2 and not d["aborted"]  # 2 passes of 1 panel
    assert len(d["confusion_matrix"]) == len(d["classes"]) == 7
    for name in ("timeseries.npz", "metrics.json", "config.yaml", "flight.mcap", "texture_tour.png",
                 "texture_confusion.png", "tour.json"):
        assert (out / name).is_file(), name
    saved = load_config(out / "config.yaml")
    assert len(saved.onboard.mission.contacts_uv_m) == 2 and saved.onboard.texture.batch == 3
    _fails(["fly", "texture_tour", "--texture-batch", "0"], "onboard.texture.batch (--texture-batch)")
    _fails(["fly", "texture_tour", "--config", str(_yaml(tmp_path, "onboard:\n  mission:\n    contacts_uv_m: "
                                                                   "[[0.0, 0.0]]\n", "own.yaml"))],
           "plans its contacts")


def test_fly_contact_missions_need_their_models(tmp_path):
    out = tmp_path / "o"
    _fails(["fly", "push", "--force-model", str(tmp_path / "none.force"), "--out", str(out)],
           "none.force", "not found", "aerotact train force")
    assert not (out / "flight.mcap").exists()  # the model loads before the log opens
    _fails(["fly", "texture_tour", "--force-model", str(tmp_path / "none.force")], "none.force", "not found")


def test_ctrl_c_exits_130_with_the_log_note(monkeypatch):
    from aerotact.sim import scheduler

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(scheduler, "fly", interrupted)
    r = runner.invoke(app, ["fly", "hover", "--duration", "1"])
    assert r.exit_code == 130 and "interrupted; the flight log is closed and readable" in r.output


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
    d = _json(runner.invoke(app, ["render", "--texture", "wood_grain", "--force-n", "8", "--shear", "2,-1",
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
    for args, msg in ((["--texture", "brick"], "unknown texture 'brick'"), (["--force-n", "-2"], "--force-n"),
                      (["--shear", "1"], "--shear"), (["--renderer", "povray"], "povray")):
        r = runner.invoke(app, ["render", *args])
        assert r.exit_code == 2 and msg in r.output, r.output


def test_force_eval(force_data):
    h5, model = force_data
    d = _json(runner.invoke(app, ["eval", "force", "--model", str(model), "--data", str(h5), "--json"]))
    assert set(d) >= {"model", "n_train", "n_test", "rmse_n", "rmse_xyz_n", "mae_n", "ms_per_sample"}
    assert d["model"] == "knn" and d["n_test"] == 20 and d["rmse_n"] > 0 and len(d["rmse_xyz_n"]) == 3
    _fails(["eval", "force", "--data", str(h5)], "--compare")
    _fails(["train", "force", "--data", str(h5), "--model", "svm", "--out", str(model)], "unknown force estimator")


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


def test_a_python_warning_is_one_line_on_stderr():
    import io

    from aerotact.cli.common import show_warning

    buf = io.StringIO()
    show_warning(UserWarning("the plain graph\n  is kept"), UserWarning, "export.py", 136, file=buf)
    assert buf.getvalue() == "warning: the plain graph | is kept\n"
    buf = io.StringIO()
    show_warning(RuntimeWarning("overflow"), RuntimeWarning, "x.py", 1, file=buf)
    assert buf.getvalue() == "warning (RuntimeWarning): overflow\n"
    # the console script's root command installs it: a warning after it reads so, without the source
    code = ("import warnings\nfrom aerotact.cli import app\ntry:\n    app(['--version'])\nexcept SystemExit:\n    pass\n"
            "warnings.warn('a\\nb')\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stderr == "warning: a | b\n", r.stderr
