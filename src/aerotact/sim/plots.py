"""Figures of a flight (matplotlib, Agg backend; no display needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["plot_tracking"]


def plot_tracking(data: dict, path: str | Path, title: str = "") -> None:
    """Position and attitude tracking, tracking error and rotor thrusts, to a PNG.

    Parameters
    ----------
    data : dict of arrays
        A flight recording (``t``, ``p``, ``p_ref``, ``rpy``, ``rpy_ref``, ``thrust_cmd``).
    path : path of the PNG to write
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = data["t"]
    fig, axes = plt.subplots(2, 2, figsize=(12, 7.5), sharex=True, constrained_layout=True)
    colors = ("tab:red", "tab:green", "tab:blue")
    ax = axes[0, 0]
    for i, (c, n) in enumerate(zip(colors, "xyz")):
        ax.plot(t, data["p"][:, i], color=c, label=f"{n}")
        ax.plot(t, data["p_ref"][:, i], color=c, ls="--", lw=1, alpha=0.8)
    ax.set_ylabel("position [m]")
    ax.set_title("position (solid) and reference (dashed)")
    ax.legend(loc="best", ncol=3, fontsize=8)
    ax = axes[0, 1]
    for i, (c, n) in enumerate(zip(colors, ("roll", "pitch", "yaw"))):
        ax.plot(t, np.degrees(data["rpy"][:, i]), color=c, label=n)
        ax.plot(t, np.degrees(data["rpy_ref"][:, i]), color=c, ls="--", lw=1, alpha=0.8)
    ax.set_ylabel("attitude [deg]")
    ax.set_title("attitude (solid) and reference (dashed)")
    ax.legend(loc="best", ncol=3, fontsize=8)
    ax = axes[1, 0]
    err_mm = 1000 * np.linalg.norm(data["p"] - data["p_ref"], axis=1)
    ax.semilogy(t, np.maximum(err_mm, 1e-3), color="k", lw=1, label="|p - p_ref|")
    ax.semilogy(t, np.maximum(np.degrees(data["att_err"]), 1e-4), color="tab:purple", lw=1,
                label="attitude error [deg]")
    ax.set_ylabel("error [mm] / [deg]")
    ax.set_xlabel("time [s]")
    ax.set_title("tracking error")
    ax.legend(loc="best", fontsize=8)
    ax = axes[1, 1]
    ax.plot(t, data["thrust_cmd"], lw=1)
    sat = data["saturated"] > 0.5
    if np.any(sat):
        ax.fill_between(t, 0, 1, where=sat, transform=ax.get_xaxis_transform(), color="tab:red",
                        alpha=0.15, label="allocation saturated")
        ax.legend(loc="best", fontsize=8)
    ax.set_ylabel("rotor thrust [N]")
    ax.set_xlabel("time [s]")
    ax.set_title("commanded rotor thrusts")
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=110)
    plt.close(fig)
