"""The nacgen command line: a thin layer over nacgen.pipeline."""

from __future__ import annotations

import argparse
import math
import os
import sys
import tomllib
import traceback
import warnings
from pathlib import Path

from nacgen import pipeline
from nacgen.errors import (
    DesignFileError,
    NacgenDeprecationWarning,
    NacgenError,
    NacgenWarning,
)
from nacgen.fileio import json_text
from nacgen.montecarlo.spec import CHUNK_SIZE
from nacgen.simulation.plot import plot_runs

#: Where ``nacgen demo`` finds its default design: ``[tool.nacgen] default-design``.
PROJECT_FILE = "pyproject.toml"


def _out(args) -> Path | None:
    return Path(args.out) if getattr(args, "out", None) else None


def default_design(folder: Path | None = None) -> Path:
    """The project's default design: ``[tool.nacgen] default-design`` of ./pyproject.toml.

    Raises
    ------
    DesignFileError
        No such entry (then a design file must be given).
    """
    path = (folder or Path.cwd()) / PROJECT_FILE
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8"))
        design = table["tool"]["nacgen"]["default-design"]
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, KeyError, TypeError):
        raise DesignFileError(f"no design file given, and {path} has no [tool.nacgen] "
                              f"default-design: name a design file") from None
    return path.parent / design


def cmd_generate(args) -> int:
    design = pipeline.prepare(args.design)
    out = pipeline.generate(design, _out(args))
    print(f"wrote {out}")
    return 0


def cmd_check(args) -> int:
    design = pipeline.prepare(args.design)
    differing = pipeline.check(design, _out(args))
    if differing:
        print("nacgen: generated files differ from a fresh generation: "
              + ", ".join(differing), file=sys.stderr)
        return 1
    print(f"{pipeline.generated_dir(design) if args.out is None else args.out}: up to date")
    return 0


def _simulate_case(args, design):
    """``--case DIR:INDEX``: one run of a campaign again, in the C loop the campaign used."""
    from nacgen.montecarlo.replay import parse_case, replay

    if args.scenario is not None or args.no_nn or args.duration is not None \
            or args.backend != "compiled":
        raise NacgenError("--case replays a campaign's run as it was sampled: it takes no "
                          "--scenario, --no-nn, --duration or --backend")
    folder, index = parse_case(args.case)
    draw, history, summary = replay(design, folder, index,
                                    pipeline.drivers(design, _out(args)))
    return draw.scenario, history, summary


def cmd_simulate(args) -> int:
    design = pipeline.prepare(args.design)
    if args.case is not None:
        scenario, history, summary = _simulate_case(args, design)
    else:
        scenario = design.scenario(args.scenario or "nominal", nn=not args.no_nn,
                                   duration=args.duration)
        controller = pipeline.backend(design, args.backend, _out(args))
        history, summary = pipeline.simulate(design, scenario, controller)
    if args.plot:
        plot_runs({args.backend: history}, args.plot, design.output, design.plant.input_signal,
                  title=f"{design.spec.name}: {scenario.name}")
    if args.json:
        print(json_text(summary))
    else:
        for key, value in summary.items():
            print(f"{key:>22}: {value}")
    if not summary["healthy"] and not args.allow_unhealthy:
        print(f"nacgen: unhealthy run ({scenario.name}): {'; '.join(summary['reasons'])} "
              "(--allow-unhealthy to exit 0)", file=sys.stderr)
        return 1
    return 0


def _table(rows: list[dict]) -> str:
    cols = ("scenario", "nn", "rms_error", "max_error", "max_abs_delta_c", "finite", "wall_s")
    lines = [" | ".join(cols), " | ".join("---" for _ in cols)]
    for row in rows:
        lines.append(" | ".join(f"{row[c]:.4g}" if isinstance(row[c], float) else str(row[c])
                                for c in cols))
    return "\n".join(lines)


def cmd_montecarlo(args) -> int:
    from nacgen.montecarlo.command import run_command

    record, text = run_command(args)
    print(json_text(record, indent=2) if args.json else text)
    return 0


def cmd_demo(args) -> int:
    design = pipeline.prepare(args.design or default_design())
    print(f"generated {pipeline.generate(design)}")
    controller = pipeline.backend(design, "compiled")
    print(f"built {controller.compiled.library.name}")
    runs, rows = {}, []
    for nn in (True, False):
        history, summary = pipeline.simulate(design, design.scenario("nominal", nn=nn),
                                             controller)
        runs["NN on" if nn else "NN off"] = history
        rows.append(summary)
    print(_table(rows) + f"\n(errors in {design.output.unit or 'the output unit'})")
    figure = plot_runs(runs, Path(args.out) / "nominal.png", design.output,
                       design.plant.input_signal, title=f"{design.spec.name}: nominal")
    print(f"figure: {figure}")
    return 0


def cmd_validate(args) -> int:
    from nacgen.validation import markdown, unexpected_failures, validate

    design = pipeline.prepare(args.design)
    rows = validate(design, args.out, duration=args.duration)
    print(markdown(rows, design.output.unit), end="")
    figures = len({r["scenario"] for r in rows}) + 1
    print(f"wrote {args.out}/: {figures} figures, summary.json, summary.md")
    failures = unexpected_failures(design, rows)
    if failures and not args.allow_unhealthy:
        print(f"nacgen: {len(failures)} unhealthy run(s): {' | '.join(failures)} "
              "(--allow-unhealthy to exit 0)", file=sys.stderr)
        return 1
    return 0


def cmd_bench(args) -> int:
    from nacgen.bench import format_report, project_baselines, run_bench

    design = pipeline.prepare(args.design)
    result = run_bench(design, repeats=args.repeats, baselines=project_baselines(design))
    print(json_text(result, indent=2) if args.json else format_report(result))
    return 0


def cmd_new(args) -> int:
    from nacgen.starter import write_starter

    design, plant = write_starter(args.name, args.dir)
    print(f"wrote {design} and {plant}; next: nacgen generate {design}")
    return 0


def seconds(text: str) -> float:
    """An argparse type: a finite duration > 0, in seconds."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number of seconds > 0, got {text}")
    return value


def _integer(text: str, low: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < low:
        raise argparse.ArgumentTypeError(f"must be >= {low}, got {text}")
    return value


def count(text: str) -> int:
    """An argparse type: an integer >= 1."""
    return _integer(text, 1)


def natural(text: str) -> int:
    """An argparse type: an integer >= 0."""
    return _integer(text, 0)


class _Parser(argparse.ArgumentParser):
    """argparse, with usage errors as one ``nacgen: error:`` line (exit 2)."""

    def error(self, message: str):
        self.exit(2, f"nacgen: error: {self.prog}: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="nacgen", description=__doc__)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true",
                        help="show the traceback of an error (also NACGEN_DEBUG=1)")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def with_design(name: str, help_: str, optional: bool = False):
        p = sub.add_parser(name, help=help_, description=help_, parents=[common])
        if optional:
            p.add_argument("design", nargs="?", default=None,
                           help="design file (TOML); default: [tool.nacgen] default-design "
                                "of ./pyproject.toml")
        else:
            p.add_argument("design", help="design file (TOML)")
        return p

    p = with_design("generate", "regenerate the C code, Function and design record")
    p.add_argument("--out", help="output folder (default: generated/NAME beside design/)")
    p.set_defaults(func=cmd_generate)

    p = with_design("check", "fail when the generated files differ from a fresh generation")
    p.add_argument("--out", help="generated folder (default: generated/NAME beside design/)")
    p.set_defaults(func=cmd_check)

    p = with_design("simulate", "run one closed-loop scenario")
    p.add_argument("--scenario", help="a scenario of the design's library (default: nominal)")
    p.add_argument("--backend", default="compiled", choices=("compiled", "symbolic"))
    p.add_argument("--no-nn", action="store_true", help="switch the network off")
    p.add_argument("--duration", type=seconds, help="simulated time, s (default: the scenario's)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", help="write a figure to this PNG file")
    p.add_argument("--out", help="generated folder (default: generated/NAME beside design/)")
    p.add_argument("--allow-unhealthy", action="store_true",
                   help="exit 0 even when the run is not healthy (exploratory runs)")
    p.add_argument("--case", metavar="DIR:INDEX",
                   help="replay run INDEX of the Monte Carlo campaign in DIR exactly (in the "
                        "generated C loop, as the campaign ran it)")
    p.set_defaults(func=cmd_simulate)

    p = with_design("montecarlo", "run a Monte Carlo campaign over the design's [uncertainty]")
    p.add_argument("--runs", type=count, help="number of runs N (default on --resume: the "
                   "campaign's)")
    p.add_argument("--seed", type=natural, help="seed S: run i draws from SeedSequence(S, "
                   "spawn_key=(i,)) (default 0; on --resume the campaign's)")
    p.add_argument("--workers", type=count, help="local worker processes, one thread each "
                   "(default: one per usable core)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="tcp://host:port of a running Dask scheduler to use instead")
    p.add_argument("--ship", choices=("path", "upload"), default="path",
                   help="how workers get the design and library: their paths (shared file "
                        "system, default) or Dask's upload")
    p.add_argument("--out", default="montecarlo-out", help="campaign folder (default: "
                   "montecarlo-out)")
    p.add_argument("--resume", action="store_true",
                   help="finish the interrupted campaign in --out (same table)")
    p.add_argument("--chunk-size", type=count,
                   help=f"runs per task, one C call each (default {CHUNK_SIZE})")
    p.add_argument("--inline", action="store_true", help="no Dask: run the chunks in this "
                   "process (debugging)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_montecarlo)

    p = with_design("validate", "run the scenario library (NN on/off) and write figures")
    p.add_argument("--out", default="validate-out", help="output folder")
    p.add_argument("--duration", type=seconds, help="cap every scenario at this many seconds")
    p.add_argument("--allow-unhealthy", action="store_true",
                   help="exit 0 even when a run expected healthy is not")
    p.set_defaults(func=cmd_validate)

    p = with_design("bench", "time the step and the closed loop in every backend")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--repeats", type=count, default=5, help="timed repetitions (median reported)")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("new", help="write a starter design file and plant module",
                       parents=[common])
    p.add_argument("name", help="design name (an identifier)")
    p.add_argument("--dir", default="design", help="folder of the two files (default: design)")
    p.set_defaults(func=cmd_new)

    p = with_design("demo", "generate, build, run nominal with and without the NN",
                    optional=True)
    p.add_argument("--out", default="demo-out", help="folder for the figure")
    p.set_defaults(func=cmd_demo)
    return parser


_show_warning = warnings.showwarning


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """nacgen's own warnings on one line; others as Python shows them."""
    if issubclass(category, (NacgenWarning, NacgenDeprecationWarning)):
        print(f"nacgen: warning: {message}", file=sys.stderr)
    else:
        _show_warning(message, category, filename, lineno, file, line)


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; return the exit code (0 ok, 1 check failed, 2 error)."""
    args = build_parser().parse_args(argv)
    debug = getattr(args, "debug", False) or os.environ.get("NACGEN_DEBUG") == "1"
    with warnings.catch_warnings():
        warnings.simplefilter("default", NacgenDeprecationWarning)
        warnings.showwarning = _one_line_warning
        try:
            return args.func(args)
        except NacgenError as exc:
            if debug:
                traceback.print_exception(exc, file=sys.stderr)
            print(f"nacgen: error: {exc}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print("nacgen: interrupted (nothing half-written is left)", file=sys.stderr)
            return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
