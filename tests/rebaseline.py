"""Re-baseline the closed-loop regressions, from the current sources, in one go.

    python -m tests.rebaseline            # write tests/baselines/*.json and docs/validation/
    python -m tests.rebaseline --check    # only print what differs (exit 1 if anything does)
    python -m tests.rebaseline --no-docs  # leave docs/validation/ as it is

For every committed design (``tests.helpers.DESIGNS``) the step and drivers are generated
afresh from the current sources into a temporary folder (the committed ``generated/`` is
not used), and the design's whole validation campaign (every scenario, network on and
off, as ``nacgen validate`` runs it) runs in the generated C closed loop. What
``tests/test_regressions.py`` pins is written to ``tests/baselines/<name>.json``: each
run's metrics and a few sampled points of each history. Where the metrics of a design
changed, its ``docs/validation/<name>/`` (figures, summary.json, summary.md) is rewritten
too, by ``nacgen.validation.validate``.

It prints every number that changed, old -> new, and each design's rms errors, NN on and
off: text for the commit message of an intended change (the documentation renders its
tables from ``docs/validation/<name>/summary.json``, so none is edited by hand).
The runs are deterministic, so an unchanged controller prints nothing.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import tempfile
from pathlib import Path

import numpy as np

from nacgen import pipeline
from nacgen.controller.step import DIAGNOSTICS
from nacgen.fileio import write_file
from nacgen.native.drivers import CompiledDrivers
from nacgen.simulation.history import History
from nacgen.validation import runs as campaign_runs
from nacgen.validation import validate
from tests.helpers import DESIGNS, ROOT, prepared

#: Where the pinned values live.
BASELINES = ROOT / "tests" / "baselines"
#: The committed validation of each design.
VALIDATION = ROOT / "docs" / "validation"
#: The metrics pinned of every run (numbers; the flags below exactly).
METRICS = ("rms_error", "max_error", "rms_ideal_error", "max_ideal_error", "rms_command_error",
           "max_abs_delta_c", "max_abs_W", "max_abs_V", "time_at_weight_bound_s",
           "count_input_rejected", "count_update_rejected", "count_actuator_limited",
           "count_inversion_fallback", "count_state_reset", "steps")
#: Metrics compared exactly.
FLAGS = ("finite", "healthy")
#: Histories sampled, besides the diagnostics.
SIGNALS = ("y", "delta_c", "delta_applied", "w_norm", "v_norm")
#: Points sampled of each history (evenly spaced, first and last included).
POINTS = 9
#: Relative tolerance of the comparison: the runs are deterministic, so near rounding.
RTOL = 1e-9


def run_key(scenario: str, nn: bool) -> str:
    """The label of one run: ``nominal NN on``."""
    return f"{scenario} NN {'on' if nn else 'off'}"


def campaign(design: pipeline.PreparedDesign, drivers: CompiledDrivers) -> list[tuple]:
    """Every run of the design's validation campaign in the C closed loop:
    ``(scenario, history, summary)`` in ``summary.json``'s order."""
    plan = campaign_runs(design.scenarios)
    results = pipeline.run(design, pipeline.c_runner(design, drivers), plan)
    return [(s, h, summary) for s, (h, summary) in zip(plan, results, strict=True)]


def histories(history: History, names: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The sampled signals of a run by name: :data:`SIGNALS` and every diagnostic."""
    out = {name: np.asarray(getattr(history, name), dtype=float) for name in SIGNALS}
    out.update({name: history.diag[:, i] for i, name in enumerate(names)})
    return out


def record(design: pipeline.PreparedDesign, runs: list[tuple]) -> dict:
    """The baseline of one design: per run its metrics, sampled histories and their scale."""
    entries = []
    for scenario, history, summary in runs:
        index = np.unique(np.linspace(0, history.t.size - 1, POINTS).round().astype(int))
        signals = histories(history, DIAGNOSTICS)
        entries.append({
            "scenario": scenario.name, "nn": scenario.nn, "hedging": scenario.hedging,
            "metrics": {k: summary[k] for k in (*METRICS, *FLAGS)},
            "index": index.tolist(),
            "samples": {k: v[index].tolist() for k, v in signals.items()},
            "scale": {k: float(np.max(np.abs(v))) for k, v in signals.items()},
        })
    return {"design": design.spec.name,
            "written_by": "python -m tests.rebaseline (do not edit by hand)",
            "runs": entries}


def compute(name: str) -> tuple[dict, list[dict]]:
    """The baseline of committed design ``name`` and its campaign's summary rows, from a
    fresh generation of the current sources."""
    design = prepared(name)
    runs = campaign(design, pipeline.fresh_drivers(design))
    return record(design, runs), [summary for _, _, summary in runs]


def baseline_path(name: str) -> Path:
    """``tests/baselines/<name>.json``."""
    return BASELINES / f"{name}.json"


def baseline_text(baseline: dict) -> str:
    """The JSON of a baseline, each list of numbers on one line (one line per signal)."""
    text = json.dumps(baseline, indent=1)
    return re.sub(r"\[\s+([^\[\]{}]*?)\s+\]", lambda m: f"[{' '.join(m.group(1).split())}]",
                  text) + "\n"


def load(name: str) -> dict | None:
    """The committed baseline of ``name`` (None when there is none)."""
    path = baseline_path(name)
    return json.loads(path.read_text()) if path.is_file() else None


def close(new: float, old: float, scale: float = 0.0) -> bool:
    """``|new - old| <= RTOL * max(|old|, scale)`` (booleans and integers exactly)."""
    if old is None or new is None:
        return old is new
    if isinstance(old, bool | int) or isinstance(new, bool | int):
        return new == old
    return abs(new - old) <= RTOL * max(abs(old), scale)


def metric_changes(old: dict, new: dict) -> list[str]:
    """``"metric old -> new"`` for every metric of a run that moved beyond :data:`RTOL`."""
    return [f"{k} {old.get(k)!r} -> {new.get(k)!r}" + _relative(new.get(k), old.get(k))
            for k in (*METRICS, *FLAGS) if k not in old or k not in new
            or not close(new[k], old[k])]


def _relative(new: object, old: object) -> str:
    if isinstance(new, bool) or not isinstance(new, int | float) or not old:
        return ""
    return f" ({(new - old) / abs(old):+.3g})"


def history_changes(old: dict, new: dict) -> list[str]:
    """One line per sampled signal of a run that moved beyond :data:`RTOL` of its scale."""
    if old["index"] != new["index"]:
        return [f"sampled at {new['index']}, baseline at {old['index']}"]
    lines = []
    for name, values in new["samples"].items():
        base = old["samples"].get(name)
        scale = old["scale"].get(name, 0.0)
        if base is None or len(base) != len(values):
            lines.append(f"{name}: not in the baseline")
            continue
        moved = [i for i, (a, b) in enumerate(zip(values, base, strict=True))
                 if not close(a, b, scale)]
        if moved:
            i = moved[0]
            lines.append(f"{name}[{new['index'][i]}] {base[i]!r} -> {values[i]!r} "
                         f"({len(moved)} of {len(values)} points)")
    return lines


def differences(old: dict | None, new: dict, compact: bool = False) -> list[str]:
    """Every difference of a design's new baseline from its old one, one line each (with
    ``compact``, the sampled histories of a run in one line)."""
    if old is None:
        return [f"{new['design']}: no baseline yet"]
    old_runs = {run_key(r["scenario"], r["nn"]): r for r in old["runs"]}
    new_runs = {run_key(r["scenario"], r["nn"]): r for r in new["runs"]}
    lines = [f"{new['design']} {k}: not in the campaign any more" for k in old_runs
             if k not in new_runs]
    for key, run in new_runs.items():
        if key not in old_runs:
            lines.append(f"{new['design']} {key}: new run")
            continue
        moved = history_changes(old_runs[key], run)
        if compact and len(moved) > 1:
            moved = [f"{len(moved)} sampled histories moved, e.g. {moved[0]}"]
        for change in (*metric_changes(old_runs[key]["metrics"], run["metrics"]), *moved):
            lines.append(f"{new['design']} {key}: {change}")
    return lines


def run_verdict(row: dict) -> dict:
    """A row of validate's summary.json with the run's own verdict: validate's comparison
    with the run without the network (``network_worse``, its reason) taken out, as a
    baseline holds it."""
    if not row.get("network_worse"):
        return row
    reasons = [r for r in row["reasons"] if not r.startswith("network worse than without")]
    return {**row, "healthy": not reasons, "reasons": reasons}


def docs_current(name: str, rows: list[dict]) -> bool:
    """Whether ``docs/validation/<name>/summary.json`` holds these rows' metrics."""
    path = VALIDATION / name / "summary.json"
    if not path.is_file():
        return False
    committed = [run_verdict(row) for row in json.loads(path.read_text())]
    return len(committed) == len(rows) and all(
        (c["scenario"], c["nn"]) == (r["scenario"], r["nn"])
        and not metric_changes({k: c.get(k) for k in (*METRICS, *FLAGS)}, r)
        for c, r in zip(committed, rows, strict=True))


def readme_table(new: dict) -> str:
    """The design's rms errors, NN on and off, as a table for the commit message."""
    by_key = {(r["scenario"], r["nn"]): r["metrics"]["rms_error"] for r in new["runs"]}
    lines = [f"{new['design']}, rms_error:", "| scenario | NN on | NN off |", "| --- | --- | --- |"]
    for scenario in dict.fromkeys(r["scenario"] for r in new["runs"]):
        lines.append(f"| {scenario} | {by_key[(scenario, True)]:#.3g} | "
                     f"{by_key[(scenario, False)]:#.3g} |")
    return "\n".join(lines)


def rewrite_docs(name: str) -> Path:
    """``docs/validation/<name>/`` rewritten by ``validate`` from a fresh generation."""
    design = prepared(name)
    with tempfile.TemporaryDirectory(prefix="nacgen-rebaseline-") as tmp:
        generated = pipeline.generate(design, Path(tmp) / name)
        validate(design, VALIDATION / name, progress=False, generated=generated)
    return VALIDATION / name


def main(argv: list[str] | None = None) -> int:
    """Compute, compare, print, and (unless ``--check``) write every baseline."""
    parser = argparse.ArgumentParser(prog="python -m tests.rebaseline",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 when a baseline or docs/validation differs")
    parser.add_argument("--no-docs", action="store_true", help="leave docs/validation/ alone")
    parser.add_argument("designs", nargs="*", default=sorted(DESIGNS),
                        help="committed designs (default: all)")
    args = parser.parse_args(argv)
    changed = False
    for name in args.designs:
        new, rows = compute(name)
        lines = differences(load(name), new, compact=True)
        docs = args.no_docs or docs_current(name, rows)
        changed |= bool(lines) or not docs
        print("\n".join(lines) if lines else f"{name}: baseline unchanged")
        if lines:
            print(readme_table(new))
        if args.check:
            if not docs:
                print(f"{name}: docs/validation/{name}/summary.json differs from the runs")
            continue
        if lines:
            write_file(baseline_path(name), baseline_text(new))
            print(f"wrote {baseline_path(name).relative_to(ROOT)}")
        if not docs:
            print(f"wrote {rewrite_docs(name).relative_to(ROOT)}/")
    return 1 if args.check and changed else 0


if __name__ == "__main__":
    sys.exit(main())
