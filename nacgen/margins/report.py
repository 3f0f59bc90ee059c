"""The margins as a JSON object, as text, and as a figure of the error against delay and gain.

Errors are in the unit shown of the plant's output; a value of None (JSON
``null``) is a margin not found within the scanned range, which the object
states beside it.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from nacgen.margins.search import PROBE, MarginResult, Point  # noqa: E402
from nacgen.outputs import MARGINS, write_into  # noqa: E402
from nacgen.simulation.plot import _png  # noqa: E402


def _found(bracket: tuple[float, float | None]) -> float | None:
    """The margin of a bracket: its last passing value, None when nothing failed."""
    return None if bracket[1] is None else bracket[0]


def _digits(value: float | None) -> float | None:
    """``value`` to 12 significant digits (no 0.66125000000000001 from bisection sums)."""
    return None if value is None else float(f"{value:.12g}")


def _failure(result: MarginResult, kind: str, value: float | None) -> dict | None:
    """The first failing run of a search: its value and reasons."""
    if value is None:
        return None
    point = next(p for p in result.points if p.kind == kind and p.value == value)
    return {"at": _digits(value), "reasons": point.verdict.reasons}


def curve(result: MarginResult, kind: str, shown) -> list[list]:
    """``[value, max |y_ideal - y| (unit shown), passed]`` of every run of a kind, sorted."""
    points = sorted({p.value: p for p in result.points if p.kind == kind}.values(),
                    key=lambda p: p.value)
    return [[_digits(p.value), shown(p.verdict.max_ideal_error), not p.verdict.failed]
            for p in points]


def _agrees(search: float | None, linear: float | None, tolerance: float,
            relative: bool) -> bool:
    """Search and linear margin equal within the search's resolution (both None: equal)."""
    if search is None or linear is None:
        return search is None and linear is None
    gap = abs(search / linear - 1) if relative else abs(search - linear)
    return gap <= tolerance


def linear_summary(result: MarginResult) -> dict:
    """The ``linear_*`` keys of the JSON object (network off)."""
    lin = result.linear
    delay, low, high = (_found(result.delay), _found(result.gain_low),
                        _found(result.gain_high))
    return {
        "linear_delay_margin_s": lin.delay_margin_s,
        "linear_delay_margin_eig_s": lin.delay_margin_eig_s,
        "linear_gain_margin_low": lin.gain_margin_low,
        "linear_gain_margin_high": lin.gain_margin_high,
        "linear_phase_margin_deg": lin.phase_margin_deg,
        "linear_crossover_rad_s": lin.crossover_rad_s,
        "linear_exact": lin.exact, "linear_stable": lin.stable,
        "linear_agrees": {
            "delay": _agrees(delay, lin.delay_margin_s, result.resolution_s, False),
            "delay_eig": _agrees(delay, lin.delay_margin_eig_s, result.resolution_s, False),
            "gain_low": _agrees(low, lin.gain_margin_low, result.gain_resolution, True),
            "gain_high": _agrees(high, lin.gain_margin_high, result.gain_resolution, True)},
        "linear": {
            "gain_crossovers_rad_s": lin.crossings.wgc.tolist(),
            "phase_margins_deg": lin.crossings.pm_deg.tolist(),
            "phase_crossings_rad_s": lin.crossings.wpc.tolist(),
            "gain_margin_candidates": lin.crossings.gm.tolist(),
            "python_control": lin.python_control,
            "spectral_radius": lin.spectral_radius,
            "controller_order": lin.controller_order, "plant_order": lin.plant_order},
    }


def summary(result: MarginResult, shown) -> dict:
    """The ``margin --json`` object; ``shown`` turns model units of the output into the
    unit shown (``Signal.shown``)."""
    delay = _found(result.delay)
    out = {
        "design": result.design, "scenario": result.scenario.name,
        "scenario_description": result.scenario.description, "nn": result.scenario.nn,
        "delay_margin_s": _digits(delay),
        "total_delay_s": None if delay is None else _digits(result.own_delay_s + delay),
        "own_delay_s": _digits(result.own_delay_s), "resolution_s": result.resolution_s,
        "delay_range_s": [_digits(v) for v in result.delay_range],
        "gain_margin_low": _found(result.gain_low),
        "gain_margin_high": _found(result.gain_high),
        "gain_resolution": result.gain_resolution, "gain_range": list(result.gain_range),
        "factor": result.criterion.factor,
        "criterion": {"factor": result.criterion.factor, "growth": result.criterion.growth,
                      "saturation": result.criterion.saturation},
        "hold_s": result.hold_s, "run_s": result.run_s,
        "reference_max_ideal_error": shown(result.reference.max_ideal_error),
        "failures": {"delay": _failure(result, "delay", result.delay[1]),
                     "gain_low": _failure(result, "gain", result.gain_low[1]),
                     "gain_high": _failure(result, "gain", result.gain_high[1])},
        "delay_curve": curve(result, "delay", shown),
        "gain_curve": curve(result, "gain", shown),
        "runs": result.runs, "search_wall_s": result.wall_s,
    }
    if result.linear is not None:
        out.update(linear_summary(result))
    return out


def _value(v: float | None, fmt: str, none: str) -> str:
    return none if v is None else format(v, fmt)


def text(s: dict, unit: str) -> str:
    """The summary as a few lines for a terminal."""
    def reason(key: str) -> str:
        f = s["failures"][key]
        return "" if f is None else f"; first failure at {f['at']:.6g}: {f['reasons'][0]}"

    lines = [f"{s['design']}, scenario {s['scenario']!r} ({s['scenario_description']}), "
             f"network {'on' if s['nn'] else 'off'}; runs of {s['run_s']:g} s, the command "
             f"held {s['hold_s']:g} s; reference max |y_ideal - y| "
             f"{s['reference_max_ideal_error']:.4g} {unit}, limit {s['factor']:g}x",
             f"delay margin: {_value(s['delay_margin_s'], '.6g', 'none')} s extra "
             f"(own {s['own_delay_s']:g} s, total {_value(s['total_delay_s'], '.6g', '-')} s; "
             f"resolution {s['resolution_s']:g} s, scanned 0..{s['delay_range_s'][1]:.4g} s"
             f"{reason('delay')})",
             f"gain margins: {_value(s['gain_margin_low'], '.5g', 'none')} .. "
             f"{_value(s['gain_margin_high'], '.5g', 'none')} (factor on the plant's input, "
             f"scanned {s['gain_range'][0]:g}..{s['gain_range'][1]:g}{reason('gain_low')}"
             f"{reason('gain_high')})"]
    if "linear_delay_margin_s" in s:
        lines.append(
            f"linear loop: delay margin {_value(s['linear_delay_margin_s'], '.6g', 'none')} s "
            f"(PM {s['linear_phase_margin_deg']:.4g} deg at {s['linear_crossover_rad_s']:.4g} "
            f"rad/s; eigenvalues {_value(s['linear_delay_margin_eig_s'], '.6g', 'none')} s), "
            f"gain margins {_value(s['linear_gain_margin_low'], '.5g', 'none')} .. "
            f"{_value(s['linear_gain_margin_high'], '.5g', 'none')}; "
            + ("exact (linear plant, affine model)" if s["linear_exact"]
               else "the linearisation at the origin")
            + ("" if s["linear_stable"] else "; UNSTABLE at the design point (spectral "
               f"radius {s['linear']['spectral_radius']:.6g}): its margins mean nothing")
            + "; search agrees within resolution: "
            + ", ".join(f"{k} {'yes' if v else 'NO'}" for k, v in s["linear_agrees"].items()))
    if "figure" in s:
        lines.append(f"figure: {s['figure']}")
    return "\n".join(lines)


def _panel(ax, points: list[Point], shown, limit: float, margins: list[float | None],
           linear: list[float | None], xlabel: str, unit: str) -> None:
    """Max error of every run of one search against its value; failures marked."""
    points = sorted(points, key=lambda p: p.value)
    x = np.array([p.value for p in points])
    err = np.array([shown(p.verdict.max_ideal_error) for p in points])
    failed = np.array([p.verdict.failed for p in points], dtype=bool)
    finite = np.isfinite(err) & (err > 0)
    shown_limit = limit if np.isfinite(limit) else 0.0     # factor inf: no error limit
    top = 10 * max(float(np.max(err[finite], initial=shown_limit)), shown_limit, 1e-12)
    ax.plot(x[finite], err[finite], "-", color="0.7", lw=0.8)
    ax.plot(x[~failed & finite], err[~failed & finite], "o", ms=3, color="C0", label="passes")
    ax.plot(x[failed & finite], err[failed & finite], "x", ms=5, color="C3", label="fails")
    if np.any(~finite):
        ax.plot(x[~finite], np.full(np.count_nonzero(~finite), top), "^", color="C3",
                label="not finite")
    if shown_limit:
        ax.axhline(limit, color="C1", ls="--", lw=1, label="error limit")
    found = [m for m in margins if m is not None]
    for i, m in enumerate(found):
        ax.axvline(m, color="C2", lw=1.2,
                   label=None if i else "margin " + ", ".join(f"{v:.4g}" for v in found))
    known = [m for m in linear if m is not None]
    for i, m in enumerate(known):
        ax.axvline(m, color="k", ls=":", lw=1,
                   label=None if i else "linear loop " + ", ".join(f"{v:.4g}" for v in known))
    ax.set_yscale("log")
    ax.set_ylim(top=top * 1.5)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(f"max |y_ideal - y|{', ' + unit if unit else ''}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)


def render(result: MarginResult, shown, unit: str) -> bytes:
    """PNG: max error against extra delay (left) and against the gain factor (right)."""
    limit = shown(result.criterion.factor * result.reference.max_ideal_error)
    lin = result.linear
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
    _panel(left, [p for p in result.points if p.kind == "delay"], shown, limit,
           [_found(result.delay)], [] if lin is None else [lin.delay_margin_eig_s],
           f"extra input delay, s (own {result.own_delay_s:g} s)", unit)
    _panel(right, [p for p in result.points if p.kind == "gain"], shown, limit,
           [_found(result.gain_low), _found(result.gain_high)],
           [] if lin is None else [lin.gain_margin_low, lin.gain_margin_high],
           "factor on the plant's input", unit)
    right.set_xscale("log")
    right.xaxis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
    right.xaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
    right.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    fig.suptitle(f"{result.design}: margins, network {'on' if result.scenario.nn else 'off'} "
                 f"(scenario {result.scenario.name}, {result.run_s:g} s runs)")
    fig.tight_layout()
    return _png(fig)


def figure_name(result: MarginResult) -> str:
    """``NAME[_SCENARIO]_nn.png`` or ``..._no-nn.png``."""
    return figure_name_of(result.design, result.scenario.name, result.scenario.nn)


def figure_name_of(design: str, scenario: str, nn: bool) -> str:
    """The figure's name for a design, a scenario (``margin``: the probe) and the network."""
    part = "" if scenario == PROBE else f"_{scenario}"
    return f"{design}{part}_{'nn' if nn else 'no-nn'}.png"


def write_figure(result: MarginResult, out_dir: str | Path, shown, unit: str,
                 force: bool = False) -> Path:
    """Write the figure into the figures folder ``out_dir`` (atomically, beside what is
    there: :func:`nacgen.outputs.write_into`); its path."""
    name = figure_name(result)
    return write_into(out_dir, {name: render(result, shown, unit)}, MARGINS, force)[0]

