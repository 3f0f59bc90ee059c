"""The named C interface of a design: macros, the run-settings struct, error codes.

One description serves both sides: :func:`controller_macros` renders the
embedded API's header ``NAME_controller.h`` (sizes, state layout, parameter and
diagnostic indices, status bits), :func:`plant_macros`, :func:`settings_struct`
and :func:`error_enum` the plant loop's header ``NAME_plant_loop.h``, :func:`sim_macros`
and :func:`binding_struct` the drivers' header ``NAME_sim.h``; :mod:`nacgen.native.drivers`
builds its ``ctypes.Structure`` from :data:`RUN_SETTINGS_FIELDS` and its error
messages from :data:`DRIVER_ERRORS`, :mod:`nacgen.native.backends` its binding from
:data:`BINDING_FIELDS`, so C and Python cannot drift apart. Macro
names are upper case and prefixed by the design name (``MY_PLANT_NX``), as in
acados's ``NAME_NX`` and cvxpygen's workspace header.
"""

from __future__ import annotations

from dataclasses import dataclass

from nacgen.codegen.precision import c_literal
from nacgen.controller.layout import Layout
from nacgen.controller.status import HELD, Status
from nacgen.design import run_quantities

#: Fields of ``NAME_run_settings``, one closed-loop run's settings: (name, C type, meaning);
#: ``real`` is the precision of the generated C (double or float). Derived from the run
#: quantities (:func:`nacgen.design.run_quantities.c_fields`).
RUN_SETTINGS_FIELDS: tuple[tuple[str, str, str], ...] = tuple(
    (f.name, f.type, f.meaning) for f in run_quantities.c_fields())
#: The fields' neutral values (what leaves a run unchanged): the others must be set.
SETTINGS_NEUTRAL: dict[str, float] = {f.name: f.neutral for f in run_quantities.c_fields()
                                      if f.neutral is not None}

#: Fields of ``NAME_binding``, the buffers of one controller that ``NAME_bound_step`` steps:
#: (name, C type, meaning), ``real`` as above. A caller (nacgen's Python backend) sets the
#: pointers once, then per sample only the two numbers and the contents of the buffers: a
#: call through ctypes passes one pointer instead of eight arguments.
BINDING_FIELDS: tuple[tuple[str, str, str], ...] = (
    ("state", "real*", "NX: the state in; after a step, the new state"),
    ("ybar", "const real*", "NYBAR further measured outputs (NULL when NYBAR is 0)"),
    ("params", "const real*", "NP runtime parameters"),
    ("state_next", "real*", "NX: the step's new state (must not alias state)"),
    ("delta_c", "real*", "1: the command"),
    ("diag", "real*", "NDIAG: the diagnostics"),
    ("y", "real", "the measured output"),
    ("y_c", "real", "the command to follow"),
)

#: Columns of the drivers' per-step norms output (``out_norms``): (name, meaning).
NORMS: tuple[tuple[str, str], ...] = (
    ("W_NORM", "||W||_F after the step"), ("W_MAX_ABS", "max |W_i| after the step"),
    ("V_NORM", "||V||_F after the step"), ("V_MAX_ABS", "max |V_ij| after the step"),
)


@dataclass(frozen=True)
class DriverError:
    """One return code of the drivers."""

    code: int
    name: str
    message: str


#: Return codes of the drivers (0 is success); the enum ``NAME_driver_status``.
DRIVER_ERRORS: tuple[DriverError, ...] = (
    DriverError(0, "OK", "success"),
    DriverError(1, "ERR_SETTINGS", "a run setting is out of range (delay_substeps outside "
                "0..MAX_DELAY, delay_fraction outside [0, 1), a limit or the sample time not "
                "> 0, a value not finite, a negative actuator bandwidth or damping)"),
    DriverError(2, "ERR_STEP", "the controller step returned an error"),
    DriverError(3, "ERR_PLANT", "the plant function returned an error"),
    DriverError(4, "ERR_ARGUMENT", "a NULL array (only noise may be NULL, and ybar when "
                "NYBAR is 0) or a negative count"),
)


def driver_error_message(code: int) -> str:
    """What a driver's return code means."""
    for err in DRIVER_ERRORS:
        if err.code == code:
            return f"{err.name}: {err.message}"
    return f"unknown error code {code}"


def prefix(design_name: str) -> str:
    """The macro prefix of a design: its name in upper case."""
    return design_name.upper()


def macro(design_name: str, kind: str, name: str) -> str:
    """The C macro of an entry of the controller's interface: ``kind`` ``STATE`` (a state
    segment, then ``_OFFSET``/``_SIZE``), ``PARAM`` or ``DIAG`` (an index)."""
    return f"{prefix(design_name)}_{kind}_{name.upper()}"


@dataclass(frozen=True)
class Sizes:
    """The sizes a design's controller and drivers are generated for."""

    nx: int  # controller state
    np: int  # runtime parameters
    nybar: int  # measured outputs besides y
    ndiag: int  # diagnostics
    nx_plant: int  # plant state
    np_plant: int  # plant parameters
    nybar_plant: int  # the plant's further outputs
    substeps: int  # RK4 substeps per controller sample
    max_delay: int  # largest input delay, RK4 substeps
    sample_time: float  # the design's controller sample time, s
    safe_command: float  # the command after a state reset


def _define(name: str, value, comment: str = "") -> str:
    text = f"#define {name} {value}"
    return f"{text:<44} /* {comment} */" if comment else text


def controller_macros(design_name: str, sizes: Sizes, state: Layout, params: Layout,
                      diagnostics: tuple[str, ...], precision: str = "double") -> str:
    """The ``#define`` block of ``NAME_controller.h``: sizes, layouts, indices, status bits
    (the real numbers as constants of ``precision``)."""
    p = prefix(design_name)
    lines = ["/* sizes */",
             _define(f"{p}_NX", sizes.nx, "controller state entries"),
             _define(f"{p}_NP", sizes.np, "runtime parameters"),
             _define(f"{p}_NYBAR", sizes.nybar, "measured outputs besides y"),
             _define(f"{p}_NDIAG", sizes.ndiag, "diagnostics"),
             _define(f"{p}_SAMPLE_TIME", c_literal(sizes.sample_time, precision),
                     "controller sample time, s"),
             _define(f"{p}_SAFE_COMMAND", c_literal(sizes.safe_command, precision),
                     "command after a reset"),
             "", "/* controller state: offset and size of each segment */"]
    for entry in state.to_record():
        name = macro(design_name, "STATE", entry["name"])
        lines += [_define(f"{name}_OFFSET", entry["offset"]), _define(f"{name}_SIZE",
                                                                      entry["size"])]
    lines += ["", "/* runtime parameters: index */"]
    lines += [_define(macro(design_name, "PARAM", e["name"]), e["offset"])
              for e in params.to_record()]
    lines += ["", "/* diagnostics: index */"]
    lines += [_define(macro(design_name, "DIAG", name), i) for i, name in enumerate(diagnostics)]
    lines += ["", "/* bits of the STATUS diagnostic */"]
    lines += [_define(f"{p}_STATUS_{bit.name}", int(bit), bit.meaning) for bit in Status]
    lines.append(_define(f"{p}_STATUS_HELD", int(HELD), "bits after which the state is held"))
    return "\n".join(lines)


def plant_macros(design_name: str, sizes: Sizes) -> str:
    """The ``#define`` block of ``NAME_plant_loop.h``: the plant's sizes, substeps, delay line."""
    p = prefix(design_name)
    return "\n".join([
        "/* sizes of the plant's side of a closed loop */",
        _define(f"{p}_NX_PLANT", sizes.nx_plant, "plant state entries"),
        _define(f"{p}_NP_PLANT", sizes.np_plant, "plant parameters (runtime inputs)"),
        _define(f"{p}_NYBAR_PLANT", sizes.nybar_plant, "the plant's outputs besides y"),
        _define(f"{p}_SUBSTEPS", sizes.substeps, "RK4 substeps per controller sample"),
        _define(f"{p}_MAX_DELAY", sizes.max_delay, "largest input delay, RK4 substeps")])


def sim_macros(design_name: str) -> str:
    """The ``#define`` block of ``NAME_sim.h``: the columns of the drivers' norms output."""
    p = prefix(design_name)
    lines = [_define(f"{p}_NNORMS", len(NORMS), "columns of out_norms"),
             "", "/* columns of out_norms */"]
    lines += [_define(f"{p}_{name}", i, meaning) for i, (name, meaning) in enumerate(NORMS)]
    return "\n".join(lines)


def settings_struct(design_name: str, precision: str = "double") -> str:
    """``typedef struct {...} NAME_run_settings;`` from :data:`RUN_SETTINGS_FIELDS`."""
    lines = ["typedef struct {"]
    for name, field_type, meaning in RUN_SETTINGS_FIELDS:
        ctype = precision if field_type == "real" else field_type
        lines.append(f"  {f'{ctype} {name};':<28} /* {meaning} */")
    lines.append(f"}} {design_name}_run_settings;")
    return "\n".join(lines)


def binding_struct(design_name: str, precision: str = "double") -> str:
    """``typedef struct {...} NAME_binding;`` from :data:`BINDING_FIELDS`."""
    lines = ["typedef struct {"]
    for name, field_type, meaning in BINDING_FIELDS:
        ctype = field_type.replace("real", precision)
        lines.append(f"  {f'{ctype} {name};':<28} /* {meaning} */")
    lines.append(f"}} {design_name}_binding;")
    return "\n".join(lines)


def settings_init(variable: str, values: dict[str, str], precision: str = "double") -> str:
    """C statements setting every field of the run settings ``variable``: ``values`` gives
    the C expression of a field, the others take their neutral value.

    Raises
    ------
    KeyError
        A field without a neutral value missing from ``values``.
    """
    lines = []
    for name, _, _ in RUN_SETTINGS_FIELDS:
        value = values[name] if name in values or name not in SETTINGS_NEUTRAL \
            else c_literal(SETTINGS_NEUTRAL[name], precision)
        lines.append(f"  {variable}.{name} = {value};")
    return "\n".join(lines)


def settings_not_finite(variable: str = "s") -> str:
    """The C condition that a real field of the run settings ``variable`` (a pointer) is not
    finite (:data:`RUN_SETTINGS_FIELDS`), in lines of at most 96 characters."""
    lines: list[str] = []
    for name, kind, _ in RUN_SETTINGS_FIELDS:
        test = f"(isfinite({variable}->{name}) == 0)"
        if kind != "real":
            continue
        if lines and len(lines[-1]) + len(test) + 4 <= 86:
            lines[-1] += f" || {test}"
        else:
            lines.append(test)
    return "\n      || ".join(lines)


def error_enum(design_name: str) -> str:
    """``typedef enum {...} NAME_driver_status;`` from :data:`DRIVER_ERRORS`."""
    p = prefix(design_name)
    lines = ["typedef enum {"]
    for i, err in enumerate(DRIVER_ERRORS):
        comma = "," if i + 1 < len(DRIVER_ERRORS) else ""
        lines.append(f"  {f'{p}_{err.name} = {err.code}{comma}':<28} /* {err.message} */")
    lines.append(f"}} {design_name}_driver_status;")
    return "\n".join(lines)
