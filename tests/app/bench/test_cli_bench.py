"""``aerotact bench``: the JSON schema on a small group, group selection, input errors."""

import json
import sys

from typer.testing import CliRunner

from aerotact.app.bench import GROUPS, run_bench
from aerotact.cli import app

runner = CliRunner()


def _check_stage(s):
    assert set(s) - {"cpu_median_ms"} == {"median_ms", "p90_ms", "n"}
    assert 0 < s["median_ms"] <= s["p90_ms"] and s["n"] >= 2
    if "cpu_median_ms" in s:  # the thread's CPU time (stages timed by time_call): not above its wall time
        assert 0 <= s["cpu_median_ms"] <= 1.5 * s["p90_ms"]


def test_bench_allocation_json_schema(tmp_path):
    out = tmp_path / "bench.json"
    r = runner.invoke(app, ["bench", "--only", "allocation", "--repeat", "2", "--json", "--out", str(out)])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert {"machine", "stages", "flights", "throughput", "comparisons", "budgets"} <= set(d)
    assert d["groups"] == ["allocation"] and d["repeat"] == 2
    assert {"python", "cpus", "numpy", "git_commit"} <= set(d["machine"])
    # the interpreter that ran it, and its build's kind (timings compare on the same kind)
    assert d["machine"]["python_executable"] == sys.executable
    assert d["machine"]["python_shared_libpython"] in (True, False, None)
    assert set(d["stages"]) == {"allocation_exact", "allocation_saturated"}
    for s in d["stages"].values():
        _check_stage(s)
    assert d["flights"] == {} and d["throughput"] == {}
    assert json.loads(out.read_text())["stages"].keys() == d["stages"].keys()


def test_bench_several_groups_comma_or_repeated_flag():
    r = runner.invoke(app, ["bench", "--only", "kf,controller", "--only", "physics", "--repeat", "2", "--json",
                            "--no-pin"])
    d = json.loads(r.stdout)
    assert d["groups"] == ["kf", "controller", "physics"]
    assert {"kf_fusion_ft_update", "kf_fusion_tactile_update", "kf_predict_update_n3", "controller_step",
            "controller_hybrid_chain", "physics_step", "ft_read"} <= set(d["stages"])
    for s in d["stages"].values():
        _check_stage(s)


def test_bench_table_without_json():
    r = runner.invoke(app, ["bench", "--only", "allocation", "--repeat", "2"])
    assert r.exit_code == 0, r.output
    assert "allocation_exact" in r.stdout and "median ms" in r.stdout


def test_bench_errors_name_the_bad_value():
    r = runner.invoke(app, ["bench", "--only", "warp_drive", "--json"])
    assert r.exit_code == 2
    assert "warp_drive" in r.output and "allocation" in r.output
    r = runner.invoke(app, ["bench", "--only", "allocation", "--repeat", "0", "--json"])
    assert r.exit_code == 2 and "repeat=0" in r.output
    r = runner.invoke(app, ["bench", "--only", "push", "--force-model", "/nonexistent/knn.force", "--json"])
    assert r.exit_code == 2 and "/nonexistent/knn.force" in r.output


def test_run_bench_budgets_only_for_measured_entries():
    d = run_bench(["allocation"], repeat=2, cpu=None)
    assert d["budgets"] == {}
    assert list(GROUPS)[:3] == ["allocation", "controller", "physics"]


def test_bench_notes_an_interpreter_through_a_shared_libpython(monkeypatch):
    """Timings depend on the interpreter's build: the CLI says so on stderr when this one runs
    through libpython.so, and stays quiet for a static build (stdout holds only the JSON)."""
    import aerotact.app.bench as bench_mod

    for shared in (True, False):
        monkeypatch.setattr(bench_mod, "shared_libpython", lambda s=shared: s)
        r = runner.invoke(app, ["bench", "--only", "allocation", "--repeat", "2", "--json"])
        assert r.exit_code == 0, r.output
        assert json.loads(r.stdout)["machine"]["python_shared_libpython"] is shared
        assert ("runs through a shared libpython" in r.stderr) is shared


def test_the_table_prints_the_notes():
    from aerotact.cli.bench import _table

    res = {"stages": {}, "flights": {}, "throughput": {}, "comparisons": {}, "budgets": {},
           "notes": {"cpu": "this CPU has no VNNI", "push_kernels": "flown again"}}
    assert _table(res).splitlines()[-2:] == ["note cpu: this CPU has no VNNI", "note push_kernels: flown again"]


def test_bench_train_times_the_training_step_both_ways_and_a_panel():
    d = run_bench(["train"], repeat=2, cpu=None)
    assert {"train_step_48x64", "train_step_48x64_onednn", "texture_tile_727"} <= set(d["stages"])
    for s in d["stages"].values():
        _check_stage(s)
    c = d["comparisons"]["train_step_48x64_over_onednn"]
    assert c["numerator"] == "train_step_48x64" and c["denominator"] == "train_step_48x64_onednn"
    assert c["ratio"] == d["stages"]["train_step_48x64"]["median_ms"] / d["stages"]["train_step_48x64_onednn"][
        "median_ms"]
    assert "thread" in d["notes"]["train"]
