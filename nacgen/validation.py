"""The validation campaign: every scenario of the library, NN on and off, with figures.

``validate(design, out_dir)`` runs each scenario of
the design's scenario library with the network on and off,
all in compiled code (the generated closed-loop driver, one C call for all
runs of equal length), and writes into ``out_dir``:

* ``<scenario>.png`` - y, y_rm, y_c, the error, delta_c, v_ad, v_h, ||W||, ||V||;
* ``summary.png`` - rms tracking error of every run, NN on/off, hedging on/off;
* ``summary.json`` - a list of ``simulate --json`` objects (with ``nn``, ``hedging``), each
  with its scenario's one-line ``description``;
* ``summary.md`` - the same as a table.

A design generated in float (``[codegen] precision = "float"``) runs the campaign
in its float C, and again in double C (a fresh generation): each row then has
``float_vs_double_rms_error_diff``, the float run's ``rms_error`` minus the double's.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace
from pathlib import Path

from nacgen import pipeline
from nacgen.errors import NacgenWarning
from nacgen.fileio import json_text, write_folder
from nacgen.outputs import VALIDATION, claim_folder
from nacgen.progress import progress_bar
from nacgen.simulation.metrics import NETWORK_WORSE, network_excess, scored_error
from nacgen.simulation.plot import render_runs, render_summary
from nacgen.simulation.scenarios import Scenario

COLUMNS = ("scenario", "description", "nn", "hedging", "rms_error", "max_error", "rms_ideal_error",
           "rms_ideal_error_window", "rms_command_error", "late_early_ratio", "wrong_side_s",
           "lost_reference", "network_worse", "max_abs_delta_c", "max_abs_W", "max_abs_V",
           "time_at_weight_bound_s", "healthy",
           "count_input_rejected", "count_update_rejected", "count_actuator_limited",
           "count_inversion_fallback", "count_state_reset")
#: Columns in the output's unit shown.
ERROR_COLUMNS = ("rms_error", "max_error", "rms_ideal_error", "rms_ideal_error_window",
                 "rms_command_error", "float_vs_double_rms_error_diff")
#: The extra column of a float design.
FLOAT_COLUMN = "float_vs_double_rms_error_diff"


def runs(scenarios: dict[str, Scenario], duration: float | None = None) -> list[Scenario]:
    """The campaign's runs: each scenario with the network on, then off."""
    out = []
    for scenario in scenarios.values():
        if duration is not None:
            scenario = replace(scenario, duration=min(duration, scenario.duration))
        out += [scenario, replace(scenario, nn=False)]
    return out


def markdown(rows: list[dict], unit: str = "") -> str:
    """The summary rows as a Markdown table (errors in ``unit``, the output's unit shown)."""
    def cell(v):
        if v is None:
            return "-"
        return f"{v:.3g}" if isinstance(v, float) else str(v).replace("|", "\\|")
    columns = COLUMNS + ((FLOAT_COLUMN,) if rows and FLOAT_COLUMN in rows[0] else ())
    heads = [f"{c} ({unit})" if unit and c in ERROR_COLUMNS else c for c in columns]
    lines = ["| " + " | ".join(heads) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(cell(r[c]) for c in columns) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def validate(design, out_dir: str | Path, duration: float | None = None,
             progress: bool = True, generated: str | Path | None = None,
             force: bool = False) -> list[dict]:
    """Run the campaign on ``design`` (a PreparedDesign) and write its files to ``out_dir``.

    The folder is replaced as a whole (:func:`nacgen.fileio.write_folder`), so a
    failed or interrupted campaign leaves the previous results, never partial ones.
    ``out_dir`` is checked (and locked) before the first run: anything but a
    validation folder nacgen wrote is refused, unless ``force``.

    Raises
    ------
    GenerationError
        ``out_dir`` may not be written (:func:`nacgen.outputs.claim_folder`).
    """
    with claim_folder(out_dir, VALIDATION, force):
        return _validate(design, out_dir, duration, progress, generated, force)


def _validate(design, out_dir, duration, progress, generated, force) -> list[dict]:
    runner = pipeline.c_runner(design, pipeline.drivers(design, generated))
    plan = runs(design.scenarios, duration)
    rows, histories = [], {}
    bar = progress_bar(len(plan), "runs", enabled=progress)
    # one C call per scenario pair (NN on and off), so the bar moves as the work does
    for i in range(0, len(plan), 2):
        bar.set_postfix_str(plan[i].name)
        for scenario, (history, summary) in zip(
                plan[i:i + 2], pipeline.run(design, runner, plan[i:i + 2]), strict=True):
            rows.append({"scenario": scenario.name, "description": scenario.description,
                         **summary})
            label = "NN on" if scenario.nn else "NN off"
            histories.setdefault(scenario.name, {})[label] = history
        bar.update(len(plan[i:i + 2]))
    judge_network(design.scenarios, rows)
    if design.precision != "double":
        double = pipeline.run(design, pipeline.c_runner(design, pipeline.fresh_drivers(
            design, "double")), plan)
        for row, (_, reference) in zip(rows, double, strict=True):
            row[FLOAT_COLUMN] = row["rms_error"] - reference["rms_error"]
    bar.set_postfix_str("plots")
    bar.close()
    files = {f"{name}.png": render_runs(by_nn, design.output, design.plant.input_signal,
                                        title=f"{design.spec.name}: {name} - "
                                        f"{design.scenarios[name].description}")
             for name, by_nn in histories.items()}
    files["summary.png"] = render_summary(rows, design.output,
                                          title=f"{design.spec.name}: validation")
    files["summary.json"] = json_text(rows, indent=1) + "\n"
    note = hedging_check(design, runner)
    if note:
        warnings.warn(note, NacgenWarning, stacklevel=2)
    files["summary.md"] = markdown(rows, design.output.unit) + (f"\nNote: {note}.\n" if note
                                                                 else "")
    write_folder(out_dir, files, VALIDATION, force)
    return rows


def judge_network(scenarios: dict[str, Scenario], rows: list[dict]) -> None:
    """Mark each run with the network whose scored error is more than
    :data:`~nacgen.simulation.metrics.NETWORK_WORSE` above the same scenario's run without
    it (:func:`~nacgen.simulation.metrics.network_excess`, which ignores differences
    within a hundredth of the command): ``network_worse`` True, a reason, unhealthy. Rows
    without the network get ``network_worse`` False."""
    off = {r["scenario"]: r for r in rows if not r["nn"]}
    for row in rows:
        row["network_worse"] = False
        other = off.get(row["scenario"])
        if not row["nn"] or other is None:
            continue
        scenario = scenarios[row["scenario"]]
        on_error, off_error = scored_error(row, scenario), scored_error(other, scenario)
        if network_excess(row, other, scenario) > NETWORK_WORSE:
            row["network_worse"] = True
            row["healthy"] = False
            row["reasons"] = [*row["reasons"], f"network worse than without it: "
                              f"{on_error:.3g} against {off_error:.3g} "
                              f"(more than {100 * NETWORK_WORSE:g} % above)"]


#: The network makes a hedging-off nominal run "diverge" when its ideal error is this many
#: times that of the same run without the network (or the run is not healthy).
HEDGING_FACTOR = 3.0


def hedging_check(design, runner) -> str | None:
    """A warning when the design is stable only with hedging: the nominal scenario with the
    hedge off, the network on, is unhealthy or far worse than without the network."""
    nominal = replace(design.scenario("nominal"), hedging=False)
    (_, on), (_, off) = pipeline.run(design, runner, [nominal, replace(nominal, nn=False)])
    worse = on["rms_ideal_error"] > HEDGING_FACTOR * off["rms_ideal_error"]
    if on["healthy"] and not worse:
        return None
    unit = f" {design.output.unit}" if design.output.unit else ""
    return (f"with hedging off, the network makes the nominal run diverge (rms ideal error "
            f"{on['rms_ideal_error']:.3g}{unit} against {off['rms_ideal_error']:.3g}{unit} "
            f"without it{'' if on['healthy'] else '; ' + '; '.join(on['reasons'])}): this "
            "design relies on the hedge (35); keep hedging_enabled = 1")


def all_finite(rows: list[dict]) -> bool:
    """Every run finite, and every number of every row finite."""
    return all(r["finite"] and all(math.isfinite(v) for v in r.values()
                                   if isinstance(v, float)) for r in rows)


def unexpected_failures(design, rows: list[dict]) -> list[str]:
    """``"scenario (NN on): reasons"`` of every unhealthy run whose scenario expects health."""
    return [f"{r['scenario']} (NN {'on' if r['nn'] else 'off'}): {'; '.join(r['reasons'])}"
            for r in rows if not r["healthy"] and design.scenarios[r["scenario"]].expect_healthy]


def failures_text(failures: list[str]) -> str:
    """What ``validate`` prints on stderr for :func:`unexpected_failures`: a line that counts
    them, then one line per run (scenario, network, reasons)."""
    lines = [f"nacgen: {len(failures)} unhealthy run(s) of scenarios expected healthy "
             "(--allow-unhealthy to exit 0):"]
    return "\n".join([*lines, *(f"  {failure}" for failure in failures)])
