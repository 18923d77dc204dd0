"""The main job end to end at toy sizes: every stage runs, the report, metrics and logs are
written and read back, and the CLI refuses a non-empty output folder."""

import json

import pytest
from typer.testing import CliRunner

from aerotact.app.demo import DemoProfile, run_demo
from aerotact.cli import app

TOY = DemoProfile("toy", force_train=150, force_test=50, texture_per_class=12, texture_preset="quick", seeds=1,
                  tour_passes=1, push_force_time_s=2.0, tour_force_time_s=2.0, texture_input_size="48x64")


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    root = tmp_path_factory.mktemp("demo")
    # the ideal plant: these tests check the demo's outputs, and the toy tour's tiny models reach all its
    # contacts there (the lab plant, the demo's default, is measured in docs/realism.md)
    metrics = run_demo(TOY, root / "out", cache_dir=root / "cache", layers=[{"realism": {"profile": "ideal"}}])
    return root, metrics


def test_metrics_schema_and_files(demo):
    root, m = demo
    out = root / "out"
    assert json.loads((out / "metrics.json").read_text())["profile"]["name"] == "toy"
    fe = m["force_estimation"]
    assert fe["n_train"] > 100 and fe["n_test"] > 30 and fe["rmse_n"] > 0
    ft = m["force_tracking"]
    assert ft["seeds"] == 1 and len(ft["per_seed"]) == 3
    for src in ("ft", "tactile", "fused"):
        assert {"force_rmse_n", "pos_rmse_mm", "aborted"} <= set(ft[src])
    tt = m["texture_tour"]
    assert tt["contacts_reached"] == 6 and len(tt["confusion_matrix"]) == 7
    assert {"accuracy_per_step", "accuracy_post_contact", "time_to_correct_s_median", "classes"} <= set(tt)
    assert {"python", "aerotact", "numpy", "git_commit"} <= set(m["versions"])
    assert m["timing"]["total_s"] > 0 and {"force_data", "texture_model", "flights", "report"} <= set(m["timing"])
    art = m["artifacts"]
    for p in (art["force_model"], art["texture_model"], art["texture_model_int8"], *art["datasets"].values()):
        assert (root / "cache" / "toy").exists() and __import__("pathlib").Path(p).is_file()
    # the tour flies the int8 network, evaluated beside the fp32 export on the same test frames
    assert art["tour_texture_model"] == art["texture_model_int8"] != art["texture_model"]
    tc = m["texture_classifier"]
    assert 0 <= tc["test_accuracy_int8"] <= 1 and tc["precision"] in ("fp32", "bf16")
    assert tc["input_size"] == [48, 64]  # the profile's, not the quick preset's 64 x 80
    for name in ("report.md", "report.html", "force_traces.png", "texture_tour.png", "texture_confusion.png",
                 "tactile_strip.png", "top_view.png", "force_estimation.png"):
        assert (out / name).stat().st_size > 1000, name
    md = (out / "report.md").read_text()
    assert "Table II" in md and "0.91" in md and "93.4%" in md
    assert "the int8 network" in md and "The tour flies `texture_int8.onnx`" in md
    assert "input 48x64" in md and "touching each of the six panels once" in md
    assert "data:image/png;base64," in (out / "report.html").read_text()


def test_every_flight_log_reads_back(demo):
    from aerotact.logs import read_log

    root, m = demo
    logs = m["artifacts"]["logs"]
    assert len(logs) == 4
    tour = read_log(next(p for p in logs if p.endswith("texture_tour.mcap")))
    assert not tour.truncated
    assert len(tour.vehicle.t) > 100 and len(tour.images.t) > 10 and len(tour.texture.t) > 100
    assert {"ft", "tactile", "fused", "truth"} <= set(tour.forces)
    assert "FORCE" in set(tour.mode.phase)


def test_cli_summary_names_both_networks_and_the_tours(demo, tmp_path, monkeypatch):
    """The CLI's closing lines (without --json), from the toy run's metrics."""
    _, m = demo
    monkeypatch.setattr("aerotact.app.demo.run_demo", lambda *a, **k: m)
    r = CliRunner().invoke(app, ["demo", "--out", str(tmp_path / "out")])
    assert r.exit_code == 0, r.output
    tc = m["texture_classifier"]
    assert (f"texture classifier: test {tc['test_accuracy']:.1%} fp32, {tc['test_accuracy_int8']:.1%} int8 "
            "(the tour flies texture_int8.onnx)") in r.output
    assert "texture tour: per-step" in r.output and "kNN force RMSE" in r.output


def test_cli_refuses_a_non_empty_out(tmp_path):
    (tmp_path / "x").write_text("keep me")
    r = CliRunner().invoke(app, ["demo", "--out", str(tmp_path)])
    assert r.exit_code == 2 and "not empty" in r.output and "--force" in r.output
    assert (tmp_path / "x").read_text() == "keep me"
    r = CliRunner().invoke(app, ["demo", "--profile", "huge"])
    assert r.exit_code == 2 and "quick" in r.output


def test_cli_checks_the_config_file_before_building_anything(tmp_path):
    cache = tmp_path / "cache"
    for text, msg in (("onboard:\n  force:\n    F_ref: 7\n", "onboard.force.F_ref: unknown field"),
                      ("onboard:\n  mission:\n    contacts_uv_m: [[0.0, 0.0]]\n", "plans its contacts")):
        (tmp_path / "c.yaml").write_text(text)
        r = CliRunner().invoke(app, ["demo", "--config", str(tmp_path / "c.yaml"), "--out", str(tmp_path / "out"),
                                     "--cache", str(cache)])
        assert r.exit_code == 2 and msg in r.output, r.output
    r = CliRunner().invoke(app, ["demo", "--config", str(tmp_path / "none.yaml"), "--cache", str(cache)])
    assert r.exit_code == 2 and "none.yaml" in r.output and "does not exist" in r.output
    assert not cache.exists() and not (tmp_path / "out").exists()


LAUNCH = """
import signal
import sys
signal.signal(signal.SIGINT, signal.default_int_handler)  # a shell's background job may ignore it
from aerotact.app import demo
from tests.app.test_demo import TOY
demo.PROFILES["toy"] = TOY
from aerotact.cli import main
sys.argv = ["aerotact", "demo", "--profile", "toy", "--out", sys.argv[1], "--cache", sys.argv[2]]
main()
"""


def test_ctrl_c_stops_cleanly_and_keeps_logs_readable(demo, tmp_path):
    """SIGINT to the demo's process group during the flights: exit 130 within seconds; every
    log written so far opens, and those of finished flights are intact (a flight cut short
    may end in a partial chunk, which reads back up to its last flush)."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    from aerotact.logs import read_log

    root, _ = demo
    out = tmp_path / "out"
    err = tmp_path / "err.txt"
    with open(err, "w") as f:
        p = subprocess.Popen([sys.executable, "-c", LAUNCH, str(out), str(root / "cache")], stderr=f,
                             stdout=subprocess.DEVNULL, start_new_session=True,
                             cwd=Path(__file__).resolve().parents[2])
        t0 = time.time()
        while "flights" not in err.read_text() and time.time() - t0 < 120:
            time.sleep(0.2)
        # the first flight logs exist (a fixed wait was too short on a loaded machine), then a
        # little longer so that some have data in them
        while not list((out / "logs").glob("*.mcap")) and time.time() - t0 < 180:
            time.sleep(0.2)
        time.sleep(2.0)
        os.killpg(p.pid, signal.SIGINT)
        rc = p.wait(60)
    assert rc == 130, err.read_text()[-2000:]
    assert "interrupted" in err.read_text()
    logs = sorted((out / "logs").glob("*.mcap"))
    assert logs
    n_read = 0
    for log in logs:
        d = read_log(log, strict=False)  # opens; a flight stopped as it began has no messages yet
        n_read += len(d.vehicle.t) > 0
        if len(d.mode.phase) and d.mode.phase[-1] == "DONE":
            assert not d.truncated, log  # a finished flight's log is intact
    assert n_read >= 1


def test_texture_tour_cli_bad_inputs(tmp_path):
    run = CliRunner().invoke
    r = run(app, ["experiment", "texture-tour", "--force-model", str(tmp_path / "no.force")])
    assert r.exit_code == 2 and "no.force" in r.output and "make demo" in r.output
    r = run(app, ["experiment", "texture-tour", "--passes", "0"])
    assert r.exit_code == 2 and "--passes" in r.output
    r = run(app, ["experiment", "texture-tour", "--force-source", "gps"])
    assert r.exit_code == 2 and "gps" in r.output
    r = run(app, ["fly", "texture_tour", "--force-model", str(tmp_path / "no.force")])
    assert r.exit_code == 2 and "not found" in r.output
    r = run(app, ["scenarios", "--json"])
    assert "texture_tour" in json.loads(r.stdout)["scenarios"]


def test_a_profile_with_an_impossible_input_size_fails_before_anything_is_built(tmp_path):
    from dataclasses import replace

    with pytest.raises(ValueError, match="texture_input_size.*multiple of 8"):
        run_demo(replace(TOY, texture_input_size="50x64"), tmp_path / "out", cache_dir=tmp_path / "cache")
    assert not (tmp_path / "cache").exists()
