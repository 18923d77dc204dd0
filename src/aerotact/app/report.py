"""The demo's report: figures, ``report.md`` and a self-contained ``report.html``.

The report is built once as a list of blocks (headings, paragraphs, tables, figures, code)
and written twice, as Markdown (figures linked beside it) and as HTML (figures embedded, so
the one file can be mailed or archived).
"""

from __future__ import annotations

import base64
import html
import math
from pathlib import Path

import numpy as np

__all__ = ["write_report", "plot_tactile_strip", "plot_top_view", "plot_force_estimation"]


# ----------------------------------------------------------------------------- figures


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_tactile_strip(snapshots: list[dict], path: str | Path, n: int = 7, arrow_scale: float = 4.0) -> Path | None:
    """Tactile frames at key moments of a flight with the tracked marker motion as arrows
    (``arrow_scale`` x the displacement): one frame out of contact, then the frame of largest
    true push on each texture touched. ``snapshots``: ``PushResult.frames["snapshots"]``."""
    import cv2

    if not snapshots:
        return None
    picks = []
    free = [s for s in snapshots if s["texture"] in ("", "none")]
    if free:
        picks.append(free[len(free) // 2])
    seen: dict[str, dict] = {}
    for s in snapshots:
        if s["texture"] in ("", "none") or not math.isfinite(s["push_n"]):
            continue
        if s["texture"] not in seen or s["push_n"] > seen[s["texture"]]["push_n"]:
            seen[s["texture"]] = s
    picks += sorted(seen.values(), key=lambda s: s["t"])
    picks = picks[:n]
    plt = _plt()
    fig, axes = plt.subplots(1, len(picks), figsize=(2.6 * len(picks), 2.6), squeeze=False, constrained_layout=True)
    for ax, s in zip(axes[0], picks):
        img = cv2.imdecode(np.frombuffer(s["jpeg"], np.uint8), cv2.IMREAD_COLOR)[:, :, ::-1]
        ax.imshow(img)
        ref, pos = s["reference_px"], s["position_px"]
        d = (pos - ref) * arrow_scale
        ax.quiver(ref[:, 0], ref[:, 1], d[:, 0], d[:, 1], color="yellow", angles="xy", scale_units="xy", scale=1,
                  width=0.006)
        truth = s["texture"] or "none"
        est = f", est. {-s['force_S'][2]:.1f} N" if np.all(np.isfinite(s["force_S"])) else ""
        ax.set_title(f"t={s['t']:.1f} s  {truth}\nbelief: {s['label'] or '-'}\npush {max(0.0, s['push_n']):.1f} N{est}",
                     fontsize=7)
        ax.axis("off")
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_top_view(results: list, path: str | Path, config=None) -> Path:
    """Top view (world x-y) of the flight paths, the wall face with its panels, and the contacts."""
    from aerotact.config import Config

    cfg = config or Config()
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 6), constrained_layout=True)
    wall = cfg.world.wall
    for r in results:
        p = r.data["p"]
        ax.plot(p[:, 0], p[:, 1], lw=1.0, label=f"{r.force_source} seed {r.seed}"
                + (f" ({len(r.mission['contacts'])} contacts)" if len(r.mission["contacts"]) > 1 else ""))
        for c in r.mission["contacts"]:
            q = c["contact_p"]
            ax.plot(q[0], q[1], "kx", ms=6)
    # panels: face coordinates u along x of W
    face = _wall_face_points(results)
    if face is not None:
        p0, Rw = face
        u_axis = Rw[:, 0]
        for pnl in wall.panels:
            a = p0 + Rw @ np.array([pnl.center_m[0] - pnl.size_m[0] / 2, pnl.center_m[1], 0.0])
            b = p0 + Rw @ np.array([pnl.center_m[0] + pnl.size_m[0] / 2, pnl.center_m[1], 0.0])
            ax.plot([a[0], b[0]], [a[1], b[1]], lw=5, solid_capstyle="butt")
            m = (a + b) / 2 + 0.06 * Rw[:, 2]  # beside the face, behind it
            ax.text(m[0], m[1], pnl.texture, fontsize=7, ha="left", va="center")
        e0, e1 = p0 - 1.4 * u_axis, p0 + 1.4 * u_axis
        ax.plot([e0[0], e1[0]], [e0[1], e1[1]], color="0.4", lw=1, ls="--", label="wall face")
    ax.set_aspect("equal")
    ax.set_xlim(right=ax.get_xlim()[1] + 0.5)  # room for the panel names
    ax.set_xlabel("x [m] (world)")
    ax.set_ylabel("y [m] (world)")
    ax.set_title("flight paths from above (x: contacts)")
    ax.legend(fontsize=7, loc="lower left")
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _wall_face_points(results):
    for r in results:
        if "wall_p" in r.mission and "wall_R" in r.mission:
            return np.asarray(r.mission["wall_p"]), np.asarray(r.mission["wall_R"])
    return None


def plot_force_estimation(ds, model_path: str | Path, path: str | Path) -> Path:
    """Estimated vs true contact force on the calibration set's test presses, per axis."""
    from aerotact.perception.force import load_model

    est, _ = load_model(model_path)
    te = ds.test
    F = te.forces[te.valid]
    P = est.predict(te.features[te.valid]).force
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.6), constrained_layout=True)
    for i, (ax, name) in enumerate(zip(axes, ("x", "y", "z"))):
        ax.scatter(F[:, i], P[:, i], s=3, alpha=0.4)
        lo, hi = float(min(F[:, i].min(), P[:, i].min())), float(max(F[:, i].max(), P[:, i].max()))
        ax.plot([lo, hi], [lo, hi], "k--", lw=0.8)
        rmse = float(np.sqrt(np.mean((P[:, i] - F[:, i]) ** 2)))
        ax.set_title(f"F_{name}: RMSE {rmse:.2f} N")
        ax.set_xlabel("true [N] (sensor frame)")
        ax.set_ylabel("kNN estimate [N]")
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ----------------------------------------------------------------------------- blocks


def _fmt(v, nd=2) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, float):
        return f"{v:.{nd}f}"
    return str(v)


def _md(blocks: list) -> str:
    out = []
    for b in blocks:
        kind = b[0]
        if kind == "h":
            out.append("#" * b[1] + " " + b[2])
        elif kind == "p":
            out.append(b[1])
        elif kind == "ul":
            out.append("\n".join(f"- {x}" for x in b[1]))
        elif kind == "table":
            head, rows = b[1], b[2]
            out.append("| " + " | ".join(head) + " |\n|" + "---|" * len(head) + "\n"
                       + "\n".join("| " + " | ".join(r) + " |" for r in rows))
        elif kind == "img":
            out.append(f"![{b[2]}]({Path(b[1]).name})\n\n*{b[2]}*")
        elif kind == "code":
            out.append("```\n" + b[1].rstrip() + "\n```")
    return "\n\n".join(out) + "\n"


def _inline(text: str) -> str:
    """Markdown's `code` and **bold** in a line of text, for the HTML version."""
    import re

    t = html.escape(text)
    t = re.sub(r"`([^`]+)`", r"<code>\1</code>", t)
    return re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", t)


def _html(blocks: list, title: str) -> str:
    body = []
    for b in blocks:
        kind = b[0]
        if kind == "h":
            body.append(f"<h{b[1]}>{_inline(b[2])}</h{b[1]}>")
        elif kind == "p":
            body.append(f"<p>{_inline(b[1])}</p>")
        elif kind == "ul":
            body.append("<ul>" + "".join(f"<li>{_inline(x)}</li>" for x in b[1]) + "</ul>")
        elif kind == "table":
            head = "".join(f"<th>{_inline(h)}</th>" for h in b[1])
            rows = "".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in b[2])
            body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
        elif kind == "img":
            data = base64.b64encode(Path(b[1]).read_bytes()).decode()
            body.append(f'<figure><img src="data:image/png;base64,{data}" alt="{html.escape(b[2])}">'
                        f"<figcaption>{_inline(b[2])}</figcaption></figure>")
        elif kind == "code":
            body.append(f"<pre>{html.escape(b[1])}</pre>")
    css = ("body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}"
           "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}"
           "th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}img{max-width:100%}"
           "figure{margin:1em 0}figcaption{font-size:.9em;color:#555}pre{background:#f6f6f6;padding:.8em;"
           "overflow:auto;font-size:.8em}code{background:#f3f3f3;padding:0 3px}")
    return (f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{css}</style></head><body>" + "\n".join(body) + "</body></html>\n")


# ----------------------------------------------------------------------------- report


def write_report(out: str | Path, metrics: dict, kept: list, tour, force_dataset, force_model, texture_eval: dict,
                 config) -> dict:
    """Draw every figure into ``out`` and write ``report.md`` and ``report.html``; ``config``
    is what the push flights flew with.

    Returns the figure paths by name.
    """
    out = Path(out)
    figs = _figures(out, metrics["texture_tour"], kept, tour, force_dataset, force_model, config)
    blocks = [
        *_intro_blocks(metrics),
        *_force_estimation_blocks(metrics["force_estimation"], figs),
        *_force_tracking_blocks(metrics["force_tracking"], figs, config),
        *_texture_blocks(metrics["texture_tour"], texture_eval, figs,
                         metrics.get("artifacts", {}).get("tour_texture_model", "")),
        *_closing_blocks(metrics, figs, config),
    ]
    (out / "report.md").write_text(_md(blocks))
    (out / "report.html").write_text(_html(blocks, "aerotact demo report"))
    return figs


def _figures(out: Path, ts: dict, kept: list, tour, force_dataset, force_model, config) -> dict[str, Path]:
    """Draw the figures into ``out``: name -> path, only those drawn (no force traces without
    kept push flights, no tactile strip without snapshots). ``ts``: the tour's metrics."""
    from aerotact.experiments.force_tracking import plot_traces
    from aerotact.experiments.texture_recognition import plot_tour
    from aerotact.perception.texture import plot_confusion

    figs: dict[str, Path] = {}
    figs["force_estimation"] = plot_force_estimation(force_dataset, force_model, out / "force_estimation.png")
    if kept:
        plot_traces(kept, out / "force_traces.png", config.onboard.force.F_ref_n)
        figs["force_traces"] = out / "force_traces.png"
    figs["texture_tour"] = plot_tour(tour, ts, out / "texture_tour.png")
    figs["texture_confusion"] = plot_confusion(
        np.asarray(ts["confusion_matrix"]), ts["classes"], out / "texture_confusion.png",
        f"texture tour, per frame: {ts['accuracy_per_step']:.1%} of frames in contact right")
    strip = plot_tactile_strip(tour.frames.get("snapshots", []), out / "tactile_strip.png")
    if strip:
        figs["tactile_strip"] = strip
    figs["top_view"] = plot_top_view([tour] + kept[:1], out / "top_view.png", config)
    return figs


def _times(n: int) -> str:
    """1 -> 'once', 2 -> 'twice', n -> 'n times'."""
    return {1: "once", 2: "twice"}.get(int(n), f"{int(n)} times")


def _intro_blocks(metrics: dict) -> list:
    """Title, what the run did (its profile and total time) and where the paper's numbers come from."""
    prof, ft, tv = metrics["profile"], metrics["force_tracking"], metrics["timing"]
    return [
        ("h", 1, "aerotact demo report"),
        ("p", f"Profile **{prof['name']}**: {prof['force_train']:,} + {prof['force_test']:,} calibration presses, "
              f"{prof['texture_per_class']:,} texture frames per class ({prof['texture_preset']} training), "
              f"{ft['seeds']} push flights per force source, a texture tour touching each of the six panels "
              f"{_times(prof['tour_passes'])}. Everything is simulated (MuJoCo vehicle and wall, simulated GelSight "
              f"and F/T sensors) and goes through the real perception, estimation and control code. "
              f"Total {tv['total_s'] / 60:.1f} min before the report was written."),
        ("p", "Paper: Guo, He, Mousaei, Geng, Shi, Scherer, \"Aerial Interaction with Tactile Sensing\" (CMU). "
              "Its numbers come from real flights; ours from simulation, so they are a check of the method, "
              "not a replica of the hardware."),
    ]


def _force_estimation_blocks(fe: dict, figs: dict) -> list:
    """Section 1: the kNN force estimate's RMSE against the paper's, and its scatter plot."""
    return [
        ("h", 2, "1. Tactile force estimation (kNN, K = 50)"),
        ("table", ["", "ours", "paper"], [
            ["force RMSE (N)", _fmt(fe["rmse_n"]), _fmt(fe["paper_rmse_n"])],
            ["per axis x, y, z (N)", ", ".join(_fmt(v) for v in fe["rmse_xyz_n"]), "-"],
            ["train / test presses", f"{fe['n_train']:,} / {fe['n_test']:,}", "10,000 / 1,300"],
        ]),
        ("p", "Our rig shears the gel up to the friction limit, which moves markers by up to one spacing while "
              "the normal force only spreads them by a few pixels, so Euclidean kNN picks neighbours by shear "
              "and the normal axis carries most of the error (docs/force.md compares four estimators)."),
        ("img", figs["force_estimation"], "kNN estimate against the true force on the test presses (sensor frame)."),
    ]


def _force_tracking_blocks(ft: dict, figs: dict, config) -> list:
    """Section 2: Table II (mean ± std per force source beside the paper's) and the traces."""
    from aerotact.experiments.force_tracking import PAPER_TABLE_II, TABLE_II_ROWS

    names = {"ft": "F/T only", "tactile": "tactile only", "fused": "fusion"}
    srcs = [s for s in ("ft", "tactile", "fused") if s in ft]
    rows = []
    for k, lab in TABLE_II_ROWS:
        if k not in ft[srcs[0]]:  # a summary written before the metric existed
            continue
        rows.append([lab] + [f"{_fmt(ft[s][k])} ± {_fmt(ft[s][k + '_std'])}" for s in srcs]
                    + ([_fmt(v) for v in PAPER_TABLE_II[k]] if k in PAPER_TABLE_II else ["-"] * 3))
    rows.append(["aborted flights"] + [str(ft[s]["aborted"]) for s in srcs] + ["-"] * 3)
    blocks: list = [
        ("h", 2, "2. Force tracking: F/T, tactile and fused feedback (Table II)"),
        ("p", "The paper's controller-performance table and Fig. 3 (the table compiles as Table III in the "
              "paper's PDF; the project calls it Table II, as the issue that specified it did)."),
        ("table", ["metric"] + [f"{names[s]} (ours)" for s in srcs] + [f"{names[s]} (paper)" for s in ("ft", "tactile", "fused")], rows),
        ("p", f"Ours: mean ± std over {ft['seeds']} seeds per source, each a full flight (take-off, approach, "
              f"{config.onboard.mission.force_time_s:g} s of force control at {config.onboard.force.F_ref_n:g} N, "
              "retreat, landing); forces against "
              "the source's own reading (the paper's measure) and against simulated ground truth, positions in the wall plane during force control. The F/T is re-tared on the "
              "free flight before the touch; the fused filter carries bias states for the F/T drift and the tactile "
              "offset and measures the tactile noise in the contact. Paper: real flights, forces against the sensors' "
              "own readings. " + _plant_sentence(config)),
    ]
    if "force_traces" in figs:
        blocks.append(("img", figs["force_traces"], "Push force (true and as the controller measured it) and "
                       "in-plane position error per source, force-control phase shaded (like the paper's Fig. 3)."))
    return blocks


def _plant_sentence(config) -> str:
    """What the flights' plant was, and what that means for the position errors."""
    if config.realism.profile == "lab":
        return ("The plant is the lab realism profile (docs/realism.md): a vehicle drawn off its model per seed, "
                "Dryden air, rotor and wall aerodynamics and timing jitter, so the position errors are of the "
                "paper's size (millimetres); the F/T-only column's wall terms were fitted to the paper's, the other "
                "columns are predictions.")
    return ("The plant is ideal (the vehicle is its own model, no air or wall aerodynamics): the position errors are "
            "sub-millimetre (docs/force_control.md has wind, tilt, force-reference and bias runs; --realism lab "
            "makes them the paper's size).")


def _texture_blocks(ts: dict, texture_eval: dict, figs: dict, tour_model: str = "") -> list:
    """Section 3: the classifier's test accuracy (fp32, and int8 when evaluated), the tour
    against the paper, one row per contact, and the tour's figures; ``tour_model`` the
    network file the tour flew with."""
    from aerotact.experiments.texture_recognition import PAPER_TEXTURE

    blocks: list = [
        ("h", 2, "3. Texture recognition"),
        ("p", f"Classifier (ResNet18, {texture_eval['preset']} preset, input {texture_eval['input_size'][0]}x"
              f"{texture_eval['input_size'][1]}, trained in {texture_eval.get('precision', 'fp32')}): "
              f"**{texture_eval['test_accuracy']:.1%}** per-frame accuracy on {texture_eval['n_test']} held-out "
              f"frames" + (f", the int8 network **{texture_eval['test_accuracy_int8']:.1%}**"
                           if "test_accuracy_int8" in texture_eval else "")
              + (f". The tour flies `{Path(tour_model).name}`." if tour_model else ".")),
        ("table", ["texture tour", "ours", "paper"], [
            ["per-step accuracy (frames in contact)", f"{ts['accuracy_per_step']:.1%}",
             f"{PAPER_TEXTURE['accuracy_per_step']:.1%}"],
            ["post-contact accuracy (belief at contact end)", f"{ts['accuracy_post_contact']:.0%} "
             f"({sum(c['correct_end'] for c in ts['contacts'])}/{len(ts['contacts'])})",
             f"{PAPER_TEXTURE['accuracy_post_contact']:.0%}"],
            ["median time to a stable correct belief (s)", _fmt(ts["time_to_correct_s_median"]), "-"],
            ["contacts reached / planned", f"{ts['contacts_reached']} / {len(ts['expected'])}"
             + (f" (aborted: {ts['abort_reason']})" if ts.get("aborted") else ""), "-"],
        ]),
        ("table", ["contact", "texture", "start (s)", "length (s)", "accuracy", "belief at end", "time to correct (s)"],
         [[str(i + 1), c["texture"], _fmt(c["t_start"], 1), _fmt(c["t_end"] - c["t_start"], 1),
           f"{c['accuracy']:.1%}", c["label_end"], _fmt(c["time_to_correct_s"])] for i, c in enumerate(ts["contacts"])]),
        ("img", figs["texture_tour"], "The tour: true texture and belief label per frame, belief of the true "
         "texture, and the push force (contacts shaded green when the final belief was right)."),
        ("img", figs["texture_confusion"], "Confusion matrix over every frame of the tour (rows: truth, `none` "
         "when not touching; like the paper's Fig. 5)."),
    ]
    if "tactile_strip" in figs:
        blocks.append(("img", figs["tactile_strip"], "GelSight frames at key moments of the tour, with the tracked "
                       "marker motion (arrows, 4x) and the force estimate."))
    return blocks


def _closing_blocks(metrics: dict, figs: dict, config) -> list:
    """Sections 4-7: the flight paths, the timing of each stage, the flight logs, and the
    artifacts, configuration and versions."""
    from aerotact.config import dump_config

    tv, art = metrics["timing"], metrics["artifacts"]
    return [
        ("h", 2, "4. Flight paths"),
        ("img", figs["top_view"], "Top view: the tour past the six panels and one push flight."),
        ("h", 2, "5. Timing"),
        ("table", ["stage", "wall time (s)"], [[k, _fmt(v, 1)] for k, v in tv.items()]),
        ("p", "`flights` is the wall time of all flights side by side (one worker process per core); "
              "`force_tracking` and `texture_tour` are the summed wall times of their own flights."),
        ("h", 2, "6. Logs"),
        ("p", "Every flight is logged as MCAP in `logs/` (vehicle pose and TF tree, setpoints, F/T, tactile and "
              "fused force, controller mode, texture belief, tactile images). Open a file in Foxglove "
              "(File > Open local file), or summarise and re-plot it with `aerotact replay logs/texture_tour.mcap`."),
        ("ul", [Path(p).name for p in art["logs"]] or ["(none)"]),
        ("h", 2, "7. Artifacts, configuration and versions"),
        ("ul", [f"force model: `{art['force_model']}`",
                f"texture model: `{art['texture_model']}`"
                + (f" (int8: `{art['texture_model_int8']}`)" if art.get("texture_model_int8") else ""),
                f"force dataset: `{art['datasets']['force']}`",
                f"texture dataset: `{art['datasets']['texture']}`"]
         + [f"cache: {n}" for n in art.get("cache_notes", [])]),
        ("p", "Configuration of the push flights (the tour's differs in its mission timing, its contacts and "
              "its texture model):"),
        ("code", dump_config(config)),
        ("p", "Versions:"),
        ("code", "\n".join(f"{k}: {v}" for k, v in metrics["versions"].items())),
    ]
