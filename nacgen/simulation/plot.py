"""Figures of closed-loop runs (matplotlib, no display needed).

Labels and units come from the plant's signals (:class:`~nacgen.plant.model.Signal`).
A run's figure shows the output against the reference and the command, the
error the tables report (``y_rm - y``), the commanded and achieved input (the
achieved one drawn over the commanded one, so saturation shows), the network
output and the hedge, and the weight norms; samples with a status bit that
matters for health are marked, and a run that went non-finite is annotated
without stretching the axes.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.text  # noqa: E402
import numpy as np  # noqa: E402

from nacgen.controller.status import Status  # noqa: E402
from nacgen.fileio import write_file  # noqa: E402
from nacgen.outputs import png_bytes  # noqa: E402
from nacgen.plant.model import Signal  # noqa: E402
from nacgen.simulation.history import History  # noqa: E402

#: Status bits marked on a run's figure.
MARKED = (Status.INPUT_REJECTED, Status.UPDATE_REJECTED, Status.INVERSION_FALLBACK)


def _finite(x: np.ndarray) -> np.ndarray:
    """``x`` with non-finite entries as NaN (matplotlib leaves gaps, axes stay readable)."""
    x = np.asarray(x, dtype=float)
    return np.where(np.isfinite(x), x, np.nan)


#: An axis shows at most this many times its reference span (the command's, the applied
#: input's); a run that blows up beyond it is clipped and says how far it went.
READABLE = 100.0


def _keep_readable(ax, reference: np.ndarray, values: list[np.ndarray], what: str) -> None:
    """Limit ``ax`` to +-READABLE x max|reference| when ``values`` go beyond it, and say so
    (a diverging run would otherwise stretch the axis to 1e300 and flatten every curve)."""
    ref = np.asarray(reference, dtype=float)
    span = float(np.max(np.abs(ref[np.isfinite(ref)]), initial=0.0)) or 1.0
    data = np.concatenate([np.asarray(v, dtype=float).ravel() for v in values])
    data = data[np.isfinite(data)]
    peak = float(np.max(np.abs(data), initial=0.0))
    if peak > READABLE * span:
        ax.set_ylim(-READABLE * span, READABLE * span)
        ax.annotate(f"clipped: |{what}| reaches {peak:.3g}", (0.01, 0.05),
                    xycoords="axes fraction", fontsize=8, color="firebrick")


def _first_non_finite(h: History) -> float | None:
    bad = ~(np.isfinite(h.y) & np.isfinite(h.delta_c) & np.all(np.isfinite(h.diag), axis=1))
    return float(h.t[np.argmax(bad)]) if bad.any() else None


def _mark_status(ax, h: History, color: str) -> None:
    status = np.nan_to_num(h.diagnostic("status")).astype(np.int64)
    for k, bit in enumerate(MARKED):
        hits = h.t[(status & int(bit)) != 0]
        if hits.size:
            ax.plot(hits, np.zeros_like(hits), "|", color=color, ms=8 + 3 * k,
                    transform=ax.get_xaxis_transform(), label=f"{bit.key} ({hits.size})")


def _png(fig) -> bytes:
    data = png_bytes(fig, 90)
    plt.close(fig)
    return data


def plot_runs(runs: dict[str, History], path: str | Path, output: Signal, input_: Signal,
              title: str = "") -> Path:
    """Write :func:`render_runs` to ``path`` (atomically)."""
    return write_file(path, render_runs(runs, output, input_, title))


def render_runs(runs: dict[str, History], output: Signal, input_: Signal,
                title: str = "") -> bytes:
    """PNG of the output, error, input, v_ad and v_h, weight norms of one or more runs."""
    return _png(runs_figure(runs, output, input_, title))


def figure_texts(fig) -> list[str]:
    """Every text of a figure (labels, titles, legend entries, annotations)."""
    return [t.get_text() for t in fig.findobj(matplotlib.text.Text) if t.get_text()]


def close(fig) -> None:
    """Release a figure made by :func:`runs_figure`."""
    plt.close(fig)


def runs_figure(runs: dict[str, History], output: Signal, input_: Signal, title: str = ""):
    """The matplotlib Figure of :func:`render_runs`."""
    fig, axes = plt.subplots(5, 1, figsize=(9, 12), sharex=True)
    for i, (label, h) in enumerate(runs.items()):
        color = f"C{i}"
        y_rm = h.diagnostic("y_rm")
        axes[0].plot(h.t, _finite(output.shown(h.y)), color=color,
                     label=f"{output.name} ({label})")
        axes[0].plot(h.t, _finite(output.shown(y_rm)), color=color, ls="--",
                     label=f"y_rm ({label})")
        _mark_status(axes[0], h, color)
        axes[1].plot(h.t, _finite(output.shown(y_rm - h.y)), color=color,
                     label=f"y_rm - {output.name} ({label})")
        axes[2].plot(h.t, _finite(input_.shown(h.diagnostic("delta_c_unclipped"))),
                     color=color, ls="--", lw=0.8, label=f"inversion, before limits ({label})",
                     scaley=False)  # the axis is the command's: this may leave it
        axes[2].plot(h.t, _finite(input_.shown(h.delta_c)), color=color, lw=2.0, alpha=0.5,
                     label=f"commanded ({label})")
        axes[2].plot(h.t, _finite(input_.shown(h.delta_applied)), color=color, ls=":",
                     lw=1.2, label=f"achieved ({label})")
        axes[3].plot(h.t, _finite(h.diagnostic("v_ad")), color=color, label=f"v_ad ({label})")
        axes[3].plot(h.t, _finite(h.diagnostic("v_h")), color=color, ls=":",
                     label=f"v_h ({label})")
        axes[4].plot(h.t, _finite(h.w_norm), color=color, label=f"||W|| ({label})")
        axes[4].plot(h.t, _finite(h.v_norm), color=color, ls="--", label=f"||V|| ({label})")
        bad = _first_non_finite(h)
        if bad is not None:
            for ax in axes:
                ax.axvline(bad, color=color, lw=0.8, ls="-.")
            axes[0].annotate(f"{label}: non-finite from t = {bad:.3g} s", (bad, 0.9),
                             xycoords=("data", "axes fraction"), color=color, fontsize=8)
    first = next(iter(runs.values()))
    axes[0].plot(first.t, _finite(output.shown(first.y_c)), color="k", lw=0.8, label="y_c")
    command = output.shown(first.y_c)
    _keep_readable(axes[0], command, [output.shown(h.y) for h in runs.values()], "y")
    _keep_readable(axes[1], command, [output.shown(h.diagnostic("y_rm") - h.y)
                                      for h in runs.values()], "error")
    applied = np.concatenate([input_.shown(h.delta_applied) for h in runs.values()])
    _keep_readable(axes[2], applied, [input_.shown(h.delta_c) for h in runs.values()],
                   input_.name)
    axes[0].set_ylabel(output.label)
    axes[1].set_ylabel(f"error, {output.unit}" if output.unit else "error")
    axes[2].set_ylabel(input_.label)
    axes[3].set_ylabel("pseudo-control")
    axes[4].set_ylabel("weight norm")
    axes[4].set_xlabel("time, s")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=7, ncol=2)
    if title:
        axes[0].set_title(title)
    fig.tight_layout()
    return fig


def render_summary(rows: list[dict], output: Signal, title: str = "") -> bytes:
    """PNG of :func:`summary_figure`."""
    return _png(summary_figure(rows, output, title))


def summary_figure(rows: list[dict], output: Signal, title: str = ""):
    """Bar chart of rms(y_ideal - y) per scenario, NN on vs off (log scale): the error
    against the unhedged reference, which a hedge that moves the reference, a rejected step
    or a saturated output cannot hide; unhealthy runs hatched, non-finite ones marked."""
    names = list(dict.fromkeys(r["scenario"] for r in rows))
    value = {(r["scenario"], r["nn"]): r["rms_ideal_error"] for r in rows}
    healthy = {(r["scenario"], r["nn"]): r.get("healthy", True) for r in rows}
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(10, 4.5))
    finite_values = [v for v in value.values() if v is not None and np.isfinite(v) and v > 0]
    top = max(finite_values, default=1.0)
    for offset, nn, label in ((-0.2, True, "NN on"), (0.2, False, "NN off")):
        heights = [value.get((n, nn)) for n in names]
        shown = [h if h is not None and np.isfinite(h) else np.nan for h in heights]
        bars = ax.bar(x + offset, shown, width=0.4, label=label)
        for bar, n in zip(bars, names, strict=True):
            if not healthy.get((n, nn), True):
                bar.set_hatch("//")
                bar.set_edgecolor("firebrick")
        for xi, h in zip(x, heights, strict=True):
            if h is not None and not np.isfinite(h):
                ax.annotate("non-finite", (xi + offset, top), ha="center", fontsize=7,
                            rotation=90, color="red")
    if not all(healthy.values()):
        ax.bar([np.nan], [np.nan], color="white", edgecolor="firebrick", hatch="//",
               label="unhealthy")
    ax.set_xticks(x, names, rotation=30, ha="right")
    if finite_values:
        ax.set_yscale("log")
    unit = f", {output.unit}" if output.unit else ""
    ax.set_ylabel(f"rms(y_ideal - {output.name}){unit}")
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend()
    if title:
        ax.set_title(title)
    fig.tight_layout()
    return fig
