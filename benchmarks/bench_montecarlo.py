"""Monte Carlo throughput: ``nacgen montecarlo`` against the C batch driver called directly.

    python benchmarks/bench_montecarlo.py [DESIGN] [--runs 10000] [--repeat 1] [--out FILE]

1. The direct cost: chunks of the campaign's own runs (sampled, set up) through
   ``CRunner.run_setups`` in this process, the C batch driver alone; and the whole
   task in this process (sampling, set-up, the C call, metrics).
2. ``nacgen montecarlo DESIGN --runs N --json`` with 2 workers and with 1, in a child
   process each (cluster start-up and close included), alternating, ``--repeat`` times.

The machine may be shared: for every campaign it records the CPU cores other
processes used meanwhile (``/proc/stat`` busy time minus the campaign's own
process tree), so a disturbed figure shows as such.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def busy_seconds() -> float:
    """CPU seconds all cores spent busy since boot (``/proc/stat``: all but idle and iowait)."""
    fields = [int(v) for v in Path("/proc/stat").read_text().split("\n")[0].split()[1:]]
    return (sum(fields) - fields[3] - fields[4]) / os.sysconf("SC_CLK_TCK")


def children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def direct(design: Path, chunks: int, chunk_size: int) -> dict:
    """Seconds per run of ``CRunner.run_setups`` and of the whole task, in this process."""
    from nacgen import pipeline
    from nacgen.montecarlo.model import CampaignModel
    from nacgen.montecarlo.spec import ChunkSpec
    from nacgen.montecarlo.task import DesignTask
    from nacgen.native.library import record_fingerprint
    from nacgen.simulation.setup import run_setup

    prepared = pipeline.prepare(design)
    model = CampaignModel(prepared)
    drivers = pipeline.drivers(prepared)
    runner = pipeline.c_runner(prepared, drivers)
    task = DesignTask(str(design), str(drivers.library),
                      record_fingerprint(pipeline.generated_dir(prepared)), model.digest())
    times: dict[str, list[float]] = {k: [] for k in ("run_setups", "run_setups_cpu", "task",
                                                       "task_cpu")}
    for k in range(chunks):
        chunk = ChunkSpec(k, k * chunk_size, chunk_size, 0)
        setups = [run_setup(prepared.spec, prepared.plant, prepared.step,
                            model.sample(0, i).scenario) for i in chunk.indices]
        for name, call, arg in (("run_setups", runner.run_setups, setups),
                                ("task", lambda c: task.rows(c, {}), chunk)):
            t, c = time.perf_counter(), time.thread_time()
            call(arg)
            times[name].append((time.perf_counter() - t) / chunk_size)
            times[f"{name}_cpu"].append((time.thread_time() - c) / chunk_size)
    return {f"{k}_s_per_run": {"mean": sum(v) / len(v), "best": min(v)}
            for k, v in times.items()}


def campaign(design: Path, runs: int, workers: int, seed: int) -> dict:
    """One ``nacgen montecarlo --json`` in a child process, with the others' CPU meanwhile."""
    with tempfile.TemporaryDirectory(prefix="nacgen-bench-mc-") as tmp:
        cmd = [sys.executable, "-m", "nacgen.cli", "montecarlo", str(design), "--runs", str(runs),
               "--seed", str(seed), "--workers", str(workers), "--out", f"{tmp}/out", "--json",
               "--quiet"]
        busy0, own0, t0 = busy_seconds(), children_cpu(), time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, text=True, check=True)
        wall = time.perf_counter() - t0
        others = (busy_seconds() - busy0 - (children_cpu() - own0)) / wall
        table = hashlib.sha256(Path(f"{tmp}/out/runs.csv").read_bytes()).hexdigest()
    record = json.loads(done.stdout)
    record.pop("out")   # the temporary folder, gone: no machine path in a committed result
    return {"workers": workers, "process_wall_s": wall, "others_cores": others,
            "runs_csv_sha256": table, "load_after": os.getloadavg(), **record}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("design", nargs="?", default=str(ROOT / "design" / "r50_pitch.toml"))
    parser.add_argument("--runs", type=int, default=10_000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--out", help="write the results here (JSON)")
    args = parser.parse_args()
    design = Path(args.design).resolve()
    result = {"design": design.name, "runs": args.runs, "load_before": os.getloadavg(),
              "direct": direct(design, 4, 250), "campaigns": []}
    for _ in range(args.repeat):
        for workers in (2, 1):
            result["campaigns"].append(campaign(design, args.runs, workers, args.seed))
            c = result["campaigns"][-1]
            print(f"{workers} worker(s): wall {c['wall_s']:.2f} s, {c['runs_per_s']:.0f} runs/s, "
                  f"compute {c['compute_runs_per_s']:.0f} runs/s, others "
                  f"{c['others_cores']:.2f} cores", file=sys.stderr)
    result["direct_after"] = direct(design, 4, 250)
    result["identical_tables"] = len({c["runs_csv_sha256"] for c in result["campaigns"]}) == 1
    text = json.dumps(result, indent=2)
    if args.out:
        Path(args.out).write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
