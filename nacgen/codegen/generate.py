"""Code generation: the controller step as C (CasADi CodeGenerator), its serialised
Function and the design record, written atomically into ``generated/<name>/``.

Files of a design ``NAME``:

* ``NAME_step.c``, ``NAME_step.h`` - C99 source and header (``casadi_int`` is
  ``long long int``, outputs dense);
* ``NAME_step.casadi`` - the step serialised with ``Function.save``;
* ``NAME_plant.c``, ``NAME_plant.h`` - the simulated plant over one sample (RK4),
  for closed-loop simulation in C;
* ``NAME_sim.c``, ``NAME_sim.h`` - nacgen's drivers over the step (closed-loop runs,
  a loop of steps, a batch of controllers), from ``templates/``;
* ``NAME_main.c`` - a stand-alone closed-loop run (for valgrind and sanitizers);
* ``design_record.json`` - every matrix, eigenvalue and parameter.

Generation is deterministic: regenerating gives byte-identical files, and
:func:`check` compares the committed files with a fresh generation.
"""

from __future__ import annotations

import os
import shutil
import string
import tempfile
from importlib import resources
from pathlib import Path

import casadi as ca

from nacgen.codegen.record import design_record, dumps
from nacgen.errors import GenerationError
from nacgen.plant import discrete
from nacgen.plant.discrete import delay_substeps

#: Options of CasADi's CodeGenerator.
CODEGEN_OPTIONS = {"with_header": True, "casadi_int": "long long int", "casadi_real": "double"}
RECORD_FILE = "design_record.json"
#: Largest input delay the C closed-loop driver accepts, in RK4 substeps.
MAX_DELAY_SUBSTEPS = 1024


def file_names(name: str) -> tuple[str, ...]:
    """Names of the generated files of design ``name``."""
    return (f"{name}_step.c", f"{name}_step.h", f"{name}_step.casadi", f"{name}_plant.c",
            f"{name}_plant.h", f"{name}_sim.c", f"{name}_sim.h", f"{name}_main.c", RECORD_FILE)


def c_sources(name: str) -> tuple[str, ...]:
    """The C files that make up the library of design ``name``."""
    return (f"{name}_step.c", f"{name}_plant.c", f"{name}_sim.c")


def _casadi_c(functions: list[ca.Function], stem: str, folder: str) -> None:
    cg = ca.CodeGenerator(f"{stem}.c", CODEGEN_OPTIONS)
    for fn in functions:
        cg.add(fn)
    cg.generate(folder + os.sep)


def driver_sources(prepared) -> dict[str, str]:
    """``NAME_sim.c``, ``NAME_sim.h`` and ``NAME_main.c`` from the templates, for this design."""
    name, step = prepared.spec.name, prepared.step
    sl = step.state_layout.slices()
    fn = step.function
    values = {
        "name": name, "guard": f"{name.upper()}_SIM_H", "nx": fn.numel_in(0),
        "np": fn.numel_in(4), "nybar": fn.numel_in(2), "ndiag": fn.numel_out(2),
        "nxp": prepared.plant.n, "substeps": prepared.spec.plant_substeps,
        "max_delay": MAX_DELAY_SUBSTEPS, "w_offset": sl["W"].start,
        "w_size": sl["W"].stop - sl["W"].start, "v_offset": sl["V"].start,
        "v_size": sl["V"].stop - sl["V"].start,
    }
    ts = prepared.spec.sample_time
    values.update({
        "n_steps": int(round(5.0 / ts)), "ts": repr(ts), "step_deg": 10,
        "step_rad": repr(0.17453292519943295),
        "state0": ", ".join(repr(float(v)) for v in step.initial_state()),
        "params": ", ".join(repr(float(v)) for v in step.default_params),
        "magnitude": repr(prepared.spec.actuator.magnitude_limit),
        "rate": repr(prepared.spec.actuator.rate_limit),
        "delay": delay_substeps(prepared.plant.input_delay, ts, prepared.spec.plant_substeps),
    })
    templates = resources.files("nacgen.codegen") / "templates"
    out = {}
    for template, file in (("sim.c", f"{name}_sim.c"), ("sim.h", f"{name}_sim.h"),
                           ("main.c", f"{name}_main.c")):
        out[file] = string.Template((templates / template).read_text()).substitute(values)
    return out


def render(prepared) -> dict[str, bytes]:
    """Generate every file of ``prepared`` in memory: file name -> content."""
    name, spec = prepared.spec.name, prepared.spec
    fn = prepared.step.function
    plant_fns = [discrete.rk4_sample(prepared.plant, spec.sample_time, spec.plant_substeps,
                                     f"{name}_plant"),
                 discrete.output(prepared.plant, f"{name}_plant_output")]
    with tempfile.TemporaryDirectory(prefix="nacgen-gen-") as tmp:
        _casadi_c([fn], fn.name(), tmp)
        _casadi_c(plant_fns, f"{name}_plant", tmp)
        fn.save(os.path.join(tmp, f"{fn.name()}.casadi"))
        Path(tmp, RECORD_FILE).write_text(dumps(design_record(prepared)), encoding="utf-8")
        for file, text in driver_sources(prepared).items():
            Path(tmp, file).write_text(text, encoding="utf-8")
        files = {n: Path(tmp, n).read_bytes() for n in file_names(name)}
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
