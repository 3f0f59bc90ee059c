"""Campaign figures on matplotlib's Agg canvas (no pyplot state): histograms, scatter plots."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.ticker import MaxNLocator, NullLocator

from nacgen.montecarlo.summary import SCATTER_METRICS, Table
from nacgen.outputs import png_bytes


def _canvas(width: float, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    return fig


def _values(table: Table, name: str) -> np.ndarray:
    return np.asarray([float(v) for v in table.column(name)], dtype=float)


def _label(name: str, unit: str, errors: tuple[str, ...]) -> str:
    return f"{name} ({unit})" if unit and name in errors else name


def histograms(table: Table, errors: tuple[str, ...], unit: str) -> bytes:
    """Histograms of the error metrics (log counts; unhealthy runs overlaid in red)."""
    cols = min(3, max(1, len(errors)))
    rows = math.ceil(len(errors) / cols)
    fig = _canvas(3.6 * cols, 2.8 * rows)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.14, top=0.94, wspace=0.3, hspace=0.5)
    healthy = np.asarray([bool(v) for v in table.column("healthy")])
    for k, name in enumerate(errors):
        ax = fig.add_subplot(rows, cols, k + 1)
        v = _values(table, name)
        ok = np.isfinite(v)
        bins = np.histogram_bin_edges(v[ok], bins=40) if ok.any() else 10
        ax.hist(v[ok], bins=bins, color="tab:blue", label="all runs")
        if (ok & ~healthy).any():
            ax.hist(v[ok & ~healthy], bins=bins, color="tab:red", label="unhealthy")
        ax.legend(fontsize=7)
        ax.set_yscale("log")  # the tail is what a campaign is for
        ax.yaxis.set_minor_locator(NullLocator())  # (minor log ticks cost most of the drawing)
        ax.set_xlabel(_label(name, unit, errors), fontsize=8)
        ax.set_ylabel("runs", fontsize=8)
        ax.tick_params(labelsize=7)
    fig.suptitle(f"{len(table.rows)} runs", fontsize=9)
    return png_bytes(fig, 90)


def scatter_matrix(table: Table, metrics: tuple[str, ...], errors: tuple[str, ...],
                   unit: str) -> bytes:
    """Every metric (rows) against every sampled quantity (columns); unhealthy runs red x.

    Shared axes per row and column: one tick computation per row and column.
    """
    n_rows, n_cols = len(metrics), len(table.sampled)
    width, height = 1.9 * n_cols + 1.3, 1.25 * n_rows + 0.6
    fig = _canvas(width, height)
    fig.subplots_adjust(left=1.3 / width, right=0.99, top=1 - 0.1 / height,
                        bottom=0.5 / height, wspace=0.08, hspace=0.08)
    axes = fig.subplots(n_rows, n_cols, sharex="col", sharey="row", squeeze=False)
    healthy = np.asarray([bool(v) for v in table.column("healthy")])
    xs = {name: _values(table, name) for name in table.sampled}
    for ax in (*axes[0], *axes[:, 0]):  # shared per column and row: few ticks, drawn fast
        ax.xaxis.set_major_locator(MaxNLocator(3))
        ax.yaxis.set_major_locator(MaxNLocator(3))
    for i, metric in enumerate(metrics):
        y = _values(table, metric)
        for j, name in enumerate(table.sampled):
            ax = axes[i][j]
            # Line2D markers draw several times faster than scatter's PathCollection.
            ax.plot(xs[name][healthy], y[healthy], ls="none", marker=".", ms=1.5, mew=0,
                    color="tab:blue", rasterized=True)
            if (~healthy).any():
                ax.plot(xs[name][~healthy], y[~healthy], ls="none", marker="x", ms=3, mew=0.7,
                        color="tab:red", rasterized=True)
            ax.tick_params(labelsize=6, length=2)
            if j == 0:
                ax.set_ylabel(_label(metric, unit, errors), fontsize=6)
            if i == n_rows - 1:
                ax.set_xlabel(name, fontsize=7)
    return png_bytes(fig, 80)


def render(table: Table, errors: tuple[str, ...], unit: str) -> dict[str, bytes]:
    """Every figure: ``histograms.png`` and ``scatter.png`` (name -> PNG bytes)."""
    out = {}
    if errors and table.rows:
        out["histograms.png"] = histograms(table, errors, unit)
    numeric = table.numeric_metrics()
    metrics = tuple(m for m in SCATTER_METRICS if m in numeric and len(set(table.column(m))) > 1)
    if table.sampled and metrics:  # constant ones (no time at the bound) left out
        out["scatter.png"] = scatter_matrix(table, metrics, errors, unit)
    return out
