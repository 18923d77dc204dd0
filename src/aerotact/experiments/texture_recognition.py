"""The texture tour (paper Sec. IV-B, Figs. 4 and 5): one continuous flight past a wall of six
textured panels, touching each panel twice at about 5 N for at least 10 s without landing,
classifying every tactile frame online (30 Hz) with the temporal belief.

``tour_contacts`` plans the contacts from the wall's panels, ``run_texture_tour`` flies the
tour and scores it, ``tour_metrics`` scores a flight's per-frame record, ``plot_tour``
draws the label timeline and ``plot_confusion`` (from perception) the confusion matrix.

Metrics (docs/texture.md, "Texture tour"):

- ``accuracy_per_step``: over every frame the sensor truly touches the wall (simulated
  ground truth: gel penetration), the fraction whose belief label (``none`` while the
  recogniser thinks there is no contact) is the panel's texture (paper: 93.4 %).
- ``accuracy_post_contact``: the fraction of contacts whose belief at the last frame in
  contact is right (paper: 100 %). A contact is a run of touching frames (gaps below 0.2 s
  bridged) lasting at least 1 s: brushes of the pad on approach do not count as contacts.
  ``run_texture_tour`` counts planned contacts the flight never reached as wrong.
- ``time_to_correct_s``: per contact, from its first touching frame to the first touching
  frame from which the label stays right until the contact ends (``inf``, ``null`` in JSON,
  if it never does).
- ``confusion_matrix``: all frames of the flight, rows the truth (``none`` when not
  touching), columns the belief label.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from aerotact.config import Config
from aerotact.control.mission import MissionConfig
from aerotact.sim.push import PushConfig, PushResult, fly_push, load_texture_recognizer
from aerotact.types import TEXTURE_CLASSES

__all__ = ["PAPER_TEXTURE", "TOUR_MISSION", "tour_contacts", "run_texture_tour", "tour_metrics", "plot_tour"]

# Paper, Sec. IV-B (real flights, Fig. 5).
PAPER_TEXTURE = {"accuracy_per_step": 0.934, "accuracy_post_contact": 1.0}

# The tour's timing: a shorter stand-off than the single push (the approach is the slow part)
# and 11 s of force control per contact (the issue asks for at least 10 s). The approach aims
# 3 cm past the face, not 1.5: on a relief texture (foam mat) the pad can meet the surface
# only at the end of a 1.5 cm overtravel, nearly at rest, pressing ~0.7 N, under the contact
# detector's threshold for over a second (seen on the second foam contact).
TOUR_MISSION = MissionConfig(standoff_m=0.10, overtravel_m=0.03, force_time_s=11.0, hover_s=0.5)


def tour_contacts(config: Config | None = None, passes: int = 2, v_offset_m: float = 0.05
                  ) -> tuple[tuple[tuple[float, float], ...], tuple[str, ...]]:
    """Contact points (u, v) on the wall face and the texture under each.

    Pass 1 visits the panels left to right ``v_offset_m`` above their centres, pass 2 right
    to left as far below, so the two contacts of a panel touch different spots (the last panel
    of a pass is touched twice in a row, with a retreat and a belief reset between).
    """
    cfg = config or Config()
    panels = [p for p in cfg.world.wall.panels if p.texture != "none"]
    if not panels:
        raise ValueError("the wall has no textured panels to tour (config world.wall.panels)")
    if passes < 1:
        raise ValueError(f"passes={passes} must be >= 1")
    order = sorted(panels, key=lambda p: p.center_m[0])
    pts, tex = [], []
    for k in range(passes):
        seq = order if k % 2 == 0 else order[::-1]
        dv = v_offset_m if k % 2 == 0 else -v_offset_m
        for p in seq:
            if abs(dv) > p.size_m[1] / 2 - 0.03:
                raise ValueError(f"v_offset_m={v_offset_m} puts the pad off panel {p.texture} "
                                 f"(height {p.size_m[1]} m)")
            pts.append((float(p.center_m[0]), float(p.center_m[1] + dv)))
            tex.append(p.texture)
    return tuple(pts), tuple(tex)


def _runs(mask: np.ndarray, t: np.ndarray, gap_s: float) -> list[tuple[int, int]]:
    """Index ranges [i0, i1] of True runs in ``mask``, bridging gaps shorter than ``gap_s``."""
    idx = np.flatnonzero(mask)
    if idx.size == 0:
        return []
    out = [[idx[0], idx[0]]]
    for i in idx[1:]:
        if t[i] - t[out[-1][1]] <= gap_s:
            out[-1][1] = i
        else:
            out.append([i, i])
    return [(int(a), int(b)) for a, b in out]


def _truth_labels(frames: dict, classes: Sequence[str], truth_classes: Sequence[str] = TEXTURE_CLASSES
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Per frame, the texture under the pad as an index into the model's ``classes`` (mapped by
    name from the simulator's ``truth_classes``), and the same with ``none`` where the pad does
    not touch."""
    truth_sim = np.asarray(frames["truth_texture"], int)
    missing = sorted({truth_classes[i] for i in set(truth_sim.tolist()) if i >= 0} - set(classes))
    if missing:
        raise ValueError(f"the wall has textures {missing} that the model's classes {list(classes)} do not include")
    remap = np.array([list(classes).index(c) if c in classes else -1 for c in truth_classes])
    truth = np.where(truth_sim >= 0, remap[np.maximum(truth_sim, 0)], -1)
    return truth, np.where(np.asarray(frames["truth_contact"], bool), truth, list(classes).index("none"))


def tour_metrics(frames: dict, classes: Sequence[str] = TEXTURE_CLASSES, min_contact_s: float = 1.0,
                 gap_s: float = 0.2, truth_classes: Sequence[str] = TEXTURE_CLASSES) -> dict:
    """Score a flight's per-frame record (``PushResult.frames`` with a texture model).

    ``frames["label"]`` indexes ``classes`` (the model's); ``frames["truth_texture"]`` indexes
    ``truth_classes`` (the simulator's ``TEXTURE_CLASSES``); truth is mapped onto the model's
    classes by name.

    Returns ``{"accuracy_per_step", "accuracy_post_contact", "time_to_correct_s_median",
    "time_to_correct_s", "classes", "confusion_matrix", "contacts": [{"texture", "t_start",
    "t_end", "label_end", "correct_end", "time_to_correct_s", "accuracy"}], "n_frames",
    "n_contact_frames"}``; definitions in the module docstring.
    """
    if "label" not in frames:
        raise ValueError("the flight ran without a texture model: no labels to score")
    t = np.asarray(frames["t"], float)
    truth, truth_all = _truth_labels(frames, classes, truth_classes)
    touching = np.asarray(frames["truth_contact"], bool)
    label = np.asarray(frames["label"], int)
    n = len(classes)
    cm = np.zeros((n, n), np.int64)
    np.add.at(cm, (truth_all, label), 1)
    right = label == truth_all
    contacts = []
    for i0, i1 in _runs(touching, t, gap_s):
        if t[i1] - t[i0] < min_contact_s:
            continue
        seg = slice(i0, i1 + 1)
        tid = int(np.bincount(truth[seg][touching[seg]]).argmax())
        ok = right[seg]
        # first frame from which the label stays right to the end of the contact (frames of a
        # bridged gap, not touching, do not count either way)
        wrong = np.flatnonzero((label[seg] != tid) & touching[seg])
        k = 0 if wrong.size == 0 else int(wrong[-1]) + 1
        ttc = float(t[i0 + k] - t[i0]) if k < ok.size else math.inf
        contacts.append({
            "texture": classes[tid], "t_start": float(t[i0]), "t_end": float(t[i1]),
            "label_end": classes[int(label[i1])], "correct_end": bool(label[i1] == tid),
            "time_to_correct_s": ttc, "accuracy": float(ok[touching[seg]].mean()),
        })
    ttcs = [c["time_to_correct_s"] for c in contacts]
    return {
        "accuracy_per_step": float(right[touching].mean()) if touching.any() else math.nan,
        "accuracy_post_contact": (float(np.mean([c["correct_end"] for c in contacts])) if contacts
                                  else math.nan),
        "time_to_correct_s_median": float(np.median(ttcs)) if ttcs else math.nan,
        "time_to_correct_s": ttcs,
        "classes": list(classes),
        "confusion_matrix": cm.tolist(),
        "contacts": contacts,
        "n_frames": int(t.size),
        "n_contact_frames": int(touching.sum()),
    }


def run_texture_tour(
    force_model: str | Path,
    texture_model,
    config: Config | None = None,
    seed: int = 0,
    push: PushConfig | None = None,
    passes: int = 2,
    log=None,
    estimator=None,
    snapshot_every: int = 0,
) -> tuple[dict, PushResult]:
    """Fly the tour once and score it.

    Parameters
    ----------
    force_model : path
        Tactile force model (the controller's force source is ``push.force_source``).
    texture_model : path or TextureRecognizer
        ``.onnx``/``.pt`` texture classifier, or a ready recogniser.
    push : PushConfig, optional
        Base flight settings (force reference, source, fusion); the contacts and the mission
        timing are the tour's (``TOUR_MISSION`` unless ``push.mission`` differs from the default).
    passes : int
        Contacts per panel.
    log, estimator, snapshot_every :
        As for :func:`aerotact.sim.push.fly_push`.

    Returns
    -------
    (summary, result)
        ``summary`` = :func:`tour_metrics` plus ``"expected"`` (the planned textures in order),
        ``"contacts_reached"``, ``"aborted"``, ``"abort_reason"``, ``"sim_s"``,
        ``"real_time_factor"``; ``result`` the flight.
    """
    cfg = config or Config()
    pts, tex = tour_contacts(cfg, passes)
    base = push or PushConfig()
    mission = TOUR_MISSION if base.mission == MissionConfig() else base.mission
    recognizer = load_texture_recognizer(texture_model) if isinstance(texture_model, (str, Path)) else texture_model
    p = replace(base, force_model=force_model, contacts_uv_m=pts, mission=mission)
    r = fly_push(p, cfg, seed=seed, estimator=estimator, texture=recognizer, log=log, snapshot_every=snapshot_every)
    summary = tour_metrics(r.frames, tuple(recognizer.classes))
    planned = len(pts)
    if summary["contacts"] and len(summary["contacts"]) < planned:
        # an aborted tour: the contacts it never made count as wrong
        summary["accuracy_post_contact"] = sum(c["correct_end"] for c in summary["contacts"]) / planned
    summary.update({
        "expected": list(tex),
        "contacts_reached": len(r.mission["contacts"]),
        "aborted": bool(r.mission["abort_reason"]),
        "abort_reason": r.mission["abort_reason"],
        "sim_s": float(r.data["t"][-1]) if len(r.data["t"]) else 0.0,
        "real_time_factor": r.metrics["real_time_factor"],
    })
    return summary, r


def plot_tour(result: PushResult, summary: dict, path: str | Path) -> Path:
    """Timeline of the tour: true texture and belief label per frame, the belief of the true
    texture, and the true push force; contacts shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f = result.frames
    classes = summary["classes"]
    t = f["t"]
    _, truth = _truth_labels(f, classes)
    fig, axes = plt.subplots(3, 1, figsize=(12, 7), sharex=True, constrained_layout=True,
                             gridspec_kw={"height_ratios": [2, 1, 1]})
    for ax in axes:
        for c in summary["contacts"]:
            ax.axvspan(c["t_start"], c["t_end"], color="tab:green" if c["correct_end"] else "tab:red", alpha=0.08)
    ax = axes[0]
    ax.step(t, truth, where="post", color="k", lw=2.0, label="true texture")
    ax.step(t, f["label"], where="post", color="tab:orange", lw=1.0, label="belief label")
    ax.set_yticks(range(len(classes)), classes)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"texture tour (seed {result.seed}): per-step accuracy {summary['accuracy_per_step']:.1%}, "
                 f"post-contact {summary['accuracy_post_contact']:.0%} of {len(summary['contacts'])} contacts")
    ax = axes[1]
    b_true = f["belief"][np.arange(len(t)), truth]
    ax.plot(t, np.where(f["truth_contact"], b_true, np.nan), color="tab:blue", lw=1)
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("belief of true\ntexture (in contact)")
    ax = axes[2]
    ax.plot(result.data["t"], result.data["push_true"], color="k", lw=0.8, label="true push")
    ax.plot(result.data["t"], result.data["push_used"], color="tab:orange", lw=0.6,
            label=f"measured ({result.push.force_source})")
    ax.axhline(result.push.force.F_ref_n, color="tab:red", ls="--", lw=0.8)
    ax.set_ylabel("push [N]")
    ax.set_xlabel("time [s]")
    ax.legend(loc="upper right", fontsize=8)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
