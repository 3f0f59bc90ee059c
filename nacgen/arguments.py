"""The arguments of the nacgen command line: one table of commands, shared option helpers.

:data:`COMMANDS` lists each command once (its name, help, design argument and the
function adding its own options); the options several commands share (``--generated``,
``--force``, ``--precision``, ``--set``, the TLS files) are added by one helper each, so
a flag means one thing wherever it appears. :mod:`nacgen.cli` binds each command to its
handler (:func:`build_parser`). Light: no stage of the pipeline is imported here.

``--out`` is where a command writes its results (:func:`with_out`): a results folder,
except where the result is one file (tune: the tuned design file, fmu: the ``.fmu``,
report: the ``.html``). generate and check write no results but a generated folder:
their ``--out`` is nacgen 0.1's spelling of ``--generated``, kept with a deprecation
warning (:data:`DEPRECATED_FLAGS`, warned by :func:`deprecations`).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from dataclasses import dataclass

from nacgen.choices import BACKENDS, PRECISIONS
from nacgen.montecarlo.spec import CHUNK_SIZE
from nacgen.target.mcu import MCUS

GENERATED_HELP = ("generated folder (default: <project>/generated/NAME when the design "
                  "file is in <project>/design/ and <project>/generated exists, else "
                  "generated/NAME next to the design file)")
SET_HELP = ("override a runtime parameter's default, e.g. --set gamma_w=0.2 (the step's "
            "gains, limits, model estimates, the true plant's parameters or its run "
            "quantities as in [true_plant], e.g. input_gain); repeatable")
OPTIONAL_DESIGN_HELP = ("design file (TOML); default: [tool.nacgen] default-design of "
                        "./pyproject.toml, else nacgen's bundled example (its generated "
                        "files in ./generated/)")


def assignment(text: str) -> tuple[str, float]:
    """An argparse type: ``NAME=VALUE`` with a number."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    try:
        number = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{name}: {value!r} is not a number") from None
    if not math.isfinite(number):
        raise argparse.ArgumentTypeError(f"{name}: {value!r} is not finite")
    return name.strip(), number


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


def factor(text: str) -> float:
    """An argparse type: a number >= 1, or ``inf`` (no limit)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value >= 1:
        raise argparse.ArgumentTypeError(f"must be >= 1 (or inf), got {text}")
    return value


def count(text: str) -> int:
    """An argparse type: an integer >= 1."""
    return _integer(text, 1)


def natural(text: str) -> int:
    """An argparse type: an integer >= 0."""
    return _integer(text, 0)


#: Deprecated spellings: (command, flag) -> what to write instead.
DEPRECATED_FLAGS = {("generate", "--out"): "--generated", ("check", "--out"): "--generated"}


class _DeprecatedFlag(argparse.Action):
    """Stores like ``store`` and notes the deprecated flag used (:func:`deprecations`)."""

    def __call__(self, parser, namespace, values, option_string=None):
        setattr(namespace, self.dest, values)
        used = list(getattr(namespace, "deprecated", None) or [])
        namespace.deprecated = [*used, option_string]


def deprecations(args: argparse.Namespace) -> list[str]:
    """The messages of the deprecated flags ``args`` used (:data:`DEPRECATED_FLAGS`)."""
    return [f"{args.command} {flag} is deprecated (removed in nacgen 0.3): use "
            f"{DEPRECATED_FLAGS[(args.command, flag)]}; --out names a command's results"
            for flag in getattr(args, "deprecated", None) or []]


def with_generated(p: argparse.ArgumentParser, out_alias: bool = False) -> None:
    """``--generated DIR`` (and, for generate/check, 0.1's ``--out`` spelling of it,
    deprecated)."""
    p.add_argument("--generated", help=GENERATED_HELP)
    if out_alias:
        p.add_argument("--out", dest="generated", action=_DeprecatedFlag,
                       help="deprecated: --generated (nacgen 0.1's spelling)")


def with_out(p: argparse.ArgumentParser, what: str, default: str | None = None,
             file: bool = False) -> None:
    """``--out``: where the command writes its results, a folder (``file``: one file)."""
    kind = "results file" if file else "results folder"
    shown = f" (default: {default})" if default and "default" not in what else ""
    p.add_argument("--out", default=default, metavar="FILE" if file else "DIR",
                   help=f"{kind}: {what}{shown}")


def with_force(p: argparse.ArgumentParser, what: str) -> None:
    """``--force``: write over ``what`` (refused otherwise, before any work)."""
    p.add_argument("--force", action="store_true",
                   help=f"write even over {what} (refused otherwise, before any work)")


def with_tls(p: argparse.ArgumentParser) -> None:
    """The certificate files of a ``tls://`` scheduler."""
    for flag, what in (("--tls-ca-file", "the certificate authority of a tls:// "
                                         "scheduler's cluster (PEM)"),
                       ("--tls-cert", "this client's certificate for a tls:// scheduler"),
                       ("--tls-key", "this client's private key (unless in --tls-cert)")):
        p.add_argument(flag, metavar="FILE", help=what)


def with_precision(p: argparse.ArgumentParser, what: str) -> None:
    """``--precision double|float`` of the generated C."""
    p.add_argument("--precision", choices=PRECISIONS,
                   help=f"{what} (default: the design file's [codegen] precision, "
                        f"else double)")


def with_set(p: argparse.ArgumentParser) -> None:
    """``--set NAME=VALUE``, repeatable: a runtime parameter or a run quantity."""
    p.add_argument("--set", action="append", type=assignment, metavar="NAME=VALUE",
                   help=SET_HELP)


def _generate(p: argparse.ArgumentParser) -> None:
    """The options of ``nacgen generate``."""
    with_generated(p, out_alias=True)
    with_precision(p, "scalar type of the generated C")
    with_force(p, "a target that is not a generated folder nacgen wrote")


def _check(p: argparse.ArgumentParser) -> None:
    """The options of ``nacgen check``."""
    with_generated(p, out_alias=True)
    with_precision(p, "precision the files were generated in")


def _simulate(p: argparse.ArgumentParser) -> None:
    """The options of ``nacgen simulate``."""
    p.add_argument("--scenario", help="a scenario of the design's library (default: nominal)")
    p.add_argument("--backend", default="compiled", choices=BACKENDS)
    p.add_argument("--no-nn", action="store_true", help="switch the network off")
    p.add_argument("--duration", type=seconds, help="simulated time, s (default: the scenario's)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", help="write a figure to this PNG file")
    with_out(p, "the run's figure and summary.json (a generated folder here means "
                "--generated, as in nacgen 0.1; deprecated)")
    with_generated(p)
    with_precision(p, "precision of the generated C the compiled backend runs")
    with_set(p)
    p.add_argument("--allow-unhealthy", action="store_true",
                   help="exit 0 even when the run is not healthy (exploratory runs)")
    p.add_argument("--case", metavar="DIR:INDEX",
                   help="replay run INDEX of the Monte Carlo campaign in DIR exactly (in the "
                        "generated C loop, as the campaign ran it)")
    with_force(p, "an --out that is not a simulation folder nacgen wrote, a --plot file "
                  "that is not a figure nacgen wrote")


def _montecarlo(p: argparse.ArgumentParser) -> None:
    """The options of ``nacgen montecarlo``."""
    p.add_argument("--runs", type=count, help="number of runs N (default on --resume: the "
                   "campaign's)")
    p.add_argument("--seed", type=natural, help="seed S: run i draws from SeedSequence(S, "
                   "spawn_key=(i,)) (default 0; on --resume the campaign's)")
    p.add_argument("--workers", type=count, help="local worker processes, one thread each "
                   "(default and most: one per usable core)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="tcp://host:port or tls://host:port (with --tls-*) of a running Dask "
                        "scheduler to use instead")
    p.add_argument("--ship", choices=("path", "upload"), default="path",
                   help="how workers get the design and library: their paths (shared file "
                        "system, default) or Dask's upload")
    with_out(p, "the campaign: runs.csv, summary.json, summary.md, chunks", "montecarlo-out")
    p.add_argument("--resume", action="store_true",
                   help="finish the interrupted campaign in --out (same table)")
    p.add_argument("--chunk-size", type=count,
                   help=f"runs per task, one C call each (default {CHUNK_SIZE})")
    p.add_argument("--inline", action="store_true", help="no Dask: run the chunks in this "
                   "process (debugging)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--figures", action="store_true",
                   help="also render figures/ (histograms, scatter matrix; matplotlib, seconds "
                        "for a large campaign; with --resume of a finished campaign: add them)")
    with_generated(p)
    with_set(p)
    with_tls(p)
    with_force(p, "an --out holding files that are no campaign's (they are kept)")


def _validate(p: argparse.ArgumentParser) -> None:
    """The options of ``nacgen validate``."""
    with_out(p, "a figure per scenario, summary.json, summary.md", "validate-out")
    p.add_argument("--duration", type=seconds, help="cap every scenario at this many seconds")
    with_generated(p)
    with_set(p)
    p.add_argument("--allow-unhealthy", action="store_true",
                   help="exit 0 even when a run expected healthy is not")
    with_force(p, "an --out that is not a validation folder nacgen wrote")


def _bench(p: argparse.ArgumentParser) -> None:
    """The options of ``nacgen bench``."""
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--repeats", type=count, default=5, help="timed repetitions (median reported)")
    with_generated(p)
    with_set(p)


def _target(p: argparse.ArgumentParser) -> None:
    """The options of ``nacgen target``."""
    p.add_argument("--mcu", default="cortex-m4f", choices=tuple(MCUS))
    with_precision(p, "scalar type of the target build")
    p.add_argument("--scenario", default="nominal",
                   help="the scenario whose step inputs the PIL replays (default: nominal)")
    p.add_argument("--exact", action="store_true",
                   help="PIL bit for bit: one portable exp linked on host and target")
    with_out(p, "the report, the images and their maps", "target-out")
    p.add_argument("--json", action="store_true", help="print the report as one JSON object")
    with_set(p)
    with_force(p, "an --out that is not a target folder nacgen wrote")


def _tune(p: argparse.ArgumentParser) -> None:
    """The options of ``nacgen tune``."""
    p.add_argument("--budget", type=count, required=True,
                   help="evaluations (each: the whole library, NN on and off, in C)")
    p.add_argument("--workers", type=count, default=1,
                   help="local worker processes (Dask; 1: in this process; at most the "
                        "usable cores)")
    p.add_argument("--scheduler", help="tcp://host:port or tls://host:port (with --tls-*) of "
                                       "a running Dask scheduler")
    with_out(p, "the tuned design file (default: DESIGN.tuned.toml beside the design file; "
                "the design file itself is never changed unless named here)", file=True)
    p.add_argument("--name", help="the tuned design's name, its generated/NAME (default: the "
                                  "--out file's stem when it is a C identifier, else "
                                  "NAME_tuned), so the original's generated code is kept")
    p.add_argument("--seed", type=int, default=1, help="seed of the search (default 1)")
    p.add_argument("--json", action="store_true", help="print the report as one JSON object")
    with_set(p)
    with_tls(p)
    with_force(p, "an --out file that exists")


def _margin(p: argparse.ArgumentParser) -> None:
    """The options of ``nacgen margin``."""
    p.add_argument("--scenario", default="margin",
                   help="scenario whose runs are perturbed (default 'margin': the design's, or "
                        "a step to a tenth of the nominal peak)")
    p.add_argument("--no-nn", action="store_true",
                   help="switch the network off; also the linear loop's margins")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--factor", type=factor, default=3.0,
                   help="a run fails when max |y_ideal - y| exceeds this times the reference "
                        "run's (default 3; inf: no error limit)")
    p.add_argument("--hold", type=seconds, default=60.0,
                   help="seconds the command is held after its last change (default 60)")
    p.add_argument("--resolution", type=seconds,
                   help="delay resolution, s (default a tenth of the sample time)")
    with_out(p, "the figure", "margin-out")
    with_generated(p)
    with_precision(p, "precision of the generated C the runs use")
    with_set(p)
    with_force(p, "a figure in --out that nacgen did not write there")


def _fmu(p: argparse.ArgumentParser) -> None:
    """The options of ``nacgen fmu``."""
    p.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                   help="FMI version of the FMU (default 2)")
    with_precision(p, "precision of the generated C in the FMU")
    with_out(p, "the FMU (default: NAME.fmu); with --plant the plant's is written beside "
                "it as <stem>_plant.fmu", file=True)
    p.add_argument("--plant", action="store_true",
                   help="also write the true plant (input delay, actuator limits, physical "
                        "parameters) as a second FMU, to assemble the closed loop")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _report(p: argparse.ArgumentParser) -> None:
    """The options of ``nacgen report``."""
    with_out(p, "the HTML report", "report.html", file=True)
    p.add_argument("--montecarlo", metavar="DIR",
                   help="a finished campaign folder of nacgen montecarlo to report")
    p.add_argument("--runs", type=count,
                   help="run a small Monte Carlo campaign of N runs for the report instead")
    p.add_argument("--target", metavar="DIR", help="a folder of nacgen target to report")
    with_generated(p)
    with_force(p, "an --out file that is not a report nacgen wrote")


def _new(p: argparse.ArgumentParser) -> None:
    """The options of ``nacgen new``."""
    p.add_argument("name", help="design name (an identifier)")
    p.add_argument("--dir", default="design", help="folder of the two files (default: design)")
    p.add_argument("--relative-degree", type=int, default=1, choices=(1, 2, 3),
                   help="r of the starter plant and design (default: 1)")
    p.add_argument("--sample-time", type=seconds, default=0.01,
                   help="controller sample time, s (default: 0.01); the design's poles and "
                   "gains are derived from it and r")


def _demo(p: argparse.ArgumentParser) -> None:
    """The options of ``nacgen demo``."""
    with_out(p, "the figure", "demo-out")
    with_generated(p)
    with_force(p, "a nominal.png in --out that nacgen did not write there")


@dataclass(frozen=True)
class Command:
    """One command: its name, its help, its design argument and its own options."""

    name: str
    help: str
    options: Callable[[argparse.ArgumentParser], None]
    #: "required", "optional" (default: the project's or the bundled one) or None.
    design: str | None = "required"


#: Every command, in the order ``nacgen --help`` lists them.
COMMANDS: tuple[Command, ...] = (
    Command("generate", "regenerate the C code, Function and design record", _generate),
    Command("check", "fail when the generated files differ from a fresh generation", _check),
    Command("simulate", "run one closed-loop scenario", _simulate),
    Command("montecarlo", "run a Monte Carlo campaign over the design's [uncertainty]",
            _montecarlo),
    Command("validate", "run the scenario library (NN on/off) and write figures", _validate),
    Command("bench", "time the step and the closed loop in every backend",
            _bench, design="optional"),
    Command("target", "cross-build for a Cortex-M core: size, stack, PIL under QEMU", _target),
    Command("tune", "search gains and structure (CMA-ES) for the design's worst case", _tune),
    Command("margin", "time-delay and gain margins by search on the C closed loop", _margin),
    Command("fmu", "write a co-simulation FMU of the controller (and of the plant)", _fmu),
    Command("report", "write one self-contained HTML report of the design's evidence", _report),
    Command("new", "write a starter design file and plant module", _new, design=None),
    Command("demo", "generate, build, run nominal with and without the NN",
            _demo, design="optional"),
)


class _Parser(argparse.ArgumentParser):
    """argparse, with usage errors as one ``nacgen: error:`` line (exit 2)."""

    def error(self, message: str):
        self.exit(2, f"nacgen: error: {self.prog}: {message} (see {self.prog} --help)\n")


def build_parser(handlers: dict[str, Callable], description: str | None = None
                 ) -> argparse.ArgumentParser:
    """The parser of every command of :data:`COMMANDS`, each bound to ``handlers[name]``."""
    parser = _Parser(prog="nacgen", description=description)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true",
                        help="show the traceback of an error (also NACGEN_DEBUG=1)")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for command in COMMANDS:
        p = sub.add_parser(command.name, help=command.help, description=command.help,
                           parents=[common])
        if command.design == "optional":
            p.add_argument("design", nargs="?", default=None, help=OPTIONAL_DESIGN_HELP)
        elif command.design == "required":
            p.add_argument("design", help="design file (TOML)")
        command.options(p)
        p.set_defaults(func=handlers[command.name])
    return parser
