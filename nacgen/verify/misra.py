"""MISRA C:2012 findings on a design's generated C (cppcheck's misra addon) and their record.

:func:`analyse` runs cppcheck with the misra addon (:data:`CPPCHECK_ARGS`) on the
design's C files (step, plant, drivers, main) and counts the findings per file
and rule. A count is the number of source lines with a finding of that rule:
cppcheck reports a message once per line. cppcheck's own style findings are
counted too, as ``cppcheck/<id>``.

The deviation record, ``docs/misra/<name>.json`` (counts) and ``<name>.md`` (the
table with a rationale per rule), is written by::

    python -m nacgen.verify.misra generated/<name> --out docs/misra

The rationales are data, not code: ``rationale.toml`` in the record's folder
(:data:`RATIONALE_FILE`), one entry per rule.

Choices (measured on the committed designs' C with cppcheck 2.10):

* ``--max-configs=1``: only the configuration the code is compiled in (no
  ``CASADI_*``/``_WIN32`` macros defined), instead of cppcheck's 12 ``#ifdef``
  combinations;
* ``--performance-valueflow-max-time=0 --valueflow-max-iterations=0``: cppcheck's
  value-flow analysis of CasADi's one 3000-line function takes most of a minute;
  the misra findings were identical with and without it (8 s instead of 48 s);
* the addon gets a rules file of placeholder texts (:func:`placeholder_rule_texts`,
  no MISRA text: that is licensed and not shipped). Without one, every finding
  has the same message, "misra violation (use --rule-texts...)", and cppcheck
  drops all but the first finding of a line whatever its rule (on one design it
  hid e.g. 163 lines of rule 15.6 in the step and all of rule 18.4);
* the files are analysed in a temporary copy, because cppcheck writes its
  ``.dump`` files (the addon's input) beside the sources.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import sys
import tempfile
import tomllib
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from nacgen.errors import BuildError, NacgenError
from nacgen.fileio import write_file
from nacgen.native.toolchain import run_checked
from nacgen.verify.hardening import design_sources

#: cppcheck's arguments besides the addon and the files (see the module docstring).
CPPCHECK_ARGS = ("--std=c99", "--enable=style", "--max-configs=1",
                 "--performance-valueflow-max-time=0", "--valueflow-max-iterations=0",
                 "--quiet", "--template={file}|{line}|{severity}|{id}|{message}")
#: The addon: misra.py with the rules file, as written by :func:`write_addon_config`.
ADDON_CONFIG = "misra.json"
RULE_TEXTS = "misra-rule-texts.txt"
_FINDING = re.compile(r"^(?P<file>[^|]+)\|(?P<line>\d+)\|(?P<severity>\w+)\|(?P<id>[\w.-]+)"
                      r"\|(?P<message>.*)$")
_PLACEHOLDER = "Text of MISRA C:2012 rule {} not available"
#: cppcheck ids that mean the analysis itself failed.
ANALYSIS_FAILURES = frozenset({"syntaxError", "internalError", "internalAstError",
                               "cppcheckError", "preprocessorErrorDirective", "unknownMacro"})
_ADDON_FAILURES = ("Did not find addon", "Failed to execute addon", "Bailing out from analysis")
#: The rationales of the rules, beside the record they explain.
RATIONALE_FILE = "rationale.toml"


def load_rationale(folder: str | Path) -> dict[str, str]:
    """``{rule: rationale}`` from ``<folder>/rationale.toml``.

    Raises
    ------
    BuildError
        The file is missing or not TOML with a ``[rules]`` table of strings.
    """
    path = Path(folder) / RATIONALE_FILE
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise BuildError(f"cannot read {path} ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise BuildError(f"{path}: not valid TOML ({exc})") from None
    rules = table.get("rules")
    if not isinstance(rules, dict) or not all(isinstance(v, str) for v in rules.values()):
        raise BuildError(f"{path}: expected a [rules] table of strings")
    return rules

@dataclass(frozen=True)
class CppcheckFinding:
    """One finding of cppcheck (``rule`` is the MISRA rule number or ``cppcheck/<id>``)."""

    file: str
    line: int
    severity: str
    id: str

    @property
    def rule(self) -> str:
        prefix = "misra-c2012-"
        return self.id[len(prefix):] if self.id.startswith(prefix) else f"cppcheck/{self.id}"


def find_cppcheck() -> str:
    """The cppcheck program.

    Raises
    ------
    BuildError
        cppcheck is not installed.
    """
    path = shutil.which("cppcheck")
    if path is None:
        raise BuildError("cppcheck not found (apt-get install -y cppcheck)")
    return path


def cppcheck_version() -> str:
    """``cppcheck --version``, e.g. ``Cppcheck 2.10``."""
    return run_checked([find_cppcheck(), "--version"], "cppcheck --version").stdout.strip()


def misra_files(folder: str | Path, name: str | None = None) -> list[Path]:
    """The C files of the design in ``folder`` that are analysed (headers come along)."""
    sources = design_sources(folder, name)
    return [*sources.library, sources.main]


def parse_output(text: str) -> list[CppcheckFinding]:
    """The findings in cppcheck's ``--template`` output; informational lines are skipped.

    Raises
    ------
    BuildError
        The addon did not run, or cppcheck could not analyse a file.
    """
    findings = []
    for line in text.splitlines():
        if any(marker in line for marker in _ADDON_FAILURES):
            raise BuildError(f"cppcheck: {line.strip()}")
        match = _FINDING.match(line.strip())
        if match is None or match["severity"] == "information":
            continue
        finding = CppcheckFinding(Path(match["file"]).name, int(match["line"]),
                                  match["severity"], match["id"])
        if finding.id in ANALYSIS_FAILURES:
            raise BuildError(f"cppcheck could not analyse {finding.file}:{finding.line} "
                             f"({finding.id})")
        if finding.id.startswith("misra-") and match["message"] != _PLACEHOLDER.format(
                finding.rule):
            raise BuildError(f"the misra addon did not read the rules file ({finding.file}:"
                             f"{finding.line}: {match['message']})")
        findings.append(finding)
    return findings


def placeholder_rule_texts() -> str:
    """A rules file in the addon's format whose text for rule X.Y is a placeholder.

    Gives each rule its own message (see the module docstring) without any MISRA text.
    """
    lines = ["Appendix A Summary of guidelines", ""]
    for major in range(1, 23):
        for minor in range(1, 21):
            lines += [f"Rule {major}.{minor}", "-",
                      _PLACEHOLDER.format(f"{major}.{minor}")]
    return "\n".join([*lines, "Appendix B", ""])


def write_addon_config(folder: Path) -> Path:
    """Write the rules file and the addon configuration into ``folder``; the config's path."""
    texts = folder / RULE_TEXTS
    texts.write_text(placeholder_rule_texts())
    config = folder / ADDON_CONFIG
    config.write_text(json.dumps({"script": "misra.py", "args": [f"--rule-texts={texts}"]}))
    return config


def run_cppcheck(files: Sequence[str | Path], timeout: float = 600) -> list[CppcheckFinding]:
    """cppcheck's findings on ``files``, analysed in a temporary copy of their folders' C files.

    Raises
    ------
    BuildError
        cppcheck is missing, fails, or the addon or the analysis failed.
    """
    cppcheck = find_cppcheck()
    with tempfile.TemporaryDirectory(prefix="nacgen-misra-") as tmp:
        names = []
        for path in map(Path, files):
            for sibling in path.parent.glob("*.h"):
                shutil.copy2(sibling, tmp)
            shutil.copy2(path, tmp)
            names.append(path.name)
        config = write_addon_config(Path(tmp))
        proc = run_checked([cppcheck, f"--addon={config.name}", *CPPCHECK_ARGS, *names],
                           "cppcheck", timeout=timeout, cwd=tmp)
    return parse_output(proc.stderr + "\n" + proc.stdout)


def rule_counts(findings: Sequence[CppcheckFinding]) -> dict[str, dict[str, int]]:
    """``{file: {rule: count}}``, files and rules sorted (rules numerically)."""
    per_file: dict[str, Counter] = {}
    for f in findings:
        per_file.setdefault(f.file, Counter())[f.rule] += 1
    return {file: {rule: counts[rule] for rule in sorted(counts, key=rule_key)}
            for file, counts in sorted(per_file.items())}


def rule_key(rule: str) -> tuple:
    """Sort key: MISRA rules by number (2.2 < 10.3), then cppcheck ids."""
    if re.fullmatch(r"\d+(\.\d+)*", rule):
        return (0, tuple(int(p) for p in rule.split(".")), "")
    return (1, (), rule)


def analyse(folder: str | Path, name: str | None = None) -> dict[str, dict[str, int]]:
    """``{file: {rule: count}}`` of the design's C files in ``folder``."""
    return rule_counts(run_cppcheck(misra_files(folder, name)))


@dataclass(frozen=True)
class Comparison:
    """Differences of current counts from the record."""

    new: list[tuple[str, str, int]]             # (file, rule, count) absent from the record
    grown: list[tuple[str, str, int, int]]      # (file, rule, recorded, current)

    @property
    def ok(self) -> bool:
        return not self.new and not self.grown


def compare(recorded: dict[str, dict[str, int]], current: dict[str, dict[str, int]]
            ) -> Comparison:
    """Rules present now but not recorded for a file, and recorded rules whose count grew."""
    new, grown = [], []
    for file, counts in current.items():
        known = recorded.get(file, {})
        for rule, count in counts.items():
            if rule not in known:
                new.append((file, rule, count))
            elif count > known[rule]:
                grown.append((file, rule, known[rule], count))
    return Comparison(new, grown)


def make_record(folder: str | Path, name: str | None = None) -> dict:
    """The record of the design in ``folder``: tool, command and counts."""
    folder = Path(folder)
    return {"design": name or folder.name, "tool": cppcheck_version(),
            "command": ["cppcheck", f"--addon={ADDON_CONFIG}", *CPPCHECK_ARGS,
                        *(p.name for p in misra_files(folder, name))],
            "files": analyse(folder, name)}


def regenerate_command(name: str) -> str:
    """The command that rewrites the committed record of design ``name``."""
    return f"python -m nacgen.verify.misra generated/{name} --out docs/misra"


def render_markdown(record: dict, regenerate: str, rationale: dict[str, str]) -> str:
    """The deviation record as Markdown: the table of counts per file and the rationales.

    Raises
    ------
    BuildError
        A rule has no entry in ``rationale`` (write one before recording it).
    """
    files = list(record["files"])
    rules = sorted({r for counts in record["files"].values() for r in counts}, key=rule_key)
    own = sorted({r for f, counts in record["files"].items()
                  if f.endswith(("_plant_loop.c", "_sim.c", "_main.c")) for r in counts},
                 key=rule_key)
    missing = [r for r in rules if r not in rationale]
    if missing:
        raise BuildError(f"no rationale for rule(s) {', '.join(missing)}: add them to "
                         f"{RATIONALE_FILE} beside the record")
    lines = [
        f"# MISRA C:2012 deviation record: {record['design']}",
        "",
        "Regenerate (after `nacgen generate`, from the project folder):",
        "",
        "```",
        regenerate,
        "```",
        "",
        f"Tool: {record['tool']} with its misra addon, run in a temporary copy of the files as",
        "`" + " ".join(record["command"]) + "`",
        f"(`{ADDON_CONFIG}` runs `misra.py` with a rules file of placeholder texts, so that",
        "each rule has its own message; see `nacgen/verify/misra.py`). A count is the number of",
        "lines with a finding of the rule. Rules prefixed `cppcheck/` are cppcheck's own style",
        "findings. `tests/test_misra.py` fails when a rule appears that is not recorded for a",
        "file, or when a recorded count grows.",
        "",
        "The step and plant files are CasADi's code generator's output: their findings can be",
        "removed only in CasADi (or by post-processing). The plant loop, drivers and main come",
        "from nacgen's own templates (`nacgen/codegen/templates/`), which nacgen can change; the",
        "rules found there: " + (", ".join(own) if own else "none") + ".",
        "",
        "| rule | " + " | ".join(f"`{f}`" for f in files) + " | rationale or fix |",
        "| --- | " + " | ".join("---:" for _ in files) + " | --- |",
    ]
    for rule in rules:
        counts = [str(record["files"][f].get(rule, "")) for f in files]
        lines.append(f"| {rule} | " + " | ".join(counts) + f" | {rationale[rule]} |")
    totals = [str(sum(record["files"][f].values())) for f in files]
    lines += ["| total | " + " | ".join(totals) + " | |", ""]
    return "\n".join(lines)


def write_record(folder: str | Path, out_dir: str | Path, name: str | None = None
                 ) -> tuple[Path, Path]:
    """Write ``<out_dir>/<name>.json`` and ``.md`` for the design in ``folder``."""
    record = make_record(folder, name)
    out_dir = Path(out_dir)
    markdown = render_markdown(record, regenerate_command(record["design"]),
                               load_rationale(out_dir))
    json_path, md_path = out_dir / f"{record['design']}.json", out_dir / f"{record['design']}.md"
    write_file(json_path, json.dumps(record, indent=1) + "\n")
    write_file(md_path, markdown)
    return json_path, md_path


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m nacgen.verify.misra FOLDER [--out DIR] [--name NAME]``: write the record."""
    parser = argparse.ArgumentParser(prog="python -m nacgen.verify.misra",
                                     description="Write the MISRA deviation record of a design.")
    parser.add_argument("folder", help="generated folder, e.g. generated/NAME")
    parser.add_argument("--out", default="docs/misra", help="record folder (docs/misra)")
    parser.add_argument("--name", default=None, help="design name (default: folder name)")
    args = parser.parse_args(argv)
    try:
        for path in write_record(args.folder, args.out, args.name):
            print(path)
    except NacgenError as exc:
        print(f"nacgen: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
