"""The evidence of a report, gathered once, before any HTML is written.

:func:`gather` reads the result files the other commands write (the design record of
``nacgen generate``, ``nacgen validate``'s ``summary.json`` and figures, a Monte Carlo
campaign folder, a ``nacgen target`` folder, the MISRA deviation record), and runs what
has no committed result (the validation campaign, the margins, a small Monte Carlo
campaign with ``runs``) through the same functions the commands call. The sections
(:mod:`nacgen.report.sections`) only format what is here: no number is computed or
typed twice.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from nacgen.codegen.generate import RECORD_FILE
from nacgen.errors import NacgenError
from nacgen.fileio import scratch


class ReportInputError(NacgenError):
    """A folder or file given to ``nacgen report`` is not what it should be."""


@dataclass(frozen=True)
class ValidationEvidence:
    """The rows and figures of a validation campaign, and where they came from.

    Attributes
    ----------
    rows : list of dict
        ``summary.json``: one ``simulate --json`` object per run (scenario, NN on/off).
    figures : dict
        File name -> PNG bytes (``summary.png`` and one per scenario).
    source : Path or None
        The committed folder read, or None when the campaign ran for the report.
    """

    rows: list[dict]
    figures: dict[str, bytes]
    source: Path | None


@dataclass(frozen=True)
class MarginEvidence:
    """``nacgen margin --json``'s object (:func:`nacgen.margins.report.summary`) and its
    figure, for the network on or off."""

    nn: bool
    summary: dict
    figure: bytes


@dataclass(frozen=True)
class CampaignEvidence:
    """A Monte Carlo campaign's ``summary.json``, its figures and manifest (if any)."""

    summary: dict
    figures: dict[str, bytes]
    manifest: dict | None
    source: Path | None  # None: run for the report


@dataclass(frozen=True)
class Evidence:
    """Everything a report shows (see :func:`gather`)."""

    design: object  # PreparedDesign
    design_file: Path
    generated: Path
    record: dict
    project: Path
    validation: ValidationEvidence
    margins: list[MarginEvidence]
    montecarlo: CampaignEvidence | None
    target: dict | None
    target_dir: Path | None
    misra: dict | None
    misra_file: Path | None
    options: dict = field(default_factory=dict)

    def shown(self, path: Path) -> str:
        """``path`` as the report shows it: relative to the project when inside it."""
        try:
            return str(Path(path).resolve().relative_to(self.project.resolve()))
        except ValueError:
            return str(path)


#: Where a project keeps the committed results, relative to its root (the folder holding
#: ``design/``): ``nacgen validate --out``, the MISRA deviation records.
VALIDATION_DIR = Path("docs/validation")
MISRA_DIR = Path("docs/misra")
#: Where a project keeps its designs' margins (``nacgen margin --json --out``):
#: ``NAME_nn.json``/``.png`` and ``NAME_no-nn.json``/``.png``.
MARGINS_DIR = Path("docs/margins")
#: The seed of a campaign run for the report.
REPORT_SEED = 0


def _json(path: Path) -> dict | list:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ReportInputError(f"cannot read {path}: {str(exc).splitlines()[0]}") from None


def _pngs(folder: Path, names) -> dict[str, bytes]:
    return {name: (folder / name).read_bytes() for name in names if (folder / name).is_file()}


def committed_validation(design, project: Path) -> ValidationEvidence | None:
    """``docs/validation/NAME/`` of the project, when it holds a campaign of this design's
    scenario library (every scenario, NN on and off); else None."""
    folder = project / VALIDATION_DIR / design.spec.name
    path = folder / "summary.json"
    if not path.is_file():
        return None
    rows = _json(path)
    if not isinstance(rows, list) or not all(isinstance(r, dict) and "scenario" in r
                                             for r in rows):
        raise ReportInputError(f"{path} is not a validation summary (nacgen validate)")
    if {(r["scenario"], r.get("nn")) for r in rows} != {
            (name, nn) for name in design.scenarios for nn in (True, False)}:
        return None  # another library (an older design): validate again
    names = ["summary.png", *(f"{name}.png" for name in design.scenarios)]
    return ValidationEvidence(rows, _pngs(folder, names), folder)


def run_validation(design, generated: Path) -> ValidationEvidence:
    """The validation campaign run for the report (:func:`nacgen.validation.validate`,
    into a scratch folder whose files are then read)."""
    from nacgen.validation import validate

    with scratch("report-validation") as tmp:
        out = tmp / "validation"
        rows = validate(design, out, progress=False, generated=generated)
        names = sorted(p.name for p in out.glob("*.png"))
        return ValidationEvidence(rows, _pngs(out, names), None)


def committed_margins(design, project: Path) -> list[MarginEvidence] | None:
    """``docs/margins/NAME_nn`` and ``NAME_no-nn`` (JSON and figure) of the project, when
    both are this design's margins on its ``margin`` scenario; else None (run them)."""
    found = []
    for nn, tag in ((True, "nn"), (False, "no-nn")):
        path = project / MARGINS_DIR / f"{design.spec.name}_{tag}.json"
        figure = path.with_suffix(".png")
        if not (path.is_file() and figure.is_file()):
            return None
        summary = _json(path)
        if not isinstance(summary, dict) or summary.get("design") != design.spec.name \
                or summary.get("nn") is not nn or summary.get("scenario") != "margin":
            return None
        found.append(MarginEvidence(nn, summary, figure.read_bytes()))
    return found


def run_margins(design, generated: Path) -> list[MarginEvidence]:
    """The margins with the network on and off, as ``nacgen margin`` computes them."""
    from nacgen import pipeline
    from nacgen.margins import margins, report

    drivers = pipeline.drivers(design, generated)
    out = []
    for nn in (True, False):
        result = margins(design, nn=nn, runner=pipeline.c_runner(design, drivers))
        out.append(MarginEvidence(nn, report.summary(result, design.output.shown),
                                  report.render(result, design.output.shown,
                                                design.output.unit)))
    return out


def _result(folder: Path, option: str, name: str, command: str, keys: tuple[str, ...]
            ) -> dict:
    """The result file ``name`` of a ``command`` folder given as ``option``, with ``keys``."""
    path = folder / name
    if not folder.is_dir():
        raise ReportInputError(f"{option} {folder}: no such folder")
    if not path.is_file():
        raise ReportInputError(f"{option} {folder}: no {name} (not a finished folder of "
                               f"{command})")
    found = _json(path)
    if not isinstance(found, dict) or not all(key in found for key in keys):
        raise ReportInputError(f"{path} is not a result of {command}")
    return found


def read_campaign(folder: Path) -> CampaignEvidence:
    """A Monte Carlo campaign folder (``nacgen montecarlo --out``): its summary, figures
    and manifest."""
    from nacgen.montecarlo.store import read_manifest

    summary = _result(folder, "--montecarlo", "summary.json", "nacgen montecarlo",
                      ("runs", "healthy", "metrics"))
    return CampaignEvidence(summary, _pngs(folder, summary.get("figures", [])),
                            read_manifest(folder), folder)


def run_campaign(design, generated: Path, runs: int) -> CampaignEvidence:
    """A small campaign of ``runs`` runs for the report, in this process (seed
    :data:`REPORT_SEED`), read back from its scratch folder."""
    from nacgen.montecarlo.cluster import ClusterOptions
    from nacgen.montecarlo.engine import campaign_spec
    from nacgen.montecarlo.engine import run_campaign as run

    spec = campaign_spec(design, runs, REPORT_SEED, generated=generated)
    with scratch("report-montecarlo") as tmp:
        out = tmp / "campaign"
        run(spec, design, out, cluster=ClusterOptions(inline=True), progress=False,
            figures=True)
        found = read_campaign(out)
        return CampaignEvidence(found.summary, found.figures, found.manifest, None)


def read_target(folder: Path) -> dict:
    """``report.json`` of a ``nacgen target --out`` folder."""
    return _result(folder, "--target", "report.json", "nacgen target", ("mcu", "stack_bytes"))


def gather(design_file: str | Path, montecarlo: str | Path | None = None,
           target: str | Path | None = None, runs: int | None = None,
           generated: str | Path | None = None) -> Evidence:
    """Read (or compute) the evidence of the design in ``design_file``.

    The generated C must be current (what ``nacgen generate`` writes now): the report
    identifies it by digest.

    Raises
    ------
    ReportInputError
        A given folder holds no result of its command, a result file is unreadable, or
        both ``montecarlo`` and ``runs`` are given.
    GenerationError
        The generated files are missing or stale.
    """
    from nacgen import pipeline

    if montecarlo is not None and runs is not None:
        raise ReportInputError("--montecarlo DIR and --runs N exclude each other: report a "
                               "campaign, or run a small one")
    campaign = read_campaign(Path(montecarlo)) if montecarlo is not None else None
    target_report = read_target(Path(target)) if target is not None else None
    design = pipeline.prepare(design_file, cache=True)
    folder = Path(generated) if generated else pipeline.generated_dir(design)
    pipeline.backend(design, "compiled", folder)  # missing or stale: one-line error
    record = _json(folder / RECORD_FILE)
    project = pipeline.project_root(design)
    validation = committed_validation(design, project) or run_validation(design, folder)
    if runs is not None:
        campaign = run_campaign(design, folder, runs)
    misra_file = project / MISRA_DIR / f"{design.spec.name}.json"
    misra = _json(misra_file) if misra_file.is_file() else None
    return Evidence(design, Path(design_file), folder, record, project, validation,
                    committed_margins(design, project) or run_margins(design, folder),
                    campaign, target_report,
                    None if target is None else Path(target), misra,
                    misra_file if misra is not None else None,
                    {"montecarlo": montecarlo, "target": target, "runs": runs,
                     "generated": generated})
