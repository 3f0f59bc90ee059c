"""The run quantities: ONE declaration of every number a closed-loop run may vary.

Each :class:`RunQuantity` says its unit, default, domain, which field(s) of the C
drivers' ``NAME_run_settings`` carry it, and where it may vary:

* ``true_plant``: the design file's ``[true_plant]`` section (what the controller does
  not know about the plant; every scenario, class of operation, campaign, margin and
  tune run inherits it);
* ``scenario``: a field of :class:`~nacgen.simulation.scenarios.Scenario` (None there:
  the true plant's value);
* ``uncertainty``: a key of the design file's ``[uncertainty]`` section;
* ``set``: ``--set NAME=VALUE`` of the commands that run a design.

Every other list is derived from :data:`RUN_QUANTITIES`: the scenario's and the run
set-up's fields, the ``[true_plant]`` and ``[uncertainty]`` keys and their domains, the
C struct (:mod:`nacgen.codegen.interface`) and its ctypes mirror, the settings of a C
run, a Monte Carlo run's scenario. Adding a quantity is an entry here plus its physics
(``templates/sim.in.c`` and :mod:`nacgen.simulation.closed_loop`).

Two Scenario fields group quantities: ``actuator = (magnitude_limit, rate_limit)`` and
``noise = Noise(noise_y, noise_ybar, seed)``. The true plant's physical parameters and
initial state are declared by the plant module (:class:`~nacgen.plant.Plant`), the
runtime parameters of the step by :mod:`nacgen.design.runtime_parameters`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from nacgen.errors import DesignFileError

#: Where a run quantity may vary (see the module docstring).
VARIES = ("true_plant", "scenario", "uncertainty", "set")
#: The C types of the run-settings fields: ``real`` is the precision of the generated C.
C_TYPES = ("real", "long long")


@dataclass(frozen=True)
class CField:
    """One field of ``NAME_run_settings``.

    Attributes
    ----------
    name : str
    type : {"real", "long long"}
    meaning : str
        Its comment in the header.
    neutral : float or None
        The value that leaves the run unchanged (``NAME_main.c`` and the ctypes
        struct default to it); None for a field every run must set.
    """

    name: str
    type: str
    meaning: str
    neutral: float | None = None


@dataclass(frozen=True)
class RunQuantity:
    """One number of a closed-loop run.

    Attributes
    ----------
    name : str
        Its name everywhere (scenario field, ``[true_plant]`` and ``[uncertainty]`` key,
        ``--set`` name), unless ``field`` says otherwise.
    unit : str
        In model units (``input``: the plant input's, ``model unit of y``: the output's).
    default : float or str
        The value of a run that does not set it, or where the design gives it:
        ``"plant:ATTR"`` (the plant module's :class:`~nacgen.plant.Plant`),
        ``"design:SECTION.KEY"`` (the design file's key).
    low, strict : float, bool
        The domain: ``> low`` (strict) or ``>= low``.
    meaning : str
    varies : tuple of str
        Of :data:`VARIES`.
    c_fields : tuple of CField
        Its fields of ``NAME_run_settings`` (none: it reaches the C another way).
    field : str or None
        The Scenario field holding it when that is not ``name`` (``actuator``, ``noise``).
    """

    name: str
    unit: str
    default: float | str
    low: float
    strict: bool
    meaning: str
    varies: tuple[str, ...]
    c_fields: tuple[CField, ...] = ()
    field: str | None = None

    @property
    def own(self) -> bool:
        """Held in a field of its own name (a Scenario field, a ``[true_plant]`` key)."""
        return self.field is None

    @property
    def direct(self) -> bool:
        """Carried by one C field of its own name (a field of the run set-up too)."""
        return len(self.c_fields) == 1 and self.c_fields[0].name == self.name

    def domain(self) -> str:
        """``"> 0"``, ``">= 0"`` or ``"any"``."""
        if self.low == -math.inf:
            return "any"
        return f"{'>' if self.strict else '>='} {self.low:g}"

    def violation(self, value: float) -> str | None:
        """Why ``value`` is outside the domain (None when it is inside)."""
        if not math.isfinite(value):
            return f"not finite ({value!r})"
        if value < self.low or (self.strict and value <= self.low):
            return f"{value:g}, but it must be {self.domain()}"
        return None


_ALL = VARIES
#: Every run quantity, in the order of the C struct's real fields.
RUN_QUANTITIES: tuple[RunQuantity, ...] = (
    RunQuantity("magnitude_limit", "input", "design:actuator.magnitude_limit", 0.0, True,
                "actuator magnitude limit (true and hedge's estimate)",
                ("scenario", "uncertainty"),
                (CField("magnitude_limit", "real", "true actuator: |achieved command| bound"),),
                field="actuator"),
    RunQuantity("rate_limit", "input/s", "design:actuator.rate_limit", 0.0, True,
                "actuator rate limit (true and hedge's estimate)", ("scenario", "uncertainty"),
                (CField("rate_limit", "real",
                        "true actuator: |rate of the achieved command| bound, per s"),),
                field="actuator"),
    RunQuantity("sample_time", "s", "design:sample_time", 0.0, True,
                "the controller's sample time (the rate limit's step)", (),
                (CField("sample_time", "real", "controller sample time, s (the rate limit's "
                        "step)"),)),
    RunQuantity("input_disturbance", "input", 0.0, -math.inf, False,
                "constant added to the achieved command", _ALL,
                (CField("input_disturbance", "real",
                        "added to the achieved command before the delay", 0.0),)),
    RunQuantity("input_gain", "", 1.0, 0.0, True, "factor on the plant's input", _ALL,
                (CField("input_gain", "real",
                        "factor on the plant's input (control effectiveness), 1", 1.0),)),
    RunQuantity("input_delay", "s", "plant:input_delay", 0.0, False,
                "the true plant's input delay", _ALL,
                (CField("delay_fraction", "real",
                        "input delay beyond delay_substeps, in substeps, [0, 1)", 0.0),
                 CField("delay_substeps", "long long",
                        "input delay in RK4 substeps, 0..MAX_DELAY"))),
    RunQuantity("actuator_bandwidth", "rad/s", 0.0, 0.0, False,
                "unmodelled 2nd-order actuator (0: none)", _ALL,
                (CField("actuator_bandwidth", "real",
                        "unmodelled 2nd-order actuator, rad/s; 0: none", 0.0),)),
    RunQuantity("actuator_damping", "", 0.7, 0.0, True, "its damping ratio", _ALL,
                (CField("actuator_damping", "real", "its damping ratio", 0.0),)),
    RunQuantity("output_disturbance_amplitude", "model unit of y", 0.0, -math.inf, False,
                "a sinusoidal output disturbance: amplitude (0: none)", _ALL,
                (CField("output_disturbance_amplitude", "real",
                        "output disturbance d: amplitude; 0: none", 0.0),)),
    RunQuantity("output_disturbance_frequency", "rad/s", 0.0, 0.0, False,
                "its frequency (0 with phase pi/2: a step)", _ALL,
                (CField("output_disturbance_frequency", "real", "its frequency, rad/s", 0.0),)),
    RunQuantity("output_disturbance_phase", "rad", 0.0, -math.inf, False, "its phase", _ALL,
                (CField("output_disturbance_phase", "real", "its phase, rad", 0.0),)),
    RunQuantity("output_disturbance_start", "s", 0.0, 0.0, False, "its start (0 before)", _ALL,
                (CField("output_disturbance_start", "real", "its start, s (0 before)", 0.0),)),
    RunQuantity("output_disturbance_time_constant", "s", 0.0, 0.0, False,
                "a first-order filter 1/(T s + 1) on it (0: none)", _ALL,
                (CField("output_disturbance_time_constant", "real",
                        "a first-order filter on it, s; 0: none", 0.0),)),
    RunQuantity("output_bias", "model unit of y", 0.0, -math.inf, False,
                "a constant added to the measured output (a sensor bias)", _ALL,
                (CField("output_bias", "real", "added to the measured output", 0.0),)),
    RunQuantity("noise_y", "model unit of y", 0.0, 0.0, False, "measurement noise std on y",
                ("scenario", "uncertainty"), field="noise"),
    RunQuantity("noise_ybar", "model units of ybar", 0.0, 0.0, False,
                "measurement noise std on each ybar", ("scenario", "uncertainty"),
                field="noise"),
)

BY_NAME = {q.name: q for q in RUN_QUANTITIES}


def varying(where: str) -> tuple[RunQuantity, ...]:
    """The quantities that may vary in ``where`` (one of :data:`VARIES`)."""
    if where not in VARIES:
        raise ValueError(f"unknown place {where!r}: one of {VARIES}")
    return tuple(q for q in RUN_QUANTITIES if where in q.varies)


def own_fields(where: str) -> tuple[RunQuantity, ...]:
    """The quantities varying in ``where`` that a field of their own name holds."""
    return tuple(q for q in varying(where) if q.own)


def grouped(field: str) -> tuple[str, ...]:
    """The quantities a compound Scenario field holds, in its order: ``actuator`` ->
    ``(magnitude_limit, rate_limit)``, ``noise`` -> ``(noise_y, noise_ybar)``."""
    return tuple(q.name for q in RUN_QUANTITIES if q.field == field)


def direct() -> tuple[RunQuantity, ...]:
    """The quantities one C field of their own name carries (the run set-up's fields)."""
    return tuple(q for q in RUN_QUANTITIES if q.direct)


def c_fields() -> tuple[CField, ...]:
    """The fields of ``NAME_run_settings``: the reals, then the integers (no padding)."""
    fields = [f for q in RUN_QUANTITIES for f in q.c_fields]
    return tuple(f for kind in C_TYPES for f in fields if f.type == kind)


def design_default(q: RunQuantity, spec, plant) -> float:
    """The value of ``q`` in a run that does not set it: its number, or the design's."""
    if not isinstance(q.default, str):
        return float(q.default)
    source, _, path = q.default.partition(":")
    obj = {"plant": plant, "design": spec}[source]
    for part in path.split("."):
        obj = getattr(obj, part)
    return float(obj)


def check_value(name: str, value, where: str) -> float:
    """``value`` of run quantity ``name`` as a float, inside its domain.

    Raises
    ------
    DesignFileError
        Not a number, not finite, or outside the domain (one line naming ``where``).
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise DesignFileError(f"{where}: expected a number, got {value!r}")
    why = BY_NAME[name].violation(float(value))
    if why:
        raise DesignFileError(f"{where} = {why}")
    return float(value)


def describe(quantities) -> str:
    """Lines ``name (unit, domain, default): meaning`` for docstrings and help."""
    def one(q: RunQuantity) -> str:
        unit = f"{q.unit}, " if q.unit else ""
        default = q.default if isinstance(q.default, str) else f"{q.default:g}"
        return f"{q.name} ({unit}{q.domain()}, default {default}): {q.meaning}"
    return "\n".join(one(q) for q in quantities)
