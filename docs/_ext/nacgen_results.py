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
  output of ``nacgen margin --json`` with the network on and off;
- ``{target-table} FOLDER``: one column per ``FOLDER/MCU-PRECISION.json`` of
  ``nacgen target --mcu MCU --precision PRECISION --json`` (and the ``--exact`` run's
  ``MCU-PRECISION-exact.json`` where there is one): sizes, stack, PIL, instructions;
- ``{options-table} FILE``: ``benchmarks/options.json`` of ``benchmarks/bench_options.py``,
  the instructions per step of each extension of docs/extensions.md.

The file names are relative to the repository root (the source folder of the build).
"""

from __future__ import annotations

import json
import re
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
    (the one element whose fields match, compared as text, e.g. ``scenario=nominal,nn=true``).
    A dot between two digits is part of a name (``scenario=delay-0.06``), not a step, and
    so is a dot of a key that has one (``worst_runs.0.plant.M_q``: the longest key that
    matches is taken)."""
    parts = re.split(r"(?<!\d)\.|\.(?!\d)", key)
    while parts:
        part = parts.pop(0)
        if isinstance(data, dict):
            longer = [n for n in range(len(parts), 0, -1)
                      if ".".join([part, *parts[:n]]) in data]
            if longer:
                part = ".".join([part, *parts[:longer[0]]])
                del parts[:longer[0]]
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


# --- target ----------------------------------------------------------------------------

#: The columns of a target table, in this order, where their file exists.
TARGET_RUNS = (("cortex-m4f", "float"), ("cortex-m4f", "double"), ("cortex-m7", "float"),
               ("cortex-m7", "double"))


def _sizes(sizes: dict) -> str:
    return " / ".join(str(sizes[k]) for k in ("text", "rodata", "data", "bss"))


def _per_output(values: dict, fmt: str) -> str:
    return " / ".join(format(values[k], fmt) for k in ("delta_c", "diag", "state"))


def _symbols(names: list[str]) -> str:
    """The routines a report lists: their names, or how many when they are more than four."""
    return ", ".join(names) if len(names) <= 4 else f"{len(names)} routines"


def _bit_for_bit(report: dict) -> str:
    if report["pil_bit_identical"]:
        return "yes"
    return (f"no: {report['pil_differing_samples']} of {report['pil_samples']} samples "
            f"differ, from sample {report['pil_first_differing_sample']}")


def _instructions(report: dict) -> str:
    detail = report.get("instructions_per_step_detail")
    if report["instructions_per_step"] is None or not detail:
        return f"not measured ({report.get('instructions_note', '')})"
    if detail["min"] == detail["max"]:
        return str(detail["mean"])
    return f"{detail['mean']} ({detail['min']}-{detail['max']})"


def target_rows(reports: dict[tuple[str, str], dict],
                exact: dict[tuple[str, str], dict]) -> tuple[list[str], list[list[str]]]:
    """The rows of ``nacgen target --json`` reports, one column per (mcu, precision);
    ``exact`` holds the ``--exact`` runs' reports where there are some."""
    keys = [k for k in TARGET_RUNS if k in reports] + sorted(set(reports) - set(TARGET_RUNS))
    header = [""] + [f"{mcu} {precision}" for mcu, precision in keys]
    rows: list[tuple[str, Callable[[dict], str]]] = [
        ("controller objects, text / rodata / data / bss (B)",
         lambda r: " / ".join(str(r[f"{k}_bytes"]) for k in ("text", "rodata", "data", "bss"))),
        ("firmware image, text / rodata / data / bss (B)", lambda r: _sizes(r["image"])),
        ("double routines linked", lambda r: _symbols(r["double_symbols"])),
        ("maths routines linked", lambda r: ", ".join(r["maths_symbols"]) or "none"),
        ("stack, static bound / measured (B)",
         lambda r: f"{r['stack_bytes']} / {r['stack']['measured_bytes']}"),
        ("PIL samples", lambda r: str(r["pil_samples"])),
        ("PIL max abs diff, delta_c / diag / state",
         lambda r: _per_output(r["pil_max_abs_diff_per_output"], ".2g")),
        ("the same in eps of each entry's scale (the verdict)",
         lambda r: _per_output(r["pil_max_eps_of_scale"], ".2g")),
        ("the tolerance, eps of each entry's scale", lambda r: number(r["pil_bound_eps"])),
        ("in eps of each output's own range (nacgen 0.2's measure)",
         lambda r: _per_output(r["pil_max_eps_of_range"], ".2g")),
        ("bit for bit", _bit_for_bit),
        ("instructions per step, mean (min-max)", _instructions),
    ]
    out = [[label] + [cell(reports[k]) for k in keys] for label, cell in rows]
    if exact:
        out.insert(-1, ["bit for bit with --exact"]
                   + [("yes" if exact[k]["pil_bit_identical"] else "no") if k in exact else ""
                      for k in keys])
    return header, out


OPTIONS_HEADER = ("option", "instructions a step", "SX instructions", "state")


def options_rows(record: dict) -> list[list[str]]:
    """The rows of ``benchmarks/options.json`` (``benchmarks/bench_options.py``): each
    option's instructions per step (its change against the committed design), CasADi's
    instruction count and the state size."""
    rows = []
    for row in record["options"]:
        over = row.get("over_committed")
        change = f" ({100 * over:+.1f} %)" if over is not None and row["keys"] else ""
        rows.append([row["option"], number(row["instructions_per_step"], ".0f") + change,
                     str(row["n_instructions"]), str(row["state"])])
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


class TargetTable(_ResultDirective):
    def run(self) -> list[nodes.Node]:
        folder = Path(self.env.srcdir) / self.arguments[0]
        reports, exact = {}, {}
        for path in sorted(folder.glob("*.json")):
            stem = path.stem.removesuffix("-exact")
            mcu, _, precision = stem.rpartition("-")
            data = self.data(path.relative_to(self.env.srcdir).as_posix())
            (exact if stem != path.stem else reports)[(mcu, precision)] = data
        if not reports:
            raise ExtensionError(f"{self.get_location()}: no target report in {folder.name}")
        header, rows = target_rows(reports, exact)
        return [table(header, rows)]


class ResultRole(SphinxRole):
    """``{result}`FILE:KEY``` or ``{result}`FILE:KEY|FORMAT```: the value at KEY of the
    JSON result FILE (see :func:`lookup`), formatted with FORMAT (default ``.3g``; ``%``
    formats a fraction as a percentage with two decimals, ``d`` an integer; ``.3g*1000``
    shows the value times 1000, e.g. seconds as milliseconds); a list is
    shown comma-separated (``none`` when empty), a boolean as ``yes`` or ``no``."""

    def run(self) -> tuple[list[nodes.Node], list[nodes.system_message]]:
        text, _, fmt = self.text.partition("|")
        fmt, _, scale = fmt.partition("*")
        name, _, key = text.partition(":")
        self.env.note_dependency(str(Path(self.env.srcdir) / name))
        value = lookup(load(Path(self.env.srcdir), name), key, f"{self.get_location()}")
        if scale:
            value = value * float(scale)
        if fmt == "%":
            shown = format(100 * value, ".2f")
        elif isinstance(value, bool):
            shown = "yes" if value else "no"
        elif isinstance(value, list):
            shown = ", ".join(map(str, value)) or "none"
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            shown = format(value, fmt or DIGITS)
        else:
            shown = str(value)
        return [nodes.inline(text=shown, classes=["measured"])], []


class OptionsTable(_ResultDirective):
    def run(self) -> list[nodes.Node]:
        return [table(OPTIONS_HEADER, options_rows(self.data(self.arguments[0])))]


def setup(app):
    app.add_directive("validation-table", ValidationTable)
    app.add_directive("montecarlo-table", MonteCarloTable)
    app.add_directive("margins-table", MarginsTable)
    app.add_directive("target-table", TargetTable)
    app.add_directive("options-table", OptionsTable)
    app.add_role("result", ResultRole())
    return {"parallel_read_safe": True, "parallel_write_safe": True}
