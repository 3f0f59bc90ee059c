"""Each extension of docs/extensions.md switched on alone in a committed design, scored by
nacgen tune's objective (nacgen/tune/objective.py) against the design as committed.

    python design/compare_options.py design/r50_pitch.toml [--workers 2]

prints a Markdown table: the objective and its terms, the nominal error with the network
on and off, and the scenario that scores worst. The README's "Design quality" tables come
from this script.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from nacgen import pipeline
from nacgen.design.spec import EXTENSION_DEFAULTS
from nacgen.tune.evaluate import Candidate
from nacgen.tune.objective import normalisers
from nacgen.tune.parallel import evaluator
from nacgen.tune.space import set_value, with_sizes

#: The variants: a label and the design-file values that switch one extension.
VARIANTS = {
    "as committed": {},
    "integral action": {"compensator.integral": True},
    "measurement filter 3 T_s": {"compensator.filter_time_constant": "3Ts"},
    "smooth projection, k = 0": {"adaptation.projection": "smooth", "adaptation.k": 0.0},
    "magnitude-only hedge": {"actuator.hedge": "magnitude"},
}


def variant(spec, changes: dict):
    """``spec`` with ``changes`` and whether it switched an extension off: one already on
    in ``spec`` is switched off instead."""
    off = False
    for key, value in changes.items():
        if value == "3Ts":
            value = 0.0 if spec.compensator.filter_time_constant else 3 * spec.sample_time
        section, _, name = key.partition(".")
        current = getattr(getattr(spec, section), name)
        if isinstance(value, (bool, str)) and current == value:
            value, off = EXTENSION_DEFAULTS[(section, name)], True
        spec = set_value(spec, key, value)
    return with_sizes(spec), off


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("design")
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args()
    path = Path(args.design)
    prepared = pipeline.prepare(path)
    source = str(path.resolve())
    specs = {}
    for label, changes in VARIANTS.items():
        spec, off = variant(prepared.spec, changes)
        specs[f"{label}: switched off" if off else label] = spec
    with evaluator(args.workers) as run:
        (base,) = run([Candidate(prepared.spec, source)])
        norms = normalisers(prepared.scenarios, base.errors, prepared.spec.tune.targets)
        results = dict(zip(specs, run([Candidate(s, source, norms) for s in specs.values()]),
                           strict=True))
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
