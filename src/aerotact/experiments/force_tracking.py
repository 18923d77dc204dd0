"""The paper's force-tracking comparison (Table II, Fig. 3): three force sources on identical
seeds and disturbances, each seed a full push flight with force control at ``F_ref``.

``run_force_tracking`` flies every (seed, source) pair and returns per-flight metrics and
their means and spreads; ``table_markdown`` writes Table II beside the paper's numbers;
``plot_traces`` draws a figure like Fig. 3 (push force and in-plane position per source, the
force-control phase shaded).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from aerotact.config import Config
from aerotact.executor import Executor, SerialExecutor
from aerotact.onboard.build import load_force_estimator
from aerotact.onboard.config import FORCE_SOURCES
from aerotact.sim.scheduler import FlightResult, fly

__all__ = ["METRIC_KEYS", "PAPER_TABLE_II", "TABLE_II_ROWS", "run_force_tracking", "summarise", "table_markdown", "plot_traces"]

METRIC_KEYS = (
    "force_rmse_n",
    "force_overshoot_n",
    "force_undershoot_n",
    "force_rmse_meas_n",
    "force_overshoot_meas_n",
    "force_undershoot_meas_n",
    "pos_rmse_mm",
    "pos_std_mm",
    "contact_time_s",
    "real_time_factor",
)

# Paper, Table II (real flights): F/T only, tactile only, fused. Its forces are the sensors' own
# readings ("given the absence of ground truth for contact force", Sec. V-C), so they sit beside
# our ``_meas`` metrics; the true-force rows have no paper counterpart.
PAPER_TABLE_II = {
    "force_rmse_meas_n": (0.85, 0.95, 0.74),
    "force_overshoot_meas_n": (2.73, 3.26, 2.95),
    "force_undershoot_meas_n": (2.76, 2.69, 1.49),
    "pos_rmse_mm": (11.28, 10.43, 9.42),
    "pos_std_mm": (10.99, 10.21, 8.46),
}

# Table II's rows: metric key and label, in order (the paper's measure first).
TABLE_II_ROWS = (
    ("force_rmse_meas_n", "Force RMSE, own reading (N)"),
    ("force_overshoot_meas_n", "Force overshoot, own reading (N)"),
    ("force_undershoot_meas_n", "Force undershoot, own reading (N)"),
    ("force_rmse_n", "Force RMSE, true push (N)"),
    ("force_overshoot_n", "Force overshoot, true push (N)"),
    ("force_undershoot_n", "Force undershoot, true push (N)"),
    ("pos_rmse_mm", "Pos RMSE (mm)"),
    ("pos_std_mm", "Pos std dev (mm)"),
)


def run_force_tracking(
    config: Config,
    seeds: int = 10,
    sources: tuple[str, ...] = FORCE_SOURCES,
    progress: Callable[[str], None] | None = None,
    keep: int = 1,
    log_factory: Callable[[str, int], object] | None = None,
    estimator=None,
    executor: Executor | None = None,
) -> tuple[dict, list[FlightResult]]:
    """Fly ``seeds`` push flights (seeds 0 .. seeds-1) per force source, each with ``config``
    but for ``onboard.force_source`` and ``sim.seed``; return the summary and the first
    ``keep`` results of each source (for figures). ``log_factory(source, seed)``, when given,
    returns a context manager yielding the ``FlightLog`` of that flight (or None).
    ``estimator``: the tactile force model, instead of loading ``onboard.tactile.force_model``
    (loaded once for all flights either way). ``executor``: where the flights run
    (``aerotact.executor``; default in this process, one after another; the model is shared
    once per worker): every flight keeps its own seed and config, so the results are the same
    on any executor; logs need the serial one.

    Summary: ``{"seeds", "<source>": {key: mean, "<key>_std": std, "aborted": count}, ...,
    "per_seed": [{"seed", "force_source", ...}]}``.
    """
    if seeds < 1:
        raise ValueError(f"seeds must be >= 1, got {seeds}")
    est = estimator or load_force_estimator(config.onboard.tactile.force_model)
    ex = executor or SerialExecutor()
    if log_factory is not None and not isinstance(ex, SerialExecutor):
        raise ValueError("flight logs (log_factory) are opened in this process: fly with the serial executor")
    tasks = [(src, s, config.with_updates(onboard={"force_source": src}, sim={"seed": s}))
             for src in sources for s in range(seeds)]
    fn = _fly_push if log_factory is None else functools.partial(_fly_push_logged, log_factory)
    kept: list[FlightResult] = []
    per_seed = []
    for o in ex.map(fn, tasks, shared=est, ordered=True):
        src, s, _ = tasks[o.index]
        r = o.value
        if progress:
            progress(f"{src} seed {s}")
        per_seed.append({"seed": s, **r.metrics})
        if s < keep:
            kept.append(r)
    return summarise(per_seed, seeds, sources), kept


def _fly_push(task: tuple, est) -> FlightResult:
    """One flight of the comparison (``task`` = (source, seed, config)), in any worker."""
    return fly("push", task[2], estimator=est)


def _fly_push_logged(log_factory: Callable, task: tuple, est) -> FlightResult:
    with log_factory(task[0], task[1]) as log:
        return fly("push", task[2], estimator=est, log=log)


def summarise(per_seed: list[dict], seeds: int, sources: tuple[str, ...] = FORCE_SOURCES) -> dict:
    """Means and spreads over seeds per source (``run_force_tracking``'s summary) from the
    per-flight metrics ``[{"seed", "force_source", <METRIC_KEYS>..., "aborted"}]``."""
    summary: dict = {"seeds": seeds}
    for src in sources:
        rows = [r for r in per_seed if r["force_source"] == src]
        agg: dict = {"aborted": int(sum(r["aborted"] for r in rows))}
        for k in METRIC_KEYS:
            v = np.array([r[k] for r in rows], dtype=float)
            agg[k] = float(np.nanmean(v)) if np.any(np.isfinite(v)) else math.nan
            agg[k + "_std"] = float(np.nanstd(v)) if np.any(np.isfinite(v)) else math.nan
        summary[src] = agg
    summary["per_seed"] = per_seed
    return summary


def table_markdown(summary: dict) -> str:
    """Table II: ours (mean +- std over seeds) beside the paper's."""
    names = {"ft": "F/T only", "tactile": "tactile only", "fused": "fusion"}
    srcs = [s for s in FORCE_SOURCES if s in summary]
    head = "| metric | " + " | ".join(f"{names[s]} (ours)" for s in srcs) + " | " + " | ".join(
        f"{names[s]} (paper)" for s in FORCE_SOURCES) + " |"
    sep = "|---" * (1 + len(srcs) + 3) + "|"
    lines = [head, sep]
    for k, lab in TABLE_II_ROWS:
        ours = " | ".join(f"{summary[s][k]:.2f} +- {summary[s][k + '_std']:.2f}" for s in srcs)
        paper = " | ".join(f"{v:.2f}" for v in PAPER_TABLE_II[k]) if k in PAPER_TABLE_II else " | ".join(["-"] * 3)
        lines.append(f"| {lab} | {ours} | {paper} |")
    lines.append(f"\nOurs: mean +- std over {summary['seeds']} seeds, simulated flights; 'own reading' is the "
                 "force the controller used (the source's measurement), 'true push' the simulated ground truth. "
                 "Paper: real flights, forces against the sensors' own readings (no ground truth).")
    return "\n".join(lines)


def plot_traces(results: list[FlightResult], path: str | Path, F_ref: float) -> None:
    """Push force (true and as measured by the source) and in-plane position error per
    source, force-control phase shaded (like the paper's Fig. 3)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(results)
    fig, axes = plt.subplots(2, n, figsize=(4.5 * n, 6), sharex="col", squeeze=False, constrained_layout=True)
    for i, r in enumerate(results):
        d = r.data
        t = d["t"]
        t0, t1 = r.mission["t_force_start"], r.mission["t_force_end"]
        for ax in axes[:, i]:
            if math.isfinite(t0):
                ax.axvspan(t0, t1 if math.isfinite(t1) else t[-1], color="tab:blue", alpha=0.12)
        ax = axes[0, i]
        ax.plot(t, d["push_used"], color="tab:orange", lw=0.8, label=f"measured ({r.force_source})")
        ax.plot(t, d["push_true"], color="k", lw=1.2, label="true")
        ax.axhline(F_ref, color="tab:red", ls="--", lw=1, label="F_ref")
        ax.set_ylim(-1, 2.5 * F_ref)
        ax.set_title(f"{r.force_source} (seed {r.seed})")
        ax.set_ylabel("push force [N]")
        ax.legend(fontsize=7, loc="upper left")
        ax = axes[1, i]
        n_W = np.asarray(r.mission["n_W"])
        err = d["p"] - d["p_ref"]
        err_plane = err - np.outer(err @ n_W, n_W)
        ax.plot(t, 1e3 * np.linalg.norm(err_plane, axis=1), color="tab:green", lw=0.8)
        ax.set_ylabel("in-plane position error [mm]")
        ax.set_xlabel("time [s]")
        if math.isfinite(t0):
            ax.set_xlim(max(0.0, t0 - 3), (t1 if math.isfinite(t1) else t[-1]) + 2)
    fig.savefig(path, dpi=110)
    plt.close(fig)
