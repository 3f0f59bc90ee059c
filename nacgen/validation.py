"""The validation campaign: every scenario of the library, NN on and off, with figures.

``validate(design, out_dir)`` runs each scenario of
the design's scenario library with the network on and off,
all in compiled code (the generated closed-loop driver, one C call for all
runs of equal length), and writes into ``out_dir``:

* ``<scenario>.png`` - theta, y_rm, y_c, delta_c, v_ad, v_h, ||W||, ||V||;
* ``summary.png`` - rms tracking error of every run, NN on/off, hedging on/off;
* ``summary.json`` - a list of ``simulate --json`` objects (with ``nn``, ``hedging``);
* ``summary.md`` - the same as a table.
"""

from __future__ import annotations

import json
import math
import shutil
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

from nacgen import pipeline
from nacgen.errors import GenerationError
from nacgen.simulation.plot import plot_runs, plot_summary
from nacgen.simulation.scenarios import Scenario

COLUMNS = ("scenario", "nn", "hedging", "rms_error_deg", "max_error_deg",
           "rms_command_error_deg", "max_abs_delta_c", "max_abs_W", "max_abs_V", "finite")


def runs(scenarios: dict[str, Scenario], duration: float | None = None) -> list[Scenario]:
    """The campaign's runs: each scenario with the network on, then off."""
    out = []
    for scenario in scenarios.values():
        if duration is not None:
            scenario = replace(scenario, duration=min(duration, scenario.duration))
        out += [scenario, replace(scenario, nn=False)]
    return out


def _progress(i: int, total: int, label: str) -> None:
    """A text progress bar on stderr (a line per update when stderr is not a terminal)."""
    width = 30
    filled = int(width * i / total)
    bar = "#" * filled + "." * (width - filled)
    end = "\n" if i == total or not sys.stderr.isatty() else ""
    sys.stderr.write(f"\r[{bar}] {i}/{total} {label:<28}{end}")
    sys.stderr.flush()


def markdown(rows: list[dict]) -> str:
    """The summary rows as a Markdown table."""
    def cell(v):
        return f"{v:.3g}" if isinstance(v, float) else str(v)
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(cell(r[c]) for c in COLUMNS) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def validate(design, out_dir: str | Path, duration: float | None = None,
             progress: bool = True) -> list[dict]:
    """Run the campaign on ``design`` (a PreparedDesign) and write its files to ``out_dir``.

    The files are written into a temporary folder first and moved into
    ``out_dir`` at the end, so a failed campaign leaves no partial results.
    """
    out_dir = Path(out_dir)
    drivers = pipeline.drivers(design)
    plan = runs(design.scenarios, duration)
    rows, histories = [], {}
    # one C call per scenario pair (NN on and off), so the bar moves as the work does
    for i in range(0, len(plan), 2):
        if progress:
            _progress(i, len(plan), plan[i].name)
        for scenario, (history, summary) in zip(
                plan[i:i + 2], pipeline.simulate_many(design, plan[i:i + 2], drivers),
                strict=True):
            rows.append(summary)
            label = "NN on" if scenario.nn else "NN off"
            histories.setdefault(scenario.name, {})[label] = history
    if progress:
        _progress(len(plan), len(plan), "plots")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".validate-", dir=out_dir))
    except OSError as exc:
        raise GenerationError(f"cannot write into {out_dir} ({exc.strerror})") from None
    try:
        for name, by_nn in histories.items():
            plot_runs(by_nn, tmp / f"{name}.png", title=f"{design.spec.name}: {name} - "
                      f"{design.scenarios[name].description}")
        plot_summary(rows, tmp / "summary.png", title=f"{design.spec.name}: validation")
        (tmp / "summary.json").write_text(json.dumps(rows, indent=1) + "\n")
        (tmp / "summary.md").write_text(markdown(rows))
        for path in tmp.iterdir():
            path.replace(out_dir / path.name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return rows


def all_finite(rows: list[dict]) -> bool:
    """Every run finite, and every number of every row finite."""
    return all(r["finite"] and all(math.isfinite(v) for v in r.values()
                                   if isinstance(v, float)) for r in rows)
