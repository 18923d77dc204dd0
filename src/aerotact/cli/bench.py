"""``aerotact bench``: the benchmark harness (``aerotact.app.bench``).

``--json`` prints exactly one JSON object on stdout (schema in ``aerotact.app.bench``); progress
goes to stderr; bad input prints ``error: ...`` on stderr and exits with status 2.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import List, Optional

import typer

from aerotact.cli.common import (
    ForceOpt,
    InputError,
    JsonOpt,
    check_out_file,
    emit,
    fail,
    jsonable,
)

__all__ = ["bench"]


def _say(msg: str) -> None:
    sys.stderr.write(f"[bench] {msg}\n")
    sys.stderr.flush()


def _table(res: dict) -> str:
    lines = [f"{'stage':38s} {'median ms':>10s} {'p90 ms':>10s} {'n':>7s}"]
    for name, s in res["stages"].items():
        lines.append(f"{name:38s} {s['median_ms']:10.3f} {s['p90_ms']:10.3f} {s['n']:7d}")
    for name, f in res["flights"].items():
        est = " (estimated)" if f.get("estimated") else ""
        cpu = f" cpu {f['cpu_s']:.2f} s (RTF {f['real_time_factor_cpu']:.2f} on CPU time)" if "cpu_s" in f else ""
        lines.append(f"flight {name:31s} RTF {f['real_time_factor']:6.2f}  sim {f['sim_s']:.1f} s  "
                     f"wall {f['wall_s']:.2f} s{cpu}{est}")
    for name, t in res["throughput"].items():
        lines.append(f"throughput {name:27s} {t['value']:.4g} {t.get('unit', '')}".rstrip())
    for name, c in res["comparisons"].items():
        lines.append(f"ratio {name:32s} {c['ratio']:.2f}")
    for name, b in res["budgets"].items():
        lines.append(f"budget {name:31s} {b['value']:.3f} vs {b['limit']:g} {b['unit']}: "
                     f"{'met' if b['met'] else 'NOT met'}")
    for name, text in res.get("notes", {}).items():
        lines.append(f"note {name}: {text}")
    return "\n".join(lines)


def bench(
    only: Optional[List[str]] = typer.Option(
        None, "--only", help="Stage group(s) to run (repeat the flag or separate by commas); default: all. "
        "Groups: allocation, controller, physics, kf, render, tracking, calibration, force, texture, train, "
        "hover, push, push_lab, push_texture, push_texture_int8, push_texture_2c, jit."),
    repeat: int = typer.Option(20, "--repeat", help="Timed samples per stage (flights: min(repeat, 3) flights)."),
    cpu: Optional[int] = typer.Option(None, "--cpu", help="CPU for the single-core parts (default: 1 if allowed)."),
    no_pin: bool = typer.Option(False, "--no-pin", help="Do not pin the single-core parts to a CPU."),
    force_model: Optional[Path] = typer.Option(None, "--force-model", help="Trained force model to time (and fly)."),
    texture_model: Optional[Path] = typer.Option(None, "--texture-model", help="Trained texture model (.pt or .onnx)."),
    presses: int = typer.Option(300, "--presses", help="Calibration presses for the on-the-fly force models."),
    out: Optional[Path] = typer.Option(None, "--out", help="Also write the JSON object to this file."),
    force: bool = ForceOpt,
    as_json: bool = JsonOpt,
) -> None:
    """Time every stage (median/p90 per call after warm-up) and the flights' real-time factor."""
    from aerotact.app.bench import run_bench

    groups = [g.strip() for item in (only or []) for g in item.split(",") if g.strip()] or None
    try:
        check_out_file(out, force, example=" such as bench.json")
        res = run_bench(groups, repeat=repeat, cpu=None if no_pin else (cpu if cpu is not None else "auto"),
                        force_model=force_model, texture_model=texture_model, n_presses=presses, progress=_say)
    except (ValueError, OSError, InputError) as exc:
        fail(exc, params={"n_presses": "--presses", "cpu": "--cpu", "repeat": "--repeat"})
    machine = res.get("machine", {})
    if machine.get("python_shared_libpython"):
        _say(f"note: this Python ({machine.get('python_executable')}) runs through a shared libpython; a statically "
             "linked build of its version (a distribution's: `python3 tools/pick_python.py` names one) flies the "
             "push 5-8 % faster here (docs/performance.md): compare timings on the same kind of build")
    if out is not None:
        import json

        from aerotact.files import atomic_path

        with atomic_path(out) as tmp:
            tmp.write_text(json.dumps(jsonable(res), indent=2) + "\n")
        _say(f"wrote {out}")
    if as_json:
        emit(res)
        return
    typer.echo(_table(res))
