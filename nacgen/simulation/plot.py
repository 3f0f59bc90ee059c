"""Figures of closed-loop runs (matplotlib, no display needed)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from nacgen.simulation.closed_loop import History  # noqa: E402


def plot_runs(runs: dict[str, History], path: str | Path, title: str = "") -> Path:
    """theta, y_rm, y_c; delta_c; v_ad and v_h; ||W||, ||V|| of one or more runs."""
    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
    deg = 180.0 / math.pi
    for i, (label, h) in enumerate(runs.items()):
        color = f"C{i}"
        axes[0].plot(h.t, h.y * deg, color=color, label=f"theta ({label})")
        axes[0].plot(h.t, h.diagnostic("y_rm") * deg, color=color, ls="--",
                     label=f"y_rm ({label})")
        axes[1].plot(h.t, h.delta_c * deg, color=color, label=f"delta_c ({label})")
        if (h.delta_applied != h.delta_c).any():
            axes[1].plot(h.t, h.delta_applied * deg, color=color, ls=":",
                         label=f"achieved ({label})")
        axes[2].plot(h.t, h.diagnostic("v_ad"), color=color, label=f"v_ad ({label})")
        axes[2].plot(h.t, h.diagnostic("v_h"), color=color, ls=":", label=f"v_h ({label})")
        axes[3].plot(h.t, h.w_norm, color=color, label=f"||W|| ({label})")
        axes[3].plot(h.t, h.v_norm, color=color, ls="--", label=f"||V|| ({label})")
    first = next(iter(runs.values()))
    axes[0].plot(first.t, first.y_c * deg, color="k", lw=0.8, label="y_c")
    axes[0].set_ylabel("pitch, deg")
    axes[1].set_ylabel("delta_c, deg")
    axes[2].set_ylabel("pseudo-control")
    axes[3].set_ylabel("weight norm")
    axes[3].set_xlabel("time, s")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=7, ncol=2)
    if title:
        axes[0].set_title(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def plot_summary(rows: list[dict], path: str | Path, title: str = "") -> Path:
    """Bar chart of rms tracking error per scenario: NN on vs off (log scale)."""
    import numpy as np

    names = list(dict.fromkeys(r["scenario"] for r in rows))
    value = {(r["scenario"], r["nn"]): r["rms_error_deg"] for r in rows}
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(10, 4.5))
    for offset, nn, label in ((-0.2, True, "NN on"), (0.2, False, "NN off")):
        ax.bar(x + offset, [value.get((n, nn), np.nan) for n in names], width=0.4, label=label)
    ax.set_xticks(x, names, rotation=30, ha="right")
    if any(v > 0 for v in value.values()):
        ax.set_yscale("log")
    ax.set_ylabel("rms(y_rm - theta), deg")
    ax.axhline(1.0, color="k", lw=0.8, ls="--", label="1 deg")
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend()
    if title:
        ax.set_title(title + " (limits-*: tight actuator limits, hedging on vs off)")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
