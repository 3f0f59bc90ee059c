"""The campaign summary: healthy fraction with its interval, metric percentiles, worst runs."""

from __future__ import annotations

import functools
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from nacgen.montecarlo.stats import clopper_pearson, describe
from nacgen.montecarlo.task import Scalar

#: Error metrics (in the output's unit shown): histogrammed; the worst runs rank by RANK_BY.
ERROR_METRICS = ("rms_error", "max_error", "rms_ideal_error", "max_ideal_error",
                 "rms_command_error")
#: Metrics plotted against every sampled quantity (the status counts are in the summary).
SCATTER_METRICS = (*ERROR_METRICS, "max_abs_delta_c", "max_norm_W", "max_norm_V",
                   "time_at_weight_bound_s")
RANK_BY = "rms_ideal_error"
N_WORST = 10
CONFIDENCE = 0.95


@dataclass(frozen=True)
class Table:
    """The merged table with its column roles."""

    columns: tuple[str, ...]
    rows: list[list[Scalar]]
    sampled: tuple[str, ...]

    @property
    def metrics(self) -> tuple[str, ...]:
        """Columns that are neither the index, sampled, healthy nor reasons."""
        skip = {"index", "healthy", "reasons", *self.sampled}
        return tuple(c for c in self.columns if c not in skip)

    @functools.cached_property
    def _by_name(self) -> dict[str, list[Scalar]]:
        if not self.rows:
            return {name: [] for name in self.columns}
        return dict(zip(self.columns, map(list, zip(*self.rows, strict=True)), strict=True))

    def column(self, name: str) -> list[Scalar]:
        """All values of one column."""
        return self._by_name[name]

    def numeric_metrics(self) -> tuple[str, ...]:
        """Metrics whose values are all ints or floats (not bools)."""
        return tuple(m for m in self.metrics if all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in self.column(m)))

    def bool_metrics(self) -> tuple[str, ...]:
        """Metrics whose values are all bools (``finite``)."""
        return tuple(m for m in self.metrics
                     if all(isinstance(v, bool) for v in self.column(m)))


def reason_kind(reason: str) -> str:
    """A reason with its numbers replaced by N, to count reasons of one kind together."""
    return re.sub(r"\d+(\.\d+)?(e[-+]?\d+)?", "N", reason.strip())


def worst_runs(table: Table, rank_by: str, n: int) -> list[dict[str, Scalar]]:
    """The ``n`` worst runs: unhealthy first, then by ``rank_by`` descending (NaN worst)."""
    healthy, ranked = table.column("healthy"), table.column(rank_by)

    def key(i: int):
        value = float(ranked[i])
        return (bool(healthy[i]), -(value if value == value else float("inf")), i)

    return [dict(zip(table.columns, table.rows[i], strict=True))
            for i in sorted(range(len(table.rows)), key=key)[:n]]


def summarise(table: Table, model: Sequence[str], unit: str) -> dict[str, Any]:
    """The ``summary.json`` record of a campaign's table.

    Raises
    ------
    ValueError
        An error metric holds a value that is not a number (a chunk edited by hand).
    """
    numeric = table.numeric_metrics()
    for m in ERROR_METRICS:
        if m in table.columns and m not in numeric:
            raise ValueError(f"{m} holds a value that is not a number")
    n = len(table.rows)
    k = sum(bool(v) for v in table.column("healthy"))
    lower, upper = clopper_pearson(k, n, CONFIDENCE)
    reasons: dict[str, int] = {}
    for text in table.column("reasons"):
        for reason in filter(None, str(text).split("; ")):
            reasons[reason_kind(reason)] = reasons.get(reason_kind(reason), 0) + 1
    return {
        "runs": n, "healthy": k, "healthy_fraction": k / n,
        "healthy_interval": {"method": "clopper-pearson", "confidence": CONFIDENCE,
                             "lower": lower, "upper": upper},
        "model": list(model), "sampled": list(table.sampled), "unit": unit,
        "error_metrics": [m for m in ERROR_METRICS if m in table.columns], "rank_by": RANK_BY,
        "metrics": {m: describe([float(v) for v in table.column(m)])
                    for m in numeric},
        "flag_fractions": {m: sum(table.column(m)) / n for m in table.bool_metrics()},
        "unhealthy_reasons": reasons,
        "worst_runs": worst_runs(table, RANK_BY, N_WORST),
    }


def _fmt(value: Any) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def markdown(summary: dict[str, Any], design: str, out: str, figures: Sequence[str] = ()
             ) -> str:
    """The ``summary.md`` text of a summary record."""
    ci, unit = summary["healthy_interval"], summary["unit"]
    lines = [f"# Monte Carlo campaign: {design}", "",
             f"- runs: {summary['runs']}, healthy: {summary['healthy']} "
             f"({100 * summary['healthy_fraction']:.2f} %)",
             f"- {100 * ci['confidence']:.0f} % Clopper-Pearson interval of the healthy "
             f"fraction: [{ci['lower']:.4f}, {ci['upper']:.4f}]",
             *(f"- {line}" for line in summary["model"]), ""]
    flags = {k: v for k, v in summary["flag_fractions"].items() if k != "finite"}
    if flags:
        lines += ["Flags (share of the runs): " + "; ".join(
            f"{k} {100 * v:.2f} %" for k, v in flags.items()), ""]
    if summary["unhealthy_reasons"]:
        lines += ["Unhealthy reasons (runs): " + "; ".join(
            f"{k} ({v})" for k, v in summary["unhealthy_reasons"].items()), ""]
    lines += [f"Errors in {unit or 'the output unit'}.", "",
              "| metric | p50 | p95 | p99 | max | non-finite |", "|---|---|---|---|---|---|"]
    for name, d in summary["metrics"].items():
        lines.append(f"| {name} | {_fmt(d['p50'])} | {_fmt(d['p95'])} | {_fmt(d['p99'])} | "
                     f"{_fmt(d['max'])} | {d['n_nonfinite']} |")
    keys = ["index", *summary["sampled"], summary["rank_by"], "healthy", "reasons"]
    lines += ["", f"## Worst runs (unhealthy first, then by {summary['rank_by']})", "",
              f"Replay one: `nacgen simulate {design} --case {out}:INDEX`.", "",
              "| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(_fmt(r[k]) for k in keys) + " |"
              for r in summary["worst_runs"]]
    if figures:
        lines += ["", "## Figures", ""] + [f"![{f}]({f})" for f in figures]
    return "\n".join(lines) + "\n"
