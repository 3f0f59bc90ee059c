"""Run the benchmark on the R-50 design; print the table and write benchmarks/results.json.

    python benchmarks/bench_r50.py [--repeats N]

Needs the committed generated C to be current (``nacgen check design/r50_pitch.toml``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from nacgen import pipeline
from nacgen.bench import format_report, project_baselines, run_bench

HERE = Path(__file__).resolve().parent
DESIGN = HERE.parent / "design" / "r50_pitch.toml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="timed repetitions (median)")
    parser.add_argument("--out", default=str(HERE / "results.json"), help="JSON file to write")
    args = parser.parse_args()
    design = pipeline.prepare(DESIGN)
    result = run_bench(design, repeats=args.repeats, baselines=project_baselines(design))
    print(format_report(result))
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
