"""Measured tables rendered from the committed result files, at build time.

The pages hold no hand-copied measurement: a table is a directive naming the file a
command wrote, and a number in the prose is the role ``{result}`FILE:KEY``` (below).
A retyped number cannot go stale, and a result file that lacks a key, or a key that
names no value, fails the build (an error, whatever the flags).

- ``{validation-table} NAME``: ``docs/validation/NAME/summary.json`` of ``nacgen validate``,
  one row per scenario, the network on and off;
- ``{montecarlo-table} FOLDER``: the error percentiles of ``FOLDER/summary.json`` of
  ``nacgen montecarlo``;
- ``{margins-table} NAME``: ``docs/margins/NAME_nn.json`` and ``NAME_no-nn.json``, the
  output of ``nacgen margin --json`` with the network on and off.

The file names are relative to the repository root (the source folder of the build).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from docutils import nodes
from sphinx.errors import ExtensionError
from sphinx.util.docutils import SphinxDirective, SphinxRole

#: How every measured number is shown: three significant digits, as the commands' own
#: ``summary.md`` files show them.
DIGITS = ".3g"


def number(value: float | None, fmt: str = DIGITS, none: str = "-") -> str:
    """A measured value as shown in a table; ``None`` (not measured) is ``none``."""
    return none if value is None else format(value, fmt)


def load(srcdir: Path, name: str) -> Any:
    """The JSON of a result file, or an error that names it."""
    path = srcdir / name
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ExtensionError(f"result file {name}: {exc}") from exc


def lookup(data: Any, key: str, where: str) -> Any:
    """``a.b.c`` into nested objects; a list element is picked by ``field=value,...``
    (the one element whose fields match, compared as text, e.g. ``scenario=nominal,nn=true``)."""
    for part in key.split("."):
        if isinstance(data, list) and "=" in part:
            wanted = dict(item.split("=", 1) for item in part.split(","))
            found = [d for d in data
                     if all(json.dumps(d.get(k)).strip('"') == v for k, v in wanted.items())]
            if len(found) != 1:
                raise ExtensionError(f"{where}: {part!r} matches {len(found)} entries, not 1")
            data = found[0]
        elif isinstance(data, list) and part.isdigit() and int(part) < len(data):
            data = data[int(part)]
        elif isinstance(data, dict) and part in data:
            data = data[part]
        else:
            raise ExtensionError(f"{where}: no {part!r} in {key!r}")
    return data


def table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> nodes.table:
    """A docutils table with a header row."""
    group = nodes.tgroup(cols=len(header))
    group += [nodes.colspec(colwidth=1) for _ in header]

    def row(cells: Sequence[str]) -> nodes.row:
        out = nodes.row()
        for text in cells:
            entry = nodes.entry()
            entry += nodes.paragraph(text=text)
            out += entry
        return out

    head = nodes.thead()
    head += row(header)
    body = nodes.tbody()
    body += [row(cells) for cells in rows]
    group += [head, body]
    out = nodes.table(classes=["measured"])
    out += group
    return out


# --- validation ------------------------------------------------------------------------

VALIDATION_HEADER = ("scenario", "what differs", "NN on", "NN off", "NN on, hedged ref.",
                     "window", "limited %", "wrong side s", "healthy")


def healthy_text(run: dict) -> str:
    """``yes``, or ``no:`` and the reasons without their numbers (the part before ':')."""
    if run["healthy"]:
        return "yes"
    return "no: " + "; ".join(reason.split(": ", 1)[0] for reason in run["reasons"])


def validation_rows(runs: list[dict]) -> list[list[str]]:
    """One row per scenario of a ``nacgen validate`` summary: the network on and off."""
    by_key = {(r["scenario"], r["nn"]): r for r in runs}
    rows = []
    for name in dict.fromkeys(r["scenario"] for r in runs):
        on, off = by_key[(name, True)], by_key[(name, False)]
        limited = 100 * on["count_actuator_limited"] / on["steps"]
        rows.append([name, on["description"], number(on["rms_ideal_error"]),
                     number(off["rms_ideal_error"]), number(on["rms_error"]),
                     number(on["rms_ideal_error_window"]), format(limited, ".0f"),
                     number(on["wrong_side_s"]), healthy_text(on)])
    return rows


# --- Monte Carlo -----------------------------------------------------------------------

def montecarlo_rows(summary: dict) -> tuple[list[str], list[list[str]]]:
    """The percentiles of every error metric of a ``nacgen montecarlo`` summary."""
    header = [f"metric ({summary['unit']})", "p50", "p95", "p99", "max"]
    rows = [[name] + [number(summary["metrics"][name][q]) for q in ("p50", "p95", "p99", "max")]
            for name in summary["error_metrics"]]
    return header, rows


# --- margins ---------------------------------------------------------------------------

MARGINS_HEADER = ("", "delay margin (extra / total)", "gain margins", "runs")


def _failure(failure: dict | None, fmt: str) -> str:
    if failure is None:
        return ""
    return f" (fails at {format(failure['at'], fmt)}: {failure['reasons'][0]})"


def _gain_low(s: dict, key: str, range_: str) -> str:
    return f"none in {range_}" if s[key] is None else format(s[key], ".4g")


def margins_rows(on: dict, off: dict) -> list[list[str]]:
    """The margins of ``nacgen margin --json`` with the network on and off, and (network
    off) the linear loop's."""
    rows = []
    for label, s in (("network on", on), ("network off", off)):
        low_range = f"{s['gain_range'][0]:g}..1"
        delay = (f"{number(s['delay_margin_s'])} s / {number(s['total_delay_s'])} s"
                 + _failure(s["failures"]["delay"], ".4g"))
        gains = (f"{_gain_low(s, 'gain_margin_low', low_range)}"
                 f"{_failure(s['failures']['gain_low'], '.4g')} .. "
                 f"{number(s['gain_margin_high'], '.4g', 'none')}"
                 f"{_failure(s['failures']['gain_high'], '.4g')}")
        rows.append([label, delay, gains, str(s["runs"])])
    if "linear_delay_margin_s" in off:
        rows.append(["linear loop, network off",
                     f"{number(off['linear_delay_margin_s'], '.6g', 'none')} s "
                     f"(PM {off['linear_phase_margin_deg']:.4g} deg at "
                     f"{off['linear_crossover_rad_s']:.4g} rad/s); eigenvalues "
                     f"{number(off['linear_delay_margin_eig_s'], '.6g', 'none')} s",
                     f"{number(off['linear_gain_margin_low'], '.5g', 'none')} .. "
                     f"{number(off['linear_gain_margin_high'], '.5g', 'none')}", ""])
    return rows


# --- Sphinx ----------------------------------------------------------------------------

class _ResultDirective(SphinxDirective):
    required_arguments = 1
    render: Callable[..., nodes.Node]

    def data(self, name: str) -> Any:
        self.env.note_dependency(str(Path(self.env.srcdir) / name))
        return load(Path(self.env.srcdir), name)


class ValidationTable(_ResultDirective):
    def run(self) -> list[nodes.Node]:
        runs = self.data(f"docs/validation/{self.arguments[0]}/summary.json")
        return [table(VALIDATION_HEADER, validation_rows(runs))]


class MonteCarloTable(_ResultDirective):
    def run(self) -> list[nodes.Node]:
        header, rows = montecarlo_rows(self.data(f"{self.arguments[0]}/summary.json"))
        return [table(header, rows)]


class MarginsTable(_ResultDirective):
    def run(self) -> list[nodes.Node]:
        name = self.arguments[0]
        on = self.data(f"docs/margins/{name}_nn.json")
        off = self.data(f"docs/margins/{name}_no-nn.json")
        return [table(MARGINS_HEADER, margins_rows(on, off))]


class ResultRole(SphinxRole):
    """``{result}`FILE:KEY``` or ``{result}`FILE:KEY|FORMAT```: the value at KEY of the
    JSON result FILE (see :func:`lookup`), formatted with FORMAT (default ``.3g``; ``%``
    formats a fraction as a percentage with two decimals, ``d`` an integer)."""

    def run(self) -> tuple[list[nodes.Node], list[nodes.system_message]]:
        text, _, fmt = self.text.partition("|")
        name, _, key = text.partition(":")
        self.env.note_dependency(str(Path(self.env.srcdir) / name))
        value = lookup(load(Path(self.env.srcdir), name), key, f"{self.get_location()}")
        if fmt == "%":
            shown = format(100 * value, ".2f")
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            shown = format(value, fmt or DIGITS)
        else:
            shown = str(value)
        return [nodes.inline(text=shown, classes=["measured"])], []


def setup(app):
    app.add_directive("validation-table", ValidationTable)
    app.add_directive("montecarlo-table", MonteCarloTable)
    app.add_directive("margins-table", MarginsTable)
    app.add_role("result", ResultRole())
    return {"parallel_read_safe": True, "parallel_write_safe": True}
