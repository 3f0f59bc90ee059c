"""Identity: the design file, its plant module and every generated file by SHA-256, the
versions of nacgen, CasADi and python-control, and the command that wrote the report."""

from __future__ import annotations

import hashlib
import platform
from pathlib import Path

from nacgen import __version__
from nacgen.fileio import MANIFEST
from nacgen.report import html
from nacgen.report.evidence import Evidence
from nacgen.report.section import Section


def sha256(path: Path) -> str:
    """The SHA-256 of a file's bytes, in hex."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def design_files(ev: Evidence) -> list[Path]:
    """The design file and the plant modules it names (``file.py:function``)."""
    spec = ev.design.spec
    base = ev.design_file.resolve().parent
    modules = {reference.partition(":")[0] for reference in (spec.plant, spec.model,
                                                             spec.scenarios) if reference}
    found = [base / m for m in sorted(modules) if m.endswith(".py") and (base / m).is_file()]
    return [ev.design_file, *found]


def generated_files(ev: Evidence) -> list[Path]:
    """Every file of the generated folder, by name (its manifest too; no temporary file of
    a write under way)."""
    return sorted(p for p in ev.generated.iterdir() if p.is_file()
                  and (not p.name.startswith(".") or p.name == MANIFEST))


def versions() -> dict[str, str]:
    """The versions of this run's toolchain."""
    import casadi
    import control
    import numpy

    return {"nacgen": __version__, "casadi": casadi.__version__,
            "python-control": control.__version__, "numpy": numpy.__version__,
            "python": platform.python_version()}


def report_command(ev: Evidence) -> str:
    """The ``nacgen report`` command line of this report (its options)."""
    opts = ev.options
    parts = ["nacgen", "report", str(ev.design_file)]
    for flag, key in (("--montecarlo", "montecarlo"), ("--target", "target"),
                      ("--runs", "runs"), ("--generated", "generated")):
        if opts.get(key) is not None:
            parts += [flag, str(opts[key])]
    return " ".join(parts)


def section(ev: Evidence) -> Section:
    files = [("design", p) for p in design_files(ev)] + [("generated", p)
                                                         for p in generated_files(ev)]
    table = html.table(("file", "role", "SHA-256"),
                       [(ev.shown(p), role, sha256(p)) for role, p in files],
                       caption="The design's files and the generated code, by digest")
    made = ev.record.get("versions", {})
    tools = html.table(("tool", "this report", "the generated code"),
                       [(name, version, made.get({"python-control": "control"}.get(name, name),
                                                 "-"))
                        for name, version in versions().items()],
                       caption="Versions")
    body = (html.paragraph(f"Design {ev.design.spec.name} from {ev.design_file}; generated "
                           f"code in {ev.shown(ev.generated)} "
                           f"({ev.record.get('generated_by', '')}). Paths are relative to "
                           f"the project folder {ev.project.name}/.")
            + table + tools)
    return Section("identity", "Identity", body,
                   (f"nacgen check {ev.design_file}", report_command(ev)))
