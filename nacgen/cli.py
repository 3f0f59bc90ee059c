"""The nacgen command line: a thin layer over nacgen.pipeline.

Each command imports the stages it runs when it runs (``nacgen --help`` and the parser
need none of CasADi, python-control, matplotlib or Dask); the parser's choices come from
light modules.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
import tomllib
import traceback
import warnings
from pathlib import Path
from typing import TYPE_CHECKING

from nacgen import arguments
from nacgen.errors import (
    DesignFileError,
    NacgenDeprecationWarning,
    NacgenError,
    NacgenWarning,
)
from nacgen.fileio import json_text, write_folder
from nacgen.montecarlo.connect import tls_files
from nacgen.outputs import (
    DEMO,
    GENERATED,
    MARGINS,
    SIMULATION,
    TARGET,
    VALIDATION,
    claim_file,
    claim_folder,
    claim_into,
    write_into,
    written_png,
)

if TYPE_CHECKING:
    from nacgen.pipeline import PreparedDesign

#: Where ``nacgen demo`` finds its default design: ``[tool.nacgen] default-design``.
PROJECT_FILE = "pyproject.toml"
#: The design ``nacgen demo`` and ``bench`` run outside a project (nacgen's example).
BUNDLED_DESIGN = "r50_pitch.toml"
#: The figure ``nacgen demo`` writes into its folder.
DEMO_FIGURE = "nominal.png"


def _design(args) -> PreparedDesign:
    """The design of the command, with ``--set`` overrides applied."""
    from nacgen import pipeline

    design = pipeline.prepare(args.design, cache=True)
    overrides = dict(getattr(args, "set", None) or [])
    return pipeline.with_overrides(design, overrides) if overrides else design


def _generated(args, design) -> Path:
    """The generated folder: ``--generated``, else (generate/check) ``--out``, else the default."""
    from nacgen import pipeline

    folder = getattr(args, "generated", None)
    return Path(folder) if folder else pipeline.generated_dir(design)


def default_design(folder: Path | None = None) -> tuple[Path, bool]:
    """``(design file, bundled)``: ``[tool.nacgen] default-design`` of ./pyproject.toml,
    else (``bundled`` True) the example nacgen ships (:data:`BUNDLED_DESIGN` in
    :func:`nacgen.compat.designs_folder`: the checkout's ``design/`` or the installed copy).

    Raises
    ------
    DesignFileError
        Neither exists (then a design file must be given).
    """
    from nacgen.compat import designs_folder

    path = (folder or Path.cwd()) / PROJECT_FILE
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8"))
        return path.parent / table["tool"]["nacgen"]["default-design"], False
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, KeyError, TypeError):
        bundled = designs_folder() / BUNDLED_DESIGN
    if not bundled.is_file():
        raise DesignFileError(f"no design file given, {path} has no [tool.nacgen] "
                              f"default-design and nacgen's example {bundled} is missing: "
                              "name a design file")
    return bundled, True


def _design_or_default(args, generate: bool = False) -> tuple[PreparedDesign, Path | None]:
    """The design of ``demo``/``bench`` (:func:`default_design` when none is given) and
    its generated folder: ``--generated``, else ``./generated/NAME`` for the bundled
    example (never inside the installation or the checkout's committed files; with
    ``generate``, written there when missing or stale), else the design's default (None)."""
    from nacgen import pipeline

    path, bundled = (Path(args.design), False) if args.design else default_design()
    design = pipeline.prepare(path, cache=True)
    if args.generated or not bundled:
        return design, Path(args.generated) if args.generated else None
    folder = Path("generated") / design.spec.name
    if generate and pipeline.check(design, folder):
        print(f"generated {pipeline.generate(design, folder)}", file=sys.stderr)
    return design, folder


def cmd_generate(args) -> int:
    from nacgen import pipeline
    from nacgen.codegen.generate import file_names
    from nacgen.design.spec import load_design

    spec = load_design(args.design)  # the file alone: the target is checked before any work
    folder = Path(args.generated) if args.generated else \
        pipeline.default_generated_dir(Path(args.design), spec.name)
    with claim_folder(folder, GENERATED, args.force, set(file_names(spec.name))):
        design = pipeline.prepare(args.design, cache=True)
        out = pipeline.generate(design, folder, args.precision, force=args.force)
    print(f"wrote {out}")
    mapping = design.input_map
    if mapping is not None:
        low, high = mapping.v_range
        print(f"the model is not affine in u: Newton inversion; at rest the input range "
              f"[{mapping.u_range[0]:g}, {mapping.u_range[1]:g}] delivers pseudo-control "
              f"[{low:.4g}, {high:.4g}]; |dg/du| in [{mapping.slope_range[0]:.3g}, "
              f"{mapping.slope_range[1]:.3g}]")
        if mapping.ill_conditioned:
            warnings.warn("the model's slope in u varies by more than 1000x over the input "
                          "range: Newton may need more iterations", NacgenWarning, stacklevel=2)
    return 0


def cmd_check(args) -> int:
    from nacgen import pipeline
    from nacgen.codegen.generate import RECORD_FILE

    design = pipeline.prepare(args.design, cache=True)
    folder = _generated(args, design)
    if not (folder / RECORD_FILE).is_file():
        print(f"nacgen: {folder} holds no generated design (never generated?): run "
              f"'nacgen generate {args.design}'", file=sys.stderr)
        return 1
    differing = pipeline.check(design, folder, args.precision)
    if differing:
        print("nacgen: generated files differ from a fresh generation: "
              + ", ".join(differing) + f" (run 'nacgen generate {args.design}')",
              file=sys.stderr)
        return 1
    print(f"{folder}: up to date")
    return 0


def _simulate_out(args) -> Path | None:
    """simulate's results folder; 0.1's ``--out GENERATED`` moves to ``--generated``."""
    from nacgen.codegen.generate import RECORD_FILE

    if args.out and (Path(args.out) / RECORD_FILE).is_file() and not args.generated:
        warnings.warn("simulate --out GENERATED_DIR is deprecated (removed in nacgen 0.3): "
                      "use --generated; --out now names the results folder",
                      NacgenDeprecationWarning, stacklevel=2)
        args.generated, args.out = args.out, None
    return Path(args.out) if args.out else None


def _simulate_case(args, design):
    """``--case DIR:INDEX``: one run of a campaign again, in the C loop the campaign used."""
    from nacgen import pipeline
    from nacgen.montecarlo.replay import parse_case, replay

    if args.scenario is not None or args.no_nn or args.duration is not None \
            or args.backend != "compiled" or args.precision is not None or args.set:
        raise NacgenError("--case replays a campaign's run as it was sampled: it takes no "
                          "--scenario, --no-nn, --duration, --backend, --precision or --set")
    folder, index = parse_case(args.case)
    draw, history, summary = replay(design, folder, index,
                                    pipeline.drivers(design, _generated(args, design)))
    return draw.scenario, history, summary


def cmd_simulate(args) -> int:
    out = _simulate_out(args)
    with contextlib.ExitStack() as claims:  # the outputs, before any work
        if out is not None:
            claims.enter_context(claim_folder(out, SIMULATION, args.force))
        if args.plot:
            claims.enter_context(claim_file(args.plot, args.force, written_png, "--plot"))
        return _simulate(args, out)


def _simulate(args, out: Path | None) -> int:
    from nacgen import pipeline

    design = _design(args)
    if args.case is not None:
        scenario, history, summary = _simulate_case(args, design)
    else:
        scenario = design.scenario(args.scenario or "nominal", nn=not args.no_nn,
                                   duration=args.duration)
        controller = pipeline.backend(design, args.backend, _generated(args, design),
                                      args.precision)
        history, summary = pipeline.simulate(design, scenario, controller)
    title = f"{design.spec.name}: {scenario.name}"
    if args.plot or out is not None:  # matplotlib only for a figure
        from nacgen.simulation.plot import plot_runs, render_runs
    if args.plot:
        plot_runs({args.backend: history}, args.plot, design.output, design.plant.input_signal,
                  title=title)
    if out is not None:
        write_folder(out, {f"{scenario.name}.png": render_runs(
            {args.backend: history}, design.output, design.plant.input_signal, title),
            "summary.json": json_text(summary, indent=1) + "\n"}, SIMULATION, args.force)
    if args.json:
        print(json_text(summary))
    else:
        for key, value in summary.items():
            print(f"{key:>24}: {value}")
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
    with claim_into(args.out, DEMO, {DEMO_FIGURE}, args.force):
        return _demo(args)


def _demo(args) -> int:
    from nacgen import pipeline
    from nacgen.simulation.plot import render_runs

    design, folder = _design_or_default(args)
    generated = pipeline.generate(design, folder)
    print(f"generated {generated}")
    controller = pipeline.backend(design, "compiled", generated)
    print(f"built {controller.compiled.library.name}")
    runs, rows = {}, []
    for nn in (True, False):
        history, summary = pipeline.simulate(design, design.scenario("nominal", nn=nn),
                                             controller)
        runs["NN on" if nn else "NN off"] = history
        rows.append(summary)
    print(_table(rows) + f"\n(errors in {design.output.unit or 'the output unit'})")
    figure = render_runs(runs, design.output, design.plant.input_signal,
                         title=f"{design.spec.name}: nominal")
    print(f"figure: {write_into(args.out, {DEMO_FIGURE: figure}, DEMO, args.force)[0]}")
    return 0


def cmd_validate(args) -> int:
    from nacgen.validation import failures_text, markdown, unexpected_failures, validate

    with claim_folder(args.out, VALIDATION, args.force):  # before any work
        design = _design(args)
        rows = validate(design, args.out, duration=args.duration,
                        generated=_generated(args, design), force=args.force)
    print(markdown(rows, design.output.unit), end="")
    figures = len({r["scenario"] for r in rows}) + 1
    print(f"wrote {args.out}/: {figures} figures, summary.json, summary.md")
    failures = unexpected_failures(design, rows)
    if failures and not args.allow_unhealthy:
        print(failures_text(failures), file=sys.stderr)
        return 1
    return 0


def cmd_bench(args) -> int:
    from nacgen import pipeline
    from nacgen.bench import format_report, project_baselines, run_bench

    design, generated = _design_or_default(args, generate=True)
    if args.set:
        design = pipeline.with_overrides(design, dict(args.set))
    result = run_bench(design, repeats=args.repeats, baselines=project_baselines(design),
                       generated=generated)
    print(json_text(result, indent=2) if args.json else format_report(result))
    return 0


def cmd_target(args) -> int:
    from nacgen.target import report as target

    with claim_folder(args.out, TARGET, args.force):  # before the cross builds
        design = _design(args)
        result, files = target.target_report(design, args.mcu, args.precision, args.scenario,
                                             exact=args.exact)
        out = target.write(args.out, files, args.force)
    print(json_text(result, indent=1) if args.json else
          target.summary(result) + f"\nwrote {out}/ (report.json, images, maps)")
    failed = target.failures(result)
    for failure in failed:
        print(f"nacgen: target check failed: {failure}", file=sys.stderr)
    return 1 if failed else 0


def cmd_tune(args) -> int:
    from nacgen.tune import tune

    def progress(used: int, best: float) -> None:
        print(f"nacgen tune: {used}/{args.budget} evaluations, best objective {best:.4g}",
              file=sys.stderr, flush=True)

    report = tune(args.design, args.budget, workers=args.workers, scheduler=args.scheduler,
                  out=args.out, seed=args.seed, progress=None if args.json else progress,
                  name=args.name, tls=tls_files(args.tls_ca_file, args.tls_cert, args.tls_key),
                  force=args.force, overrides=dict(args.set or []))
    if args.json:
        print(json_text(report.as_dict(), indent=1))
    else:
        print(report.table, end="")
        print(f"wrote {report.out} ({report.evaluations} evaluations, {report.repeats} "
              f"repeated candidates not re-evaluated, seed {report.seed})")
    return 0


def cmd_margin(args) -> int:
    from nacgen import pipeline
    from nacgen.design.spec import load_design
    from nacgen.margins import margins, report
    from nacgen.margins.search import delay_resolution

    spec = load_design(args.design)  # the file alone: checks before any work
    delay_resolution(args.resolution, spec.sample_time)
    name = report.figure_name_of(spec.name, args.scenario, not args.no_nn)
    with claim_into(args.out, MARGINS, {name}, args.force):
        design = _design(args)
        drivers = pipeline.drivers(design, _generated(args, design), args.precision)
        result = margins(design, scenario=args.scenario, nn=not args.no_nn, factor=args.factor,
                         hold=args.hold, resolution=args.resolution,
                         runner=pipeline.c_runner(design, drivers))
        unit = design.output.unit
        summary = report.summary(result, design.output.shown)
        summary["figure"] = str(report.write_figure(result, args.out, design.output.shown,
                                                    unit, args.force))
    print(json_text(summary) if args.json else report.text(summary, unit))
    return 0


def cmd_fmu(args) -> int:
    from nacgen import fmi, pipeline

    design = pipeline.prepare(args.design, cache=True)
    out = Path(args.out or f"{design.spec.name}.fmu")
    if out.suffix != ".fmu":
        raise NacgenError(f"--out {out}: an FMU's file name ends in .fmu")
    paths = {"controller": out, "plant": out.with_name(f"{out.stem}_plant.fmu")}
    kinds = ("controller", "plant") if args.plant else ("controller",)
    start = time.perf_counter()
    built = [pipeline.fmu(design, kind, args.fmi, args.precision) for kind in kinds]
    for unit in built:  # all built before any is written
        fmi.write(unit, paths[unit.kind])
    elapsed = time.perf_counter() - start
    if args.json:
        print(json_text({"fmus": [u.summary(paths[u.kind]) for u in built],
                         "build_s": round(elapsed, 3)}, indent=1))
    else:
        for u in built:
            print(f"wrote {paths[u.kind]}: the {u.kind} of {design.spec.name}, FMI {u.version}.0 "
                  f"co-simulation, {u.precision} C, {u.platform}, {len(u.archive)} bytes, "
                  f"token {u.token}")
        print(f"({elapsed:.1f} s; README, 'Use it in your simulator')")
    return 0


def cmd_report(args) -> int:
    from nacgen.report import write_report

    out, ev = write_report(args.out, args.design, args.force, montecarlo=args.montecarlo,
                           target=args.target, runs=args.runs, generated=args.generated)
    skipped = [s for s in ("montecarlo", "target", "misra") if getattr(ev, s) is None]
    print(f"wrote {out}" + (f" (not applicable: {', '.join(skipped)})" if skipped else ""))
    return 0


def cmd_new(args) -> int:
    from nacgen.starter import write_starter

    design, plant = write_starter(args.name, args.dir, args.relative_degree, args.sample_time)
    print(f"wrote {design} and {plant}; next: nacgen generate {design}")
    return 0


#: The handler of each command of :data:`nacgen.arguments.COMMANDS`.
HANDLERS = {
    "generate": cmd_generate,
    "check": cmd_check,
    "simulate": cmd_simulate,
    "montecarlo": cmd_montecarlo,
    "validate": cmd_validate,
    "bench": cmd_bench,
    "target": cmd_target,
    "tune": cmd_tune,
    "margin": cmd_margin,
    "fmu": cmd_fmu,
    "report": cmd_report,
    "new": cmd_new,
    "demo": cmd_demo,
}


def build_parser() -> argparse.ArgumentParser:
    """The ``nacgen`` parser (:func:`nacgen.arguments.build_parser`) bound to the handlers."""
    return arguments.build_parser(HANDLERS, __doc__)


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
        for message in arguments.deprecations(args):
            warnings.warn(message, NacgenDeprecationWarning, stacklevel=1)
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
