"""Each extension of docs/extensions.md switched on alone in a committed design, scored by
nacgen tune's objective (nacgen/tune/objective.py) against the design as committed.

    python design/studies/compare_options.py design/r50_pitch.toml [--workers 2]
        [--variant LABEL ...] [--set KEY=VALUE ...]

prints a Markdown table: the objective and its terms, the nominal error with the network
on and off, and the scenario that scores worst. The README's "Design quality" tables come
from this script. ``--variant`` runs only the variants of those labels (the design as
committed always);
``--set adaptation.hold_time=10`` sets a design-file key in every variant run (a TOML
value: a number, true/false, a quoted string), on top of the variant's own values.

The options' gains are derived from the design, so one table serves every design (each is
in the variant's label): with ``c = -bbar^T Abar^-T P bbar``, the training signal xi per
unit of constant model error (``xi = c (v_ad - Delta)`` at DC), the Q-modification's
``gamma_q = c / (10 T_q^2)`` and concurrent learning's ``gamma_cl = c / (10 p)`` give their
fits a tenth of the xi term's DC gain (at the full gain R-50 lost its delay floor and
more, before issue 18's verdict: Q objective 87.6, CL 16.6; at a tenth 9.54 and 8.56, as
committed 7.2); the e-modification's ``k`` is the
committed k over the mean |xi| of the nominal run (the same mean damping there); the
integrator's bound lets its share of v_dc reach the pseudo-control of the full actuator
deflection.
"""

from __future__ import annotations

import argparse
import tomllib
from pathlib import Path

import numpy as np

from nacgen import pipeline
from nacgen.controller.inversion import pseudo_control_map
from nacgen.design.linear import linear_design
from nacgen.design.spec import EXTENSION_DEFAULTS
from nacgen.simulation.closed_loop import PythonRunner
from nacgen.tune.evaluate import Candidate
from nacgen.tune.objective import normalisers
from nacgen.tune.parallel import evaluator
from nacgen.tune.space import get_value, set_value, with_sizes

#: Samples of the Q window of the Q and CL variants; points of the CL stack.
Q_SAMPLES, CL_POINTS = 20, 10


def dc_training_gain(spec) -> float:
    """``c``: xi = E_hat^T P bbar per unit of a constant model error, at DC."""
    lin = linear_design(spec)
    return float(-(np.linalg.solve(lin.abar, lin.bbar).T @ lin.p @ lin.bbar)[0, 0])


def mean_abs_training_signal(prepared) -> float:
    """The mean |xi| over the design's nominal run (symbolic step, Python loop)."""
    states = []

    class Recorder:
        name = "symbolic"

        def __init__(self, backend):
            self.backend = backend

        def step(self, *args):
            out = self.backend.step(*args)
            states.append(np.array(out[0]))
            return out

    backend = Recorder(pipeline.backend(prepared, "symbolic"))
    PythonRunner(prepared.spec, prepared.plant, prepared.step, backend).run(
        [prepared.scenario("nominal")])
    e_hat = np.array(states)[:, prepared.step.state_layout.slices()["E_hat"]]
    lin = prepared.linear
    return float(np.mean(np.abs(e_hat @ lin.p @ lin.bbar)))


def integrator_bound(prepared, spec) -> float:
    """The integrator state whose share of v_dc is the pseudo-control of the full actuator
    deflection at rest (``spec`` with integral action)."""
    lin = linear_design(spec)
    g_hat = pseudo_control_map(prepared.model, lin.b0, lin.a)
    theta = np.array(prepared.model.parameter_nominal, dtype=float)
    ybar = np.zeros(int(prepared.model.ybar.numel()))
    limit = spec.actuator.magnitude_limit
    full = abs(float(g_hat(0.0, ybar, limit, theta)) - float(g_hat(0.0, ybar, 0.0, theta)))
    return float(f"{full / abs(lin.compensator.c_c[0, 0]):.3g}")


def _q_window(spec) -> float:
    return float(f"{Q_SAMPLES * spec.sample_time:.12g}")


def _gain(dc_equivalent: float) -> float:
    """A tenth of the gain that matches the xi term at DC, to 3 digits."""
    return float(f"{dc_equivalent / 10:.3g}")


#: The variants: a label and the design-file values that switch one extension; a value may
#: be a function ``(prepared, spec) -> value`` of the committed design and the variant so far.
VARIANTS: dict[str, dict[str, object]] = {
    "as committed": {},
    "integral action": {"compensator.integral": True},
    "measurement filter 3 T_s": {
        "compensator.filter_time_constant": lambda p, s: 3 * s.sample_time},
    "smooth projection, k = 0": {"adaptation.projection": "smooth", "adaptation.k": 0.0},
    "magnitude-only hedge": {"actuator.hedge": "magnitude"},
    "anti-windup: freeze": {"adaptation.limited": "freeze"},
    "anti-windup: leak 10": {"adaptation.limited": "leak", "adaptation.limited_leak": 10.0},
    "hold pause 5 s, ramp 1 s": {"adaptation.hold_time": 5.0, "adaptation.hold_ramp": 1.0},
    "e-modification, k / mean|xi|": {
        "adaptation.damping": "e",
        "adaptation.k": lambda p, s: float(f"{s.adaptation.k / mean_abs_training_signal(p):.3g}")},
    "Q-modification, 20 T_s, gamma_q = c / (10 T_q^2)": {
        "adaptation.q_window": lambda p, s: _q_window(s),
        "adaptation.gamma_q": lambda p, s: _gain(dc_training_gain(s) / _q_window(s) ** 2)},
    "concurrent learning, 10 points, gamma_cl = c / (10 p)": {
        "adaptation.q_window": lambda p, s: _q_window(s), "adaptation.gamma_q": 0.0,
        "adaptation.cl_points": CL_POINTS,
        "adaptation.gamma_cl": lambda p, s: _gain(dc_training_gain(s) / CL_POINTS)},
    "integral action, frozen while limited": {"compensator.integral": True,
                                              "compensator.integral_freeze": True},
    "integral action, bounded": {"compensator.integral": True,
                                 "compensator.integral_bound": lambda p, s: integrator_bound(p, s)},
}


def variant(prepared, changes: dict, overrides: dict | None = None):
    """The committed design with ``changes`` (then ``overrides``), and whether it switched an
    extension off: one already on in the design is switched off instead."""
    spec, off = prepared.spec, False
    for key, value in {**changes, **(overrides or {})}.items():
        section, _, name = key.partition(".")
        default = EXTENSION_DEFAULTS.get((section, name), None)
        if key not in (overrides or {}) and (section, name) in EXTENSION_DEFAULTS \
                and get_value(prepared.spec, key) != default:
            value, off = default, True  # on in the committed design: switched off
        elif callable(value):
            value = value(prepared, with_sizes(spec))
        spec = set_value(spec, key, value)
    return with_sizes(spec), off


def parse_set(items: list[str]) -> dict:
    """``KEY=VALUE`` pairs, each VALUE read as TOML."""
    out = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep:
            raise SystemExit(f"--set {item!r}: expected KEY=VALUE")
        out[key.strip()] = tomllib.loads(f"v = {text.strip()}")["v"]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("design")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--variant", action="append", default=[], metavar="LABEL",
                        help="run only this variant (repeatable; default: all)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a design-file key in every variant run (repeatable)")
    args = parser.parse_args()
    unknown = [label for label in args.variant if label not in VARIANTS]
    if unknown:
        raise SystemExit(f"unknown variant {unknown[0]!r}; known: {', '.join(VARIANTS)}")
    overrides = parse_set(args.set)
    path = Path(args.design)
    prepared = pipeline.prepare(path)
    source = str(path.resolve())
    specs = {}
    for label, changes in VARIANTS.items():
        if label == "as committed" or (args.variant and label not in args.variant):
            continue
        spec, off = variant(prepared, changes, overrides)
        values = ", ".join(f"{k.partition('.')[2]} = {get_value(spec, k)}"
                           for k in {**changes, **overrides})
        specs[f"{label}: switched off ({values})" if off else f"{label} ({values})"] = spec
    with evaluator(args.workers) as run:
        (base,) = run([Candidate(prepared.spec, source)])
        norms = normalisers(prepared.scenarios, base.errors, prepared.spec.tune.targets)
        results = {"as committed": base,
                   **dict(zip(specs, run([Candidate(s, source, norms) for s in specs.values()]),
                              strict=True))}
    unit = prepared.output.unit
    terms = ("tracking", "unhealthy", "wrong_side", "rate_limited", "network_worse",
             "network_benefit", "drift", "delay_floor")
    print(f"| {prepared.spec.name} | objective | " + " | ".join(terms)
          + f" | nominal NN on / off ({unit}) | worst |")
    print("|---" * (len(terms) + 4) + "|")
    for label, ev in results.items():
        if ev.error:
            print(f"| {label} | cannot be built: {ev.error} |")
            continue
        on = ev.errors["nominal"]
        off = next(r["rms_ideal_error"] for r in ev.rows
                   if r["scenario"] == "nominal" and not r["nn"])
        cells = " | ".join(f"{ev.terms[t]:.3g}" for t in terms)
        print(f"| {label} | {ev.objective:.3g} | {cells} | {on:.3g} / {off:.3g} | "
              f"{ev.terms['worst']} |")


if __name__ == "__main__":
    main()
