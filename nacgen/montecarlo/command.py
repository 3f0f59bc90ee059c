"""``nacgen montecarlo``: the command's options -> a campaign -> its record and a short text."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from nacgen import pipeline
from nacgen.fileio import output_lock
from nacgen.montecarlo.cluster import ClusterOptions
from nacgen.montecarlo.connect import tls_files
from nacgen.montecarlo.engine import campaign_spec, run_campaign
from nacgen.montecarlo.errors import CampaignError
from nacgen.montecarlo.spec import CHUNK_SIZE, check_sizes
from nacgen.montecarlo.store import check_target, read_manifest


def _text(record: dict[str, Any], design: str) -> str:
    """The few lines printed without ``--json``."""
    out = record["out"]
    if not record["complete"]:
        return f"campaign {design}: stopped before the end; --resume finishes it ({out})"
    ci = record["healthy_interval"]
    lines = [f"campaign {design}: {record['runs']} runs (seed {record['seed']}) in "
             f"{record['wall_s']:.1f} s on {record['workers']} worker(s)",
             f"healthy: {100 * record['healthy_fraction']:.2f} % (95 % Clopper-Pearson "
             f"[{100 * ci['lower']:.2f}, {100 * ci['upper']:.2f}] %)"]
    for name, d in record["errors"].items():
        lines.append(f"{name}: p95 {d['p95']:.4g}, p99 {d['p99']:.4g}, max {d['max']:.4g} "
                     f"{record['unit']}")
    figures = ", figures/" if record["figures"] else " (--figures renders figures/)"
    lines.append(f"wrote {out}/: runs.csv, summary.json, summary.md{figures}")
    return "\n".join(lines)


def run_command(args) -> tuple[dict[str, Any], str]:
    """Run the campaign the parsed arguments ask for; (the ``--json`` record, the text).

    Without ``--runs``, ``--seed``, ``--chunk-size`` or ``--set``, a ``--resume`` takes the
    campaign's own values. Every option, the sizes and ``--out`` are checked (and
    ``--out`` locked) before the design is prepared or its library built.

    Raises
    ------
    CampaignError
        Bad options or sizes, an ``--out`` that is a file, holds another campaign or
        files of others, no ``--runs`` for a new campaign, or a refused resume.
    """
    t0 = time.perf_counter()
    out = Path(args.out)
    cluster = ClusterOptions(workers=args.workers, scheduler=args.scheduler, ship=args.ship,
                             inline=args.inline,
                             tls=tls_files(args.tls_ca_file, args.tls_cert, args.tls_key))
    if args.runs is None and not args.resume:
        raise CampaignError("--runs N is needed (or --resume with a campaign in --out)")
    with output_lock(out):
        check_target(out, args.resume, args.force)
        manifest = (read_manifest(out) if args.resume else None) or {}
        n_runs = args.runs if args.runs is not None else manifest.get("n_runs")
        if n_runs is None:
            raise CampaignError("--runs N is needed (or --resume with a campaign in --out)")
        seed = args.seed if args.seed is not None else manifest.get("seed", 0)
        chunk = args.chunk_size or manifest.get("chunk_size", CHUNK_SIZE)
        check_sizes(n_runs, seed, chunk)
        overrides = dict(getattr(args, "set", None) or []) or manifest.get("overrides", {})
        prepared = pipeline.prepare(args.design, cache=True)
        if overrides:
            prepared = pipeline.with_overrides(prepared, overrides)
        spec = campaign_spec(prepared, n_runs, seed, chunk, generated=args.generated,
                             overrides=overrides)
        prepare_s = time.perf_counter() - t0
        result = run_campaign(spec, prepared, out, cluster=cluster, resume=args.resume,
                              progress=not args.quiet, force=args.force, figures=args.figures)
    record = result.record()
    record["figures"] = (result.summary or {}).get("figures", [])
    # The whole command: the design prepared, its library checked and loaded, the campaign.
    wall = time.perf_counter() - t0
    record.update(wall_s=wall, runs_per_s=record["runs_computed"] / wall)
    record["overhead_s"] = {"prepare_s": prepare_s, **record["overhead_s"]}
    return record, _text(record, prepared.spec.name)
