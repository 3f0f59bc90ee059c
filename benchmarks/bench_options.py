"""The cost of each extension of docs/extensions.md on the R-50 step: write
benchmarks/options.json.

    python benchmarks/bench_options.py [--out FILE]

Each option alone on the committed design (and a few together): the instructions executed
per step under callgrind (as ``nacgen bench`` counts them: the step loop from its
representative input, :func:`nacgen.bench.callgrind_instructions`), CasADi's instruction
count of the step and the state's size. Instruction counts do not depend on the machine's
load. docs/extensions.md renders its "Cost" table from the file.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

from nacgen import pipeline
from nacgen.bench import _representative_inputs, callgrind_instructions, machine_info
from nacgen.design.spec import load_design
from nacgen.tune.space import set_value, with_sizes

HERE = Path(__file__).resolve().parent
DESIGN = HERE.parent / "design" / "r50_pitch.toml"

#: (label, design-file keys set): a Q window in samples of the sample time (``*T``).
OPTIONS = (
    ("as committed", {}),
    ('limited = "freeze"', {"adaptation.limited": "freeze"}),
    ('limited = "leak"', {"adaptation.limited": "leak"}),
    ("hold_time = 5", {"adaptation.hold_time": 5.0}),
    ('damping = "e"', {"adaptation.damping": "e"}),
    ("q_window = 5 samples", {"adaptation.q_window": "5*T"}),
    ("q_window = 20 samples", {"adaptation.q_window": "20*T"}),
    ("q_window = 20 samples, cl_points = 5",
     {"adaptation.q_window": "20*T", "adaptation.cl_points": 5}),
    ("q_window = 20 samples, cl_points = 10",
     {"adaptation.q_window": "20*T", "adaptation.cl_points": 10}),
    ("integral = true", {"compensator.integral": True}),
    ("integral, integral_freeze, integral_bound",
     {"compensator.integral": True, "compensator.integral_freeze": True,
      "compensator.integral_bound": 1.0}),
    ('freeze, hold_time = 5, damping = "e"',
     {"adaptation.limited": "freeze", "adaptation.hold_time": 5.0,
      "adaptation.damping": "e"}),
)


def variant(spec, values: dict):
    """``spec`` with ``values`` set (``"N*T"``: N sample times) and its sizes made fit."""
    for key, value in values.items():
        if isinstance(value, str) and value.endswith("*T"):
            value = float(value[:-2]) * spec.sample_time
        spec = set_value(spec, key, value)
    return with_sizes(spec)


def cost(spec) -> dict:
    """Instructions per step (callgrind), CasADi's instructions and the state size."""
    prepared = pipeline.prepare_spec(spec, DESIGN)
    with tempfile.TemporaryDirectory(prefix="nacgen-options-") as tmp:
        generated = pipeline.generate(prepared, Path(tmp) / spec.name)
        inputs = _representative_inputs(prepared, pipeline.drivers(prepared, generated))
        grind = callgrind_instructions(prepared, *inputs, generated=generated)
    return {"instructions_per_step": grind["instructions_per_step"],
            "reason": grind["reason"],
            "n_instructions": int(prepared.step.function.n_instructions()),
            "state": int(prepared.step.function.numel_in(0))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(HERE / "options.json"), help="JSON file to write")
    args = parser.parse_args()
    base = load_design(DESIGN)
    rows = []
    for label, values in OPTIONS:
        row = {"option": label, "keys": values, **cost(variant(base, values))}
        rows.append(row)
        print(f"{label}: {row['instructions_per_step']} instructions a step, "
              f"{row['n_instructions']} SX, state {row['state']}", flush=True)
    committed = rows[0]["instructions_per_step"]
    for row in rows:
        row["over_committed"] = (row["instructions_per_step"] / committed - 1
                                 if committed and row["instructions_per_step"] else None)
    record = {"design": base.name, "options": rows, "machine": machine_info()}
    Path(args.out).write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
