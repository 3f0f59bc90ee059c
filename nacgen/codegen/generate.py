"""Code generation: the controller step as C (CasADi CodeGenerator), its serialised
Function and the design record, written atomically into ``generated/<name>/``.

Files of a design ``NAME``:

* ``NAME_step.c``, ``NAME_step.h`` - C99 source and header (``casadi_int`` is
  ``long long int``, outputs dense, ``casadi_real`` of the precision: double, or float
  with single-precision constants and maths, :mod:`nacgen.codegen.precision`): the whole
  step ``NAME_step``, the split that ``NAME_controller_step`` runs (``NAME_step_update``,
  ``NAME_step_finish``, :mod:`nacgen.codegen.guard_c`) and ``NAME_initial_state``;
* ``NAME_step.casadi`` - the step serialised with ``Function.save``;
* ``NAME_plant.c``, ``NAME_plant.h`` - the simulated plant over one sample (RK4),
  for closed-loop simulation in C;
* ``NAME_controller.c``, ``NAME_controller.h`` - the embedded API: the guarded
  step ``NAME_controller_step`` (the guard's checks and selection of the state in C,
  the held state bit for bit) and
  ``NAME_controller_init``, with the named interface (sizes, state offsets,
  parameter and diagnostic indices, status bits), from ``templates/controller.in.*``;
* ``NAME_plant_loop.c``, ``NAME_plant_loop.h`` - the true plant's side of a closed
  loop, a sample at a time (real actuator, input delay line, unmodelled actuator,
  plant), the run-settings struct and the error codes, from ``templates/plant_loop.in.*``;
* ``NAME_sim.c``, ``NAME_sim.h`` - nacgen's drivers over the step and the plant loop
  (closed-loop runs, a loop of steps, a batch of controllers), from
  ``templates/sim.in.c`` and ``sim.in.h``;
* ``NAME_main.c`` - a stand-alone closed-loop run (for valgrind and sanitizers);
* ``NAME_defaults.h`` - the runtime parameters' defaults as of this generation, for
  ``NAME_main.c`` only: data, not checked for staleness (:data:`RUNTIME_FILES`);
* ``design_record.json`` - every matrix, eigenvalue and structural parameter.

Every C file opens with a line naming the nacgen version and the template (or
CasADi) that wrote it. Generation is deterministic: regenerating gives
byte-identical files, and :func:`check` compares a folder with a fresh generation.

Every C file is in one precision (``GenerationInputs.precision``): a float
generation holds no double constant, call or type (the main's explicit
``(double)`` conversions of ``printf`` arguments aside), which is checked before
anything is written.
"""

from __future__ import annotations

import hashlib
import os
import string
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import casadi as ca

from nacgen import __version__
from nacgen.codegen import interface
from nacgen.codegen import precision as real_type
from nacgen.codegen.guard_c import guard_values
from nacgen.codegen.record import design_record, dumps
from nacgen.controller.step import DIAGNOSTICS, ControllerStep
from nacgen.design.linear import LinearDesign
from nacgen.design.spec import DesignSpec
from nacgen.fileio import scratch, write_folder
from nacgen.outputs import GENERATED
from nacgen.plant import discrete
from nacgen.plant.discrete import MAX_DELAY_SUBSTEPS, delay_substeps
from nacgen.plant.model import Plant, Signal

#: Options of CasADi's CodeGenerator (``casadi_real`` is the precision's type).
CODEGEN_OPTIONS = {"with_header": True, "casadi_int": "long long int", "casadi_real": "double"}
RECORD_FILE = "design_record.json"
#: Length of the stand-alone run of ``NAME_main.c``, s, and its cap in samples (its
#: histories are on the stack: 2000 samples keep it near 300 kB).
MAIN_DURATION = 5.0
MAIN_MAX_STEPS = 2000
#: Start of the stand-alone run's step command, s.
MAIN_STEP_START = 0.1


@dataclass(frozen=True)
class GenerationInputs:
    """What generation needs of a design: its spec, plant, linear parts and step.

    Attributes
    ----------
    spec, plant, linear, step
        The stages' outputs.
    output : Signal
        The plant's output signal (names and units in the C and the record).
    main_command : float
        The step command of ``NAME_main.c``, model units.
    precision : str
        The scalar type of the C: ``"double"`` or ``"float"``.
    """

    spec: DesignSpec
    plant: Plant
    linear: LinearDesign
    step: ControllerStep
    output: Signal
    main_command: float
    precision: str = "double"


def file_names(name: str) -> tuple[str, ...]:
    """Names of the generated files of design ``name``."""
    return (f"{name}_step.c", f"{name}_step.h", f"{name}_step.casadi", f"{name}_controller.c",
            f"{name}_controller.h", f"{name}_plant.c", f"{name}_plant.h",
            f"{name}_plant_loop.c", f"{name}_plant_loop.h", f"{name}_sim.c", f"{name}_sim.h",
            f"{name}_main.c", *runtime_files(name), RECORD_FILE)


def runtime_files(name: str) -> tuple[str, ...]:
    """Generated files of runtime data (defaults), which :func:`check` does not compare."""
    return (f"{name}_defaults.h",)


def c_sources(name: str) -> tuple[str, ...]:
    """The C files that make up the library of design ``name``."""
    return (f"{name}_step.c", f"{name}_controller.c", *plant_sources(name), f"{name}_sim.c")


def plant_sources(name: str) -> tuple[str, ...]:
    """The C files of the true plant's side of a closed loop (no controller, no drivers)."""
    return (f"{name}_plant.c", f"{name}_plant_loop.c")


def controller_sources(name: str) -> tuple[str, ...]:
    """The C files an embedded caller of the controller needs (no plant, no drivers)."""
    return (f"{name}_step.c", f"{name}_controller.c")


def banner(origin: str) -> str:
    """The first line of every generated C file."""
    return (f"/* Generated by nacgen {__version__} from {origin}: do not edit; "
            f"regenerate with 'nacgen generate'. */")


def _casadi_c(functions: list[ca.Function], stem: str, folder: str, precision: str) -> None:
    cg = ca.CodeGenerator(f"{stem}.c", {**CODEGEN_OPTIONS, "casadi_real": precision})
    for fn in functions:
        cg.add(fn)
    cg.generate(folder + os.sep)
    origin = f"CasADi {ca.__version__}'s CodeGenerator"
    for suffix in (".c", ".h"):
        path = Path(folder, stem + suffix)
        text = path.read_text(encoding="utf-8")
        if precision == "float":
            text = real_type.to_single_precision(text)
        path.write_text(banner(origin) + "\n" + text, encoding="utf-8")


def _numbers(values, precision: str) -> str:
    return ", ".join(real_type.c_literal(v, precision) for v in values)


def driver_sources(inputs: GenerationInputs, record_digest: str) -> dict[str, str]:
    """The files of nacgen's templates (controller, drivers, main, defaults), for this design.

    ``record_digest`` (the SHA-256 of the design record) goes into the identity
    the library reports.
    """
    spec, step, plant, precision = inputs.spec, inputs.step, inputs.plant, inputs.precision
    name, fn, ts = spec.name, step.function, spec.sample_time
    sizes = interface.Sizes(nx=fn.numel_in(0), np=fn.numel_in(4), nybar=fn.numel_in(2),
                            ndiag=fn.numel_out(2), nx_plant=plant.n,
                            np_plant=plant.n_parameters, nybar_plant=plant.n_ybar,
                            substeps=spec.plant_substeps, max_delay=MAX_DELAY_SUBSTEPS,
                            sample_time=ts, safe_command=step.safe_command)
    def literal(value: float) -> str:
        return real_type.c_literal(value, precision)

    values = {
        "name": name, "P": interface.prefix(name), "record_digest": record_digest,
        **real_type.template_values(precision),
        "controller_macros": interface.controller_macros(name, sizes, step.state_layout,
                                                         step.param_layout, DIAGNOSTICS,
                                                         precision),
        "plant_macros": interface.plant_macros(name, sizes),
        "sim_macros": interface.sim_macros(name),
        "settings_struct": interface.settings_struct(name, precision),
        "binding_struct": interface.binding_struct(name, precision),
        "settings_not_finite": interface.settings_not_finite("s"),
        "error_enum": interface.error_enum(name),
        "n_steps": min(int(round(MAIN_DURATION / ts)), MAIN_MAX_STEPS),
        "duration": f"{min(MAIN_DURATION, MAIN_MAX_STEPS * ts):g}",
        "step_start": int(round(MAIN_STEP_START / ts)), "step": literal(inputs.main_command),
        "output": inputs.output.name,
        "state0": _numbers(step.initial_state(), precision),
        "params": _numbers(step.default_params, precision),
        "plant_params": _numbers([*plant.nominal_parameters, 0.0], precision),
        "magnitude": literal(spec.actuator.magnitude_limit),
        "rate": literal(spec.actuator.rate_limit),
        # ybar is read only when there are further outputs: NULL is refused only then
        "ybar_null": " || (ybar == NULL)" if sizes.nybar else "",
        "ybar_row": f"&ybar[i * {interface.prefix(name)}_NYBAR]" if sizes.nybar else "ybar",
    }
    values.update(guard_values(step.state_layout, step.param_layout, precision, values["f"],
                               values["P"]))
    p = values["P"]
    values["settings_init"] = interface.settings_init("settings", {
        "magnitude_limit": f"{p}_DEFAULT_MAGNITUDE_LIMIT", "rate_limit": f"{p}_DEFAULT_RATE_LIMIT",
        "sample_time": f"{p}_SAMPLE_TIME",
        "delay_substeps": str(delay_substeps(plant.input_delay, ts, spec.plant_substeps))},
        precision)
    templates = resources.files("nacgen.codegen") / "templates"
    out = {}
    for template, file in (("controller.in.c", f"{name}_controller.c"),
                           ("controller.in.h", f"{name}_controller.h"),
                           ("plant_loop.in.c", f"{name}_plant_loop.c"),
                           ("plant_loop.in.h", f"{name}_plant_loop.h"),
                           ("sim.in.c", f"{name}_sim.c"), ("sim.in.h", f"{name}_sim.h"),
                           ("main.in.c", f"{name}_main.c"),
                           ("defaults.in.h", f"{name}_defaults.h")):
        text = (templates / template).read_text(encoding="utf-8")
        out[file] = string.Template(text).substitute(values, banner=banner(f"template {template}"))
    return out


def render(inputs: GenerationInputs) -> dict[str, bytes]:
    """Generate every file in memory: file name -> content.

    Raises
    ------
    GenerationError
        An unknown precision, or (float) a constant that does not fit a float or a
        double construct left in a file (:mod:`nacgen.codegen.precision`).
    """
    spec, plant, precision = inputs.spec, inputs.plant, inputs.precision
    real_type.check_precision(precision)
    name, fn = spec.name, inputs.step.function
    plant_fns = [discrete.rk4_sample(plant, spec.sample_time, spec.plant_substeps,
                                     f"{name}_plant"),
                 discrete.output(plant, f"{name}_plant_output"),
                 discrete.rk4_step(plant, f"{name}_plant_step"),
                 discrete.rk4_actuated_step(plant, f"{name}_plant_actuated_step")]
    with scratch("gen") as folder:
        tmp = str(folder)
        _casadi_c([fn, inputs.step.update, inputs.step.finish, inputs.step.initial], fn.name(),
                  tmp, precision)
        _casadi_c(plant_fns, f"{name}_plant", tmp, precision)
        fn.save(os.path.join(tmp, f"{fn.name()}.casadi"))
        files = {n: Path(tmp, n).read_bytes() for n in file_names(name)
                 if Path(tmp, n).is_file()}
    record = design_record(spec, plant, inputs.linear, inputs.step, inputs.output, precision)
    files[RECORD_FILE] = dumps(record).encode()
    digest = hashlib.sha256(files[RECORD_FILE]).hexdigest()
    files.update({f: text.encode() for f, text in driver_sources(inputs, digest).items()})
    if precision == "float":
        for file, content in files.items():
            if file.endswith((".c", ".h")):
                real_type.require_single(file, content.decode(), casts=file.endswith("_main.c"))
    return {n: files[n] for n in file_names(name)}


def write(inputs: GenerationInputs, out_dir: str | Path, force: bool = False) -> Path:
    """Write the generated files into ``out_dir``, atomically (:func:`nacgen.fileio.write_folder`).

    An interrupted run leaves either the old or the new folder, never a half-written one;
    a target that is not a generated folder is refused unless ``force``.
    """
    return write_folder(out_dir, render(inputs), GENERATED, force)


def check(inputs: GenerationInputs, out_dir: str | Path) -> list[str]:
    """Names of the files in ``out_dir`` that differ from a fresh generation (or are missing).

    The runtime defaults (:func:`runtime_files`) are data and are not compared.
    """
    out_dir = Path(out_dir)
    skip = set(runtime_files(inputs.spec.name))
    differing = []
    for name, content in render(inputs).items():
        path = out_dir / name
        if name not in skip and (not path.is_file() or path.read_bytes() != content):
            differing.append(str(path))
    return differing
