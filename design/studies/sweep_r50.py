"""Design sweeps behind design/r50_pitch.toml: writes design/studies/sweeps.md.

Run from the project root:  python design/studies/sweep_r50.py [--out design/studies/sweeps.md]

Each structural variant (b0, compensator and observer speed, n2, d, a, Q) is
built from the committed design with one field changed and simulated with the
symbolic step (no compilation); the gain and k tables use the runtime
parameters of the generated C closed loop (all runs of a grid point in one
call). Every number is one closed-loop run of the scenario named.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np

from nacgen import pipeline
from nacgen.design.spec import load_design
from nacgen.errors import NacgenError

DESIGN = Path(__file__).resolve().parents[1] / "r50_pitch.toml"
CORNERS = [f"uncertain-q{q}-d{d}" for q in ("0.5", "1.5") for d in ("0.5", "1.5")]


def scale_poles(poles, factor):
    return tuple(p * factor for p in poles)


def variants(spec):
    """(label, spec) pairs: the committed design and one-field changes of it."""
    comp, obs, net = spec.compensator, spec.observer, spec.network
    yield "committed design", spec
    for b0 in (10.0, 40.0):
        yield f"b0 = {b0:g}", replace(spec, target=replace(spec.target, b0=b0, a=(0.0, 0.0, b0)))
    for f in (0.5, 1.5):
        yield f"compensator poles x{f:g}", replace(spec, compensator=replace(
            comp, feedback_poles=scale_poles(comp.feedback_poles, f),
            observer_poles=scale_poles(comp.observer_poles, f)))
    for f in (0.5, 2.0):
        yield f"observer poles x{f:g}", replace(spec, observer=replace(
            obs, poles=scale_poles(obs.poles, f)))
    for n2 in (5, 20):
        yield f"n2 = {n2}", replace(spec, network=replace(net, n2=n2))
    for d in (0.01, 0.05):
        yield f"d = {d:g} s", replace(spec, network=replace(net, sample_spacing=d))
    for a in (0.5, 2.0):
        yield f"a = {a:g}", replace(spec, network=replace(net, activation_potential=a))
    yield "Q = diag(10, 1, 1, 1, 1)", replace(spec, lyapunov=replace(
        spec.lyapunov, q_diag=(10.0, 1.0, 1.0, 1.0, 1.0)))


def measure(design, runner, params=None) -> dict:
    """rms errors (deg): nominal NN on/off, worst uncertainty corner, 0.06 s delay.

    ``runner`` is any runner: the Python loop over a backend (one run per
    scenario) or the generated C closed loop (all runs in one call).
    """
    names = [("nominal", True), ("nominal", False), *((c, True) for c in CORNERS),
             ("delay-0.06", True)]
    scenarios = [replace(design.scenario(n, nn=nn), params={**design.scenario(n).params,
                                                             **(params or {})})
                 for n, nn in names]
    summaries = [s for _, s in pipeline.run(design, runner, scenarios)]
    rms = [s["rms_error"] if s["finite"] else float("inf") for s in summaries]
    return {"nominal": rms[0], "no NN": rms[1], "worst corner": max(rms[2:6]),
            "delay 0.06": rms[6]}


def fmt(x: float) -> str:
    return "diverged" if x > 90 else f"{x:.3f}"


def structural_table(spec) -> list[str]:
    lines = ["| variant | nominal | no NN | worst corner | delay 0.06 |", "|---|---|---|---|---|"]
    for label, variant in variants(spec):
        try:
            design = pipeline.prepare_spec(variant, DESIGN)
        except NacgenError as exc:
            lines.append(f"| {label} | refused: {exc} | | | |")
            continue
        m = measure(design, pipeline.python_runner(design, pipeline.backend(design, "symbolic")))
        lines.append(f"| {label} | " + " | ".join(fmt(v) for v in m.values()) + " |")
    return lines


def gain_table(spec) -> list[str]:
    design = pipeline.prepare_spec(spec, DESIGN)
    controller = pipeline.c_runner(design)
    lines = ["| gamma_w | gamma_v | nominal | worst corner | delay 0.06 |", "|---|---|---|---|---|"]
    for gw in (0.05, 0.1, 0.15, 0.2, 0.3, 0.5):
        for gv in (0.1, 0.3, 1.0):
            m = measure(design, controller, {"gamma_w": gw, "gamma_v": gv})
            lines.append(f"| {gw:g} | {gv:g} | {fmt(m['nominal'])} | {fmt(m['worst corner'])} "
                         f"| {fmt(m['delay 0.06'])} |")
    return lines


def last_100s(design, runner, params) -> float:
    """rms error (deg) of the last 100 s of the 600 s run, in compiled code."""
    scenario = replace(design.scenario("nominal-long-600s"), params=params)
    history, = runner.run([scenario])
    e = np.degrees(history.diagnostic("y_rm") - history.y)[-10_000:]
    return float(np.sqrt(np.mean(e ** 2)))


def k_table(spec) -> list[str]:
    design = pipeline.prepare_spec(spec, DESIGN)
    drivers = pipeline.c_runner(design)
    lines = ["| k | nominal | worst corner | delay 0.06 | 600 s run, last 100 s |",
             "|---|---|---|---|---|"]
    for k in (0.0, 0.01, 0.1, 0.5, 1.0, 2.0, 3.0, 5.0):
        m = measure(design, drivers, {"k": k})
        lines.append(f"| {k:g} | {fmt(m['nominal'])} | {fmt(m['worst corner'])} "
                     f"| {fmt(m['delay 0.06'])} | {fmt(last_100s(design, drivers, {'k': k}))} |")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(Path(__file__).with_name("sweeps.md")))
    args = parser.parse_args()
    spec = load_design(DESIGN)
    text = ["# R-50 design sweeps", "",
            "Generated by `python design/studies/sweep_r50.py`; rms(y_rm - theta) in degrees, "
            "\"diverged\" above 90 deg.", "",
            "## One structural change at a time (symbolic step)", "", *structural_table(spec),
            "", "## Adaptation gains (generated C closed loop, runtime parameters, "
            "norm bounds on)", "",
            *gain_table(spec), "", "## e-modification k (generated C closed loop)", "",
            *k_table(spec), ""]
    Path(args.out).write_text("\n".join(text))
    print("\n".join(text))


if __name__ == "__main__":
    main()
