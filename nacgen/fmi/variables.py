"""The model variables of a design's FMUs, derived from its layouts and records.

One list of :class:`Variable` per FMU, in value-reference order (0 is ``time``); the
model description (:mod:`nacgen.fmi.description`) and the C variable table of the wrapper
(:mod:`nacgen.fmi.build`) are both rendered from it, so they cannot disagree.

* The **controller** (:func:`controller_variables`): inputs ``y``, ``ybar`` (when the
  plant measures more than y) and ``y_c``; every runtime parameter of the step's layout as
  a tunable parameter, with the range the step's guard accepts
  (:func:`nacgen.controller.guard.parameter_range`) and its default as start; the
  sample time, fixed; outputs ``delta_c``, every diagnostic of :data:`DIAGNOSTICS` (the
  status word an Int32) and the Frobenius norms of the weight segments ``W`` and ``V``.
* The **plant** (:func:`plant_variables`): input ``delta_c``, outputs ``y``, ``ybar`` and
  the achieved command ``delta_applied``; the physical parameters and the real actuator's
  settings (:data:`nacgen.codegen.interface.RUN_SETTINGS_FIELDS`) as tunable parameters,
  the input delay, the unmodelled actuator and the initial state as fixed ones.

Values are in the model's units (what the generated C computes in); a signal computed in
radians and shown in degrees gets the unit ``rad`` with the display unit ``deg``
(:func:`unit_of`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from nacgen.codegen.interface import RUN_SETTINGS_FIELDS
from nacgen.controller.guard import INPUT_BOUND, parameter_range
from nacgen.controller.status import Status
from nacgen.controller.step import DIAGNOSTIC_MEANINGS, DIAGNOSTICS
from nacgen.design.runtime_parameters import RUNTIME_PARAMETERS
from nacgen.errors import GenerationError
from nacgen.plant.discrete import MAX_DELAY_SUBSTEPS
from nacgen.plant.model import Signal

#: What each base runtime parameter is (:mod:`nacgen.design.runtime_parameters`).
_MEANINGS = {p.name: p.meaning for p in RUNTIME_PARAMETERS}
#: The weight segments of the controller state whose Frobenius norms are outputs.
NORMED_SEGMENTS = ("W", "V")
#: Settings of the real actuator that are fixed parameters of the plant FMU (the others of
#: :data:`RUN_SETTINGS_FIELDS` are tunable); the delay and the sample time are separate.
FIXED_SETTINGS = ("actuator_bandwidth", "actuator_damping")
#: Settings the plant FMU derives (from ``input_delay`` and the design), not parameters.
DERIVED_SETTINGS = ("sample_time", "delay_substeps", "delay_fraction")
#: Defaults of the settings that the design does not give (none: 0).
SETTING_DEFAULTS = {"input_gain": 1.0}
#: Settings that must be > 0, and those that must be >= 0 (``settings_ok`` of the C).
POSITIVE_SETTINGS = ("magnitude_limit", "rate_limit")
NONNEGATIVE_SETTINGS = ("actuator_bandwidth", "actuator_damping")


@dataclass(frozen=True)
class Unit:
    """An FMI unit: its name, SI base-unit exponents and an optional display unit."""

    name: str
    base: tuple[tuple[str, int], ...] = ()
    display: tuple[str, float] | None = None


SECOND = Unit("s", (("s", 1),))
RAD_PER_S = Unit("rad/s", (("rad", 1), ("s", -1)))
#: Units whose SI base is known (others are declared without a BaseUnit).
KNOWN_BASES = {"rad": (("rad", 1),), "s": (("s", 1),), "m": (("m", 1),),
               "rad/s": (("rad", 1), ("s", -1)), "m/s": (("m", 1), ("s", -1))}


@dataclass(frozen=True)
class Variable:
    """One scalar model variable of an FMU.

    Attributes
    ----------
    name, description : str
    type : str
        ``"Float64"`` or ``"Int32"``.
    causality : str
        ``independent``, ``input``, ``output`` or ``parameter``.
    variability : str
        ``continuous``, ``discrete``, ``fixed`` or ``tunable``.
    start : float, optional
        Start value (inputs and parameters).
    initial : str, optional
        ``exact`` (parameters) or ``calculated`` (outputs).
    unit : Unit, optional
    low, high : float, optional
        The declared min and max.
    constant : bool
        A fixed parameter that takes no value but its start (the sample time).
    """

    name: str
    type: str
    causality: str
    variability: str
    description: str
    start: float | None = None
    initial: str | None = None
    unit: Unit | None = None
    low: float | None = None
    high: float | None = None
    constant: bool = False


@dataclass(frozen=True)
class Interface:
    """The variables of one FMU and where the wrapper finds its groups.

    ``groups`` maps a group name (``y``, ``ybar``, ``params``...) to the value reference of
    its first variable and its size: the wrapper's C reads and writes each group as one
    contiguous block of value references.
    """

    kind: str  # "controller" or "plant"
    variables: tuple[Variable, ...]
    groups: dict[str, tuple[int, int]] = field(default_factory=dict)

    @property
    def units(self) -> tuple[tuple[Unit, tuple[tuple[str, float], ...]], ...]:
        """Every unit a variable uses, once by name, with every display unit it is shown in."""
        seen: dict[str, tuple[Unit, dict[str, float]]] = {}
        for v in self.variables:
            if v.unit is not None:
                unit, displays = seen.setdefault(v.unit.name, (v.unit, {}))
                if v.unit.display is not None:
                    displays.setdefault(*v.unit.display)
        return tuple((seen[name][0], tuple(sorted(seen[name][1].items())))
                     for name in sorted(seen))


def unit_of(signal: Signal) -> Unit | None:
    """The FMI unit of a signal's model values (None when it is not known).

    A signal shown as it is computed has its own unit; one computed in radians (or rad/s)
    and shown in degrees (``Signal.degrees``) has ``rad`` (``rad/s``) with the display unit
    ``deg`` (``deg/s``); any other scale leaves the model unit unknown.
    """
    if signal.scale == 1.0:
        return Unit(signal.unit, KNOWN_BASES.get(signal.unit, ())) if signal.unit else None
    if signal.unit in ("deg", "deg/s") and math.isclose(signal.scale, 180.0 / math.pi,
                                                       rel_tol=1e-15):
        name = "rad" if signal.unit == "deg" else "rad/s"
        return Unit(name, KNOWN_BASES[name], (signal.unit, signal.scale))
    return None


def per_second(unit: Unit | None) -> Unit | None:
    """``unit/s`` (a rate of that unit), None when the unit is not known."""
    if unit is None:
        return None
    name = f"{unit.name}/s"
    base = dict(unit.base)
    base["s"] = base.get("s", 0) - 1
    return Unit(name, tuple((k, v) for k, v in base.items() if v) if unit.base else ())


def _signal_text(signal: Signal, unit: Unit | None) -> str:
    """Where a model value's unit is unknown, how it is shown."""
    if unit is None and signal.unit:
        return f" (model units; shown in {signal.unit} as {signal.scale:g} x the value)"
    return ""


def smallest_positive(precision: str) -> float:
    """The smallest positive value of the C's precision (a guard's ``> 0`` as FMI's min)."""
    dtype = np.float32 if precision == "float" else np.float64
    return float(np.nextafter(dtype(0), dtype(1)))


def numbered(name: str, count: int) -> list[str]:
    """``name`` for one entry, ``name_1`` .. ``name_count`` for several."""
    return [name] if count == 1 else [f"{name}_{i + 1}" for i in range(count)]


class _Builder:
    """Collects variables in value-reference order, with their groups."""

    def __init__(self):
        self.variables: list[Variable] = [Variable("time", "Float64", "independent",
                                                   "continuous", "simulation time, s",
                                                   unit=SECOND)]
        self.groups: dict[str, tuple[int, int]] = {}

    def add(self, group: str, variables: list[Variable]) -> None:
        self.groups[group] = (len(self.variables), len(variables))
        self.variables.extend(variables)

    def interface(self, kind: str) -> Interface:
        names = [v.name for v in self.variables]
        clash = sorted({n for n in names if names.count(n) > 1})
        if clash:
            raise GenerationError(f"FMU variables of the {kind}: the name {clash[0]!r} is used "
                                  "twice (a runtime or plant parameter named like a signal or "
                                  "diagnostic): rename the parameter")
        return Interface(kind, tuple(self.variables), self.groups)


def _sample_time(ts: float) -> Variable:
    return Variable("sample_time", "Float64", "parameter", "fixed",
                    "sample time of the generated code, s (fixed at generation: 'nacgen "
                    "generate' with another sample_time for another)", ts, "exact", SECOND,
                    ts, ts, constant=True)


def controller_variables(prepared, precision: str) -> Interface:
    """The controller FMU's variables (a :class:`~nacgen.pipeline.PreparedDesign`)."""
    step, plant, spec = prepared.step, prepared.plant, prepared.spec
    y_unit, u_unit = unit_of(prepared.output), unit_of(plant.input_signal)
    shown = _signal_text(prepared.output, y_unit)
    b = _Builder()
    bound = {"low": -INPUT_BOUND, "high": INPUT_BOUND}
    b.add("y", [Variable("y", "Float64", "input", "continuous",
                         f"measured output {prepared.output.name} of the plant{shown}", 0.0,
                         unit=y_unit, **bound)])
    n_ybar = int(step.function.numel_in(2))
    b.add("ybar", [Variable(n, "Float64", "input", "continuous",
                            f"further measured output {i + 1} of the plant (ybar, model units)",
                            0.0, **bound) for i, n in enumerate(numbered("ybar", n_ybar))])
    b.add("y_c", [Variable("y_c", "Float64", "input", "continuous",
                           f"command of {prepared.output.name}{shown}", 0.0, unit=y_unit,
                           **bound)])
    tiny = smallest_positive(precision)
    model_names = prepared.model.parameter_names
    units = {"magnitude_limit": u_unit, "rate_limit": per_second(u_unit)}
    params = []
    for name, default in zip(step.param_layout.names, step.default_params, strict=True):
        low, high, open_low = parameter_range(name)
        meaning = (f"the model's estimate {name} (3)" if name in model_names else
                   _MEANINGS.get(name, f"runtime parameter {name} of the step"))
        params.append(Variable(name, "Float64", "parameter", "tunable",
                               f"{meaning}; the step's guard rejects a sample outside "
                               f"[min, max]", float(default), "exact", units.get(name),
                               tiny if open_low else low, high))
    b.add("params", params)
    b.add("sample_time", [_sample_time(spec.sample_time)])
    b.add("delta_c", [Variable("delta_c", "Float64", "output", "discrete",
                               f"command {plant.input_signal.name} to the actuator, held over "
                               "the sample", initial="calculated", unit=u_unit)])
    b.add("diag", [_diagnostic(name, y_unit) for name in DIAGNOSTICS])
    b.add("norms", [Variable(f"{seg}_norm", "Float64", "output", "discrete",
                             f"||{seg}||_F of the weights after the step", initial="calculated")
                    for seg in NORMED_SEGMENTS])
    return b.interface("controller")


def _diagnostic(name: str, y_unit: Unit | None) -> Variable:
    meaning = DIAGNOSTIC_MEANINGS.get(name, f"diagnostic {name} of the step")
    if name == "status":
        bits = ", ".join(f"{int(bit)} {bit.meaning}" for bit in Status)
        return Variable(name, "Int32", "output", "discrete",
                        f"{meaning}: {bits}; 0 before the first step", initial="calculated")
    unit = y_unit if name in ("e", "e_hat", "y_rm") else None
    return Variable(name, "Float64", "output", "discrete",
                    f"{meaning} (0 before the first step)", initial="calculated", unit=unit)


def plant_variables(prepared, precision: str) -> Interface:
    """The plant FMU's variables: the true plant of the design, with its actuator and delay."""
    plant, spec = prepared.plant, prepared.spec
    y_unit, u_unit = unit_of(prepared.output), unit_of(plant.input_signal)
    u_name = plant.input_signal.name
    b = _Builder()
    b.add("delta_c", [Variable("delta_c", "Float64", "input", "continuous",
                               f"command {u_name} to the real actuator, held over the sample",
                               0.0, unit=u_unit)])
    b.add("y", [Variable("y", "Float64", "output", "continuous",
                         f"output {prepared.output.name} of the plant as measured (with the "
                         f"output bias and disturbance of its settings)"
                         f"{_signal_text(prepared.output, y_unit)}", initial="calculated",
                         unit=y_unit)])
    b.add("ybar", [Variable(n, "Float64", "output", "continuous",
                            f"further measured output {i + 1} of the plant (ybar, model units)",
                            initial="calculated")
                   for i, n in enumerate(numbered("ybar", plant.n_ybar))])
    b.add("delta_applied", [Variable("delta_applied", "Float64", "output", "discrete",
                                     f"{u_name} the real actuator achieved over the last sample "
                                     "(rate, then magnitude limit)", initial="calculated",
                                     unit=u_unit)])
    b.add("plant_params", [Variable(name, "Float64", "parameter", "tunable",
                                    f"physical parameter {name} of the true plant", float(value),
                                    "exact")
                           for name, value in zip(plant.parameter_names,
                                                  plant.nominal_parameters, strict=True)])
    units = {"magnitude_limit": u_unit, "rate_limit": per_second(u_unit),
             "input_disturbance": u_unit, "actuator_bandwidth": RAD_PER_S}
    defaults = {"magnitude_limit": spec.actuator.magnitude_limit,
                "rate_limit": spec.actuator.rate_limit}
    tiny = smallest_positive(precision)
    for name, _, meaning in RUN_SETTINGS_FIELDS:
        if name in DERIVED_SETTINGS:
            continue
        low = tiny if name in POSITIVE_SETTINGS else 0.0 if name in NONNEGATIVE_SETTINGS \
            else None
        b.add(name, [Variable(name, "Float64", "parameter",
                              "fixed" if name in FIXED_SETTINGS else "tunable", meaning,
                              float(defaults.get(name, SETTING_DEFAULTS.get(name, 0.0))),
                              "exact", units.get(name), low)])
    h = spec.sample_time / spec.plant_substeps
    b.add("input_delay", [Variable("input_delay", "Float64", "parameter", "fixed",
                                   f"transport delay of the plant's input, s (RK4 substeps of "
                                   f"{h:g} s, a fraction of one interpolated)",
                                   float(plant.input_delay), "exact", SECOND, 0.0,
                                   MAX_DELAY_SUBSTEPS * h)])
    b.add("x0", [Variable(f"x0_{name}", "Float64", "parameter", "fixed",
                          f"initial plant state {name}", 0.0, "exact")
                 for name in plant.state_names])
    b.add("sample_time", [_sample_time(spec.sample_time)])
    return b.interface("plant")
