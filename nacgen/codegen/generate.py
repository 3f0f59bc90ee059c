"""Code generation: the controller step as C (CasADi CodeGenerator), its serialised
Function and the design record, written atomically into ``generated/<name>/``.

Files of a design ``NAME``:

* ``NAME_step.c``, ``NAME_step.h`` - C99 source and header (``casadi_int`` is
  ``long long int``, outputs dense);
* ``NAME_step.casadi`` - the step serialised with ``Function.save``;
* ``design_record.json`` - every matrix, eigenvalue and parameter.

Generation is deterministic: regenerating gives byte-identical files, and
:func:`check` compares the committed files with a fresh generation.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import casadi as ca

from nacgen.codegen.record import design_record, dumps
from nacgen.errors import GenerationError

#: Options of CasADi's CodeGenerator.
CODEGEN_OPTIONS = {"with_header": True, "casadi_int": "long long int", "casadi_real": "double"}
RECORD_FILE = "design_record.json"


def file_names(name: str) -> tuple[str, ...]:
    """Names of the generated files of design ``name``."""
    return (f"{name}_step.c", f"{name}_step.h", f"{name}_step.casadi", RECORD_FILE)


def render(prepared) -> dict[str, bytes]:
    """Generate every file of ``prepared`` in memory: file name -> content."""
    fn = prepared.step.function
    with tempfile.TemporaryDirectory(prefix="nacgen-gen-") as tmp:
        cg = ca.CodeGenerator(f"{fn.name()}.c", CODEGEN_OPTIONS)
        cg.add(fn)
        cg.generate(tmp + os.sep)
        fn.save(os.path.join(tmp, f"{fn.name()}.casadi"))
        Path(tmp, RECORD_FILE).write_text(dumps(design_record(prepared)), encoding="utf-8")
        files = {n: Path(tmp, n).read_bytes() for n in file_names(prepared.spec.name)}
    return files


def write(prepared, out_dir: str | Path) -> Path:
    """Write the generated files of ``prepared`` into ``out_dir``, atomically.

    The files are written into a temporary sibling folder which then replaces
    ``out_dir`` by renames, so an interrupted run leaves either the old or the
    new folder, never a half-written one.
    """
    out_dir = Path(out_dir)
    files = render(prepared)
    parent = out_dir.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.tmp-", dir=parent))
        tmp.chmod(0o755)  # mkdtemp makes it private; the result is an ordinary folder
    except OSError as exc:
        raise GenerationError(f"cannot write into {parent} ({exc.strerror})") from None
    try:
        for name, content in files.items():
            (tmp / name).write_bytes(content)
        old = None
        if out_dir.exists():
            old = parent / f".{out_dir.name}.old-{os.getpid()}"
            os.replace(out_dir, old)
        os.replace(tmp, out_dir)
        if old is not None:
            shutil.rmtree(old)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise GenerationError(f"cannot write {out_dir} ({exc.strerror})") from None
    return out_dir


def check(prepared, out_dir: str | Path) -> list[str]:
    """Names of the files in ``out_dir`` that differ from a fresh generation (or are missing)."""
    out_dir = Path(out_dir)
    differing = []
    for name, content in render(prepared).items():
        path = out_dir / name
        if not path.is_file() or path.read_bytes() != content:
            differing.append(str(path))
    return differing
