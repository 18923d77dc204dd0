"""Sweeps end to end: short hover flights through the CLI on the local pool and on Ray, rows
in Parquet, a rerun that skips them, a failed flight recorded, Ctrl-C keeping finished rows,
and a tiny push sweep with its paired comparison."""

from __future__ import annotations

import json
import math

import pytest
import yaml
from typer.testing import CliRunner

from aerotact.cli import app
from aerotact.executor import SerialExecutor
from aerotact.sweep import load_spec, prepare, read_rows, run_sweep
from aerotact.sweep.run import BASE_COLUMNS, fly_task

HOVER = {"flight": "hover", "seeds": 2, "grid": {"disturbances.wind_mps": [0.0, 1.5]},
         "set": {"sim.duration_s": 3.0}, "metrics": ["pos_rmse_m", "att_rmse_deg", "crashed"]}


def write(tmp_path, data, name="spec.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return p


def sweep(*args):
    r = CliRunner().invoke(app, ["sweep", *map(str, args), "--json"])
    assert r.exit_code == 0, r.output
    return json.loads(r.stdout.strip().splitlines()[-1])


def fail_seed_1(task, shared):
    if task["config"].sim.seed == 1:
        raise RuntimeError("the flight computer caught fire")
    return fly_task(task, shared)


def interrupt_second(task, shared):
    if task["config"].disturbances.wind_mps > 0:
        raise KeyboardInterrupt
    return fly_task(task, shared)


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sweep")
    spec = write(tmp, HOVER)
    return tmp, spec, sweep(spec, "--out", tmp / "out", "--backend", "local", "--workers", "2")


def test_local_sweep_writes_rows_summary_and_figures(local_run):
    tmp, _, res = local_run
    assert {k: res[k] for k in ("flights", "done", "skipped", "failed")} == {"flights": 4, "done": 4, "skipped": 0,
                                                                            "failed": 0}
    rows = read_rows(tmp / "out" / "results.parquet")
    assert len(rows) == 4 and {r["status"] for r in rows} == {"done"}
    assert set(BASE_COLUMNS) | {"disturbances.wind_mps", "pos_rmse_m", "att_rmse_deg", "crashed"} == set(rows[0])
    assert sorted((r["disturbances.wind_mps"], r["seed"]) for r in rows) == [(0.0, 0), (0.0, 1), (1.5, 0), (1.5, 1)]
    assert len({r["config_hash"] for r in rows}) == 4
    assert all(0 < r["pos_rmse_m"] < 0.05 and r["crashed"] is False for r in rows)
    # wind pushes the vehicle about: the paired difference per seed is positive
    by = {(r["disturbances.wind_mps"], r["seed"]): r["pos_rmse_m"] for r in rows}
    assert all(by[(1.5, s)] > by[(0.0, s)] for s in (0, 1))
    text = (tmp / "out" / "summary.md").read_text()
    assert "## Paired: disturbances.wind_mps" in text and "1.5 - 0.0 | 2 |" in text
    assert res["figures"] and (tmp / "out" / "fig_disturbances_wind_mps.png").stat().st_size > 10_000
    assert (tmp / "out" / "spec.yaml").is_file()


def test_a_rerun_skips_every_finished_row_and_flies_only_new_ones(local_run):
    tmp, spec, _ = local_run
    again = sweep(spec, "--out", tmp / "out", "--backend", "local", "--workers", "1")
    assert (again["done"], again["skipped"], again["failed"]) == (0, 4, 0)
    more = write(tmp, {**HOVER, "seeds": 3}, "more.yaml")
    res = sweep(more, "--out", tmp / "out", "--backend", "local", "--workers", "1", "--logs")
    assert (res["flights"], res["done"], res["skipped"]) == (6, 2, 4)
    rows = read_rows(tmp / "out" / "results.parquet")
    assert len(rows) == 6
    logs = sorted(r["log"] for r in rows if r["log"])  # --logs: the two new flights' MCAP logs
    assert [p.rsplit("/", 1)[-1] for p in logs] == ["c000-d000-s0002.mcap", "c001-d000-s0002.mcap"]
    from aerotact.logs.reader import read_log

    assert read_log(logs[0]).metadata["flight"]["config_hash"] in {r["config_hash"] for r in rows}


# Ray starts its processes by fork + exec; JAX (imported by an earlier test of the same pytest
# worker, where there was one) warns at every fork of a process with its threads, an exec'd
# child runs none of them
@pytest.mark.filterwarnings("ignore:os.fork\\(\\) was called:RuntimeWarning")
def test_ray_backend_gives_the_same_rows_and_records_failures(local_run, tmp_path):
    """A local Ray runtime of one worker (starts in about 5 s here) flies the same flights to
    the same values; a flight that raises is a failed row with its error (after no retry: the
    error is not transient)."""
    pytest.importorskip("ray")
    from aerotact.executor import make_executor

    tmp, spec, _ = local_run
    p = prepare(load_spec(spec), tmp_path / "ray")
    with make_executor("ray", 1) as ex:
        res = run_sweep(p, ex, fly_fn=fail_seed_1)
    assert (res["done"], res["failed"]) == (2, 2)
    local = {r["config_hash"]: r["pos_rmse_m"] for r in read_rows(tmp / "out" / "results.parquet")}
    rows = read_rows(tmp_path / "ray" / "results.parquet")
    done = {r["config_hash"]: r["pos_rmse_m"] for r in rows if r["status"] == "done"}
    assert len(done) == 2 and done.items() <= local.items()
    assert {r["error"] for r in rows if r["status"] == "failed"} == {"RuntimeError: the flight computer caught fire"}


def test_a_failed_flight_is_a_row_and_is_flown_again(tmp_path):
    spec = load_spec(write(tmp_path, HOVER))
    p = prepare(spec, tmp_path / "out")
    res = run_sweep(p, SerialExecutor(), fly_fn=fail_seed_1)
    assert (res["done"], res["failed"]) == (2, 2)
    rows = read_rows(tmp_path / "out" / "results.parquet")
    bad = [r for r in rows if r["status"] == "failed"]
    assert len(bad) == 2 and all(r["seed"] == 1 for r in bad)
    assert all(r["error"] == "RuntimeError: the flight computer caught fire" and r["pos_rmse_m"] is None for r in bad)
    again = run_sweep(prepare(spec, tmp_path / "out"), SerialExecutor())
    assert (again["done"], again["skipped"], again["failed"]) == (2, 2, 0)
    rows = read_rows(tmp_path / "out" / "results.parquet")
    assert len(rows) == 4 and {r["status"] for r in rows} == {"done"}


def test_ctrl_c_keeps_the_finished_rows(tmp_path):
    spec = load_spec(write(tmp_path, HOVER))
    p = prepare(spec, tmp_path / "out")
    with pytest.raises(KeyboardInterrupt):
        run_sweep(p, SerialExecutor(), fly_fn=interrupt_second)
    rows = read_rows(tmp_path / "out" / "results.parquet")
    assert [(r["disturbances.wind_mps"], r["status"]) for r in rows] == [(0.0, "done"), (0.0, "done")]


def test_a_tiny_push_sweep_pairs_the_sources(tmp_path):
    """Two push flights (2 s of force control) on the same seed, F/T against fused."""
    from aerotact.datasets.force import generate_dataset, load_dataset, save_dataset
    from aerotact.perception.evaluate import train_force_model

    save_dataset(generate_dataset(60, 15, seed=3), tmp_path / "f.h5")
    train_force_model(load_dataset(tmp_path / "f.h5"), "knn", tmp_path / "knn.force", "f.h5")
    spec = write(tmp_path, {"flight": "push", "seeds": [4], "grid": {"onboard.force_source": ["ft", "fused"]},
                            "set": {"onboard.mission.force_time_s": 2.0},
                            "models": {"force": str(tmp_path / "knn.force")}})
    res = sweep(spec, "--out", tmp_path / "out", "--backend", "local", "--workers", "1")
    assert (res["done"], res["failed"]) == (2, 0)
    rows = read_rows(tmp_path / "out" / "results.parquet")
    from aerotact.sweep.spec import flight_metrics_keys

    assert set(flight_metrics_keys("push")) <= set(rows[0])
    assert [r["onboard.force_source"] for r in rows] == ["ft", "fused"]
    assert all(math.isfinite(r["force_rmse_n"]) and r["force_rmse_n"] < 2.0 and not r["aborted"] for r in rows)
    assert "| force_rmse_n | fused - ft | 1 |" in (tmp_path / "out" / "summary.md").read_text()


def test_a_texture_model_is_read_and_checked_once(tmp_path):
    """The sweep loads a texture model as the stack does (it imported the loader from a module
    that has none, so every texture-tour sweep failed)."""
    import hashlib

    from aerotact.perception.texture import TextureClassifier, build_resnet18
    from aerotact.sweep.run import _read_models

    p = tmp_path / "tex.pt"
    TextureClassifier(build_resnet18(), input_size=(32, 40)).save(p)
    shared, sums = _read_models({"texture": str(p)})
    assert sums["texture"] == hashlib.sha256(p.read_bytes()).hexdigest() == shared["texture"]["sha256"]
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a model")
    with pytest.raises(Exception, match="bad.pt"):
        _read_models({"texture": str(bad)})
