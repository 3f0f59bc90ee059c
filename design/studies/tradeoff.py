"""The trade-off of one runtime gain of a committed design, scored as nacgen tune scores it.

    python design/studies/tradeoff.py design/r50_pitch.toml k 1 2 3 4 6 [--workers 2]

prints, for each value, the nominal error with the network on and off, the worst ratio of
the late to the early error of the long runs, the share of noise samples with the actuator
limited, the health of the delay-floor run and the objective (nacgen/tune/objective.py).
design/README.md's trade-off tables come from this script.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from nacgen import pipeline
from nacgen.tune.evaluate import Candidate
from nacgen.tune.objective import DELAY_RUN, normalisers
from nacgen.tune.parallel import evaluator
from nacgen.tune.space import set_value


def _row(ev, name: str, nn: bool = True) -> dict:
    return next(r for r in ev.rows if r["scenario"] == name and r["nn"] == nn)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("design")
    parser.add_argument("key", help="an [adaptation] key (gamma_w, gamma_v, k, ...)")
    parser.add_argument("values", type=float, nargs="+")
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args()
    path = Path(args.design)
    prepared = pipeline.prepare(path)
    source = str(path.resolve())
    specs = [set_value(prepared.spec, f"adaptation.{args.key}", v) for v in args.values]
    with evaluator(args.workers) as run:
        (base,) = run([Candidate(prepared.spec, source)])
        norms = normalisers(prepared.scenarios, base.errors, prepared.spec.tune.targets)
        results = run([Candidate(s, source, norms) for s in specs])
    unit = prepared.output.unit
    noise = [n for n, s in prepared.scenarios.items()
             if s.noise is not None and s.actuator is None]
    long = [n for n in prepared.scenarios if _row(base, n)["late_early_ratio"] is not None]
    print(f"| {args.key} | nominal on / off ({unit}) | late/early ({', '.join(long)}) | "
          f"limited in noise (%) | delay floor {prepared.spec.tune.delay_floor:g} s | "
          "unhealthy | objective |")
    print("|---" * 7 + "|")
    for value, ev in zip(args.values, results, strict=True):
        ratios = " / ".join(f"{_row(ev, n)['late_early_ratio']:.2f}" for n in long)
        limited = max(100 * _row(ev, n)["count_actuator_limited"] / _row(ev, n)["steps"]
                      for n in noise) if noise else 0.0
        delay = next((r for r in ev.rows if r["scenario"] == DELAY_RUN), None)
        delayed = "-" if delay is None else (
            f"{delay['rms_ideal_error']:.3g} ({'healthy' if delay['healthy'] else 'unhealthy'})")
        print(f"| {value:g} | {ev.errors['nominal']:.3g} / "
              f"{_row(ev, 'nominal', False)['rms_ideal_error']:.3g} | {ratios} | "
              f"{limited:.0f} | {delayed} | {ev.terms['unhealthy']:g} | {ev.objective:.3g} |")


if __name__ == "__main__":
    main()
