"""``aerotact replay``: JSON schema on a synthetic log, the PNG, and bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from aerotact.cli import app

from .conftest import FRAMES

runner = CliRunner()


def _json(r):
    assert r.exit_code == 0, r.output
    return json.loads(r.stdout)


def test_replay_json_schema(synthetic_log, tmp_path):
    out = tmp_path / "replot"
    d = _json(runner.invoke(app, ["replay", str(synthetic_log), "--out", str(out), "--json"]))
    assert set(d) >= {"path", "duration_s", "t_start_s", "t_end_s", "messages", "truncated", "topics", "phases",
                      "force_phase_s", "force_rmse_vs_truth", "aborted", "texture_labels", "images", "events",
                      "metadata", "plot"}
    assert d["duration_s"] == pytest.approx(2.99) and d["truncated"] is False
    assert d["topics"]["/vehicle/pose"]["count"] == 300 and d["topics"]["/vehicle/pose"]["rate_hz"] == pytest.approx(100)
    assert d["topics"]["/gelsight/image"]["count"] == 30
    assert [p["phase"] for p in d["phases"]] == ["APPROACH", "FORCE", "RETREAT"]
    assert d["force_phase_s"] == [[pytest.approx(1.0), pytest.approx(2.5)]]
    rm = d["force_rmse_vs_truth"]
    assert rm["ft"]["rmse_n"] == pytest.approx(0.25) and rm["tactile"]["bias_n"] == pytest.approx(-0.1)
    assert rm["fused"]["rmse_n"] == pytest.approx(0.05) and rm["ft"]["n"] == 151
    assert d["texture_labels"] == ["wood_grain", "marble_mosaic"]
    assert d["metadata"]["config"]["seed"] == "7"
    assert d["plot"] == str(out / "flight_replay.png") and (out / "flight_replay.png").stat().st_size > 10_000


def test_replay_text_and_default_plot_beside_the_log(synthetic_log, tmp_path):
    import shutil

    log = tmp_path / "f.mcap"
    shutil.copy(synthetic_log, log)
    r = runner.invoke(app, ["replay", str(log)])
    assert r.exit_code == 0, r.output
    assert "phases: APPROACH @ 0.00 s, FORCE @ 1.00 s, RETREAT @ 2.50 s" in r.output
    assert "push RMSE vs truth during FORCE" in r.output and "/texture/belief" in r.output
    assert (tmp_path / "f_replay.png").is_file()


def test_replay_bad_input(tmp_path):
    import foxglove

    missing = tmp_path / "nope.mcap"
    r = runner.invoke(app, ["replay", str(missing)])
    assert r.exit_code == 2 and "does not exist" in r.output and "nope.mcap" in r.output
    txt = tmp_path / "notes.mcap"
    txt.write_text("hello")
    r = runner.invoke(app, ["replay", str(txt)])
    assert r.exit_code == 2 and "is not an MCAP file" in r.output and "notes.mcap" in r.output
    other = tmp_path / "other.mcap"
    ctx = foxglove.Context()
    w = foxglove.open_mcap(other, context=ctx)
    foxglove.Channel("/camera/info", context=ctx).log({"a": 1}, log_time=0)
    w.close()
    r = runner.invoke(app, ["replay", str(other), "--no-plot"])
    assert r.exit_code == 2 and "not an aerotact flight log" in r.output and "other.mcap" in r.output
    assert "/camera/info" in r.output
    r = runner.invoke(app, ["replay", str(other), "--out", str(txt)])
    assert r.exit_code == 2 and "is a file" in r.output


def test_replay_of_an_interrupted_log(tmp_path):
    from aerotact.logs import FlightLog

    p = tmp_path / "cut.mcap"
    with pytest.raises(RuntimeError):
        with FlightLog(p, frames=FRAMES) as log:
            for k in range(40):
                log.vehicle(k * 0.01, [0.0, 0.0, 1.0], np.eye(3))
                log.mode(k * 0.01, "FORCE" if k > 20 else "APPROACH", float(k > 20), k > 20)
                log.forces(k * 0.01, truth=5.0, ft=5.5)
            raise RuntimeError("controller fault")
    d = _json(runner.invoke(app, ["replay", str(p), "--json", "--no-plot"]))
    assert d["topics"]["/vehicle/pose"]["count"] == 40 and d["plot"] is None
    assert d["force_rmse_vs_truth"]["ft"]["rmse_n"] == pytest.approx(0.5)
