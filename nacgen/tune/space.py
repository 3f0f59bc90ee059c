"""The search space of ``nacgen tune``: design-file keys and the ranges the optimiser moves in.

Every parameter maps a coordinate in [0, 1] to a value of one design-file key; the
optimiser (:mod:`nacgen.tune.search`) works on the unit cube. Kinds:

* ``log``: a positive number, log-uniform between ``low`` and ``high``;
* ``linear``: a number, uniform between ``low`` and ``high``;
* ``int``: an integer, uniform between ``low`` and ``high``, rounded;
* ``scale``: a list of poles, all multiplied by one factor, log-uniform between ``low`` and
  ``high`` (the pattern of the starting design's poles is kept, their speed tuned);
* ``choice``: one of ``choices`` (the unit interval cut into equal bins).

A design's ``[tune]`` section names the parameters and may narrow their ranges; without it
:func:`default_parameters` applies (gains, pole speeds, the hidden layer, the options of
docs/extensions.md with their gains, the network's input window n1 and its sample
spacing d). Another key is tuned within the range ``[tune] ranges`` gives it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from nacgen.design.spec import DAMPINGS, HEDGES, LIMITED, PROJECTIONS, DesignSpec, closest
from nacgen.errors import DesignFileError

KINDS = ("log", "linear", "int", "scale", "choice")
#: Significant digits of a tuned number: the candidate evaluated is the one written.
DIGITS = 6


def rounded(x: float) -> float:
    """``x`` to :data:`DIGITS` significant digits."""
    return float(f"{x:.{DIGITS}g}")


@dataclass(frozen=True)
class Parameter:
    """One tuned design-file key (``section.key``) and its range."""

    key: str
    kind: str
    low: float = 0.0
    high: float = 1.0
    choices: tuple = ()

    def __post_init__(self):
        if self.kind not in KINDS:
            raise DesignFileError(f"tune: {self.key}: unknown kind {self.kind!r}")
        if self.kind == "choice":
            if not self.choices:
                raise DesignFileError(f"tune: {self.key}: a choice needs choices")
        elif not self.low < self.high or (self.kind in ("log", "scale") and self.low <= 0):
            raise DesignFileError(f"tune: {self.key}: need 0 < low < high for {self.kind}, "
                                  f"or low < high ({self.low}, {self.high})")

    def value(self, z: float, start):
        """The key's value at the unit coordinate ``z`` (``start``: the starting design's)."""
        z = min(max(float(z), 0.0), 1.0)
        if self.kind == "choice":
            return self.choices[min(int(z * len(self.choices)), len(self.choices) - 1)]
        if self.kind == "linear":
            return rounded(self.low + z * (self.high - self.low))
        if self.kind == "int":
            return int(round(self.low + z * (self.high - self.low)))
        number = math.exp(math.log(self.low) + z * (math.log(self.high) - math.log(self.low)))
        if self.kind == "log":
            return rounded(number)
        return tuple(complex(rounded(p.real * number), rounded(p.imag * number))
                     for p in start)  # scale

    def coordinate(self, value, start) -> float:
        """The unit coordinate of ``value`` (the inverse of :meth:`value`, clipped)."""
        if self.kind == "choice":
            if value not in self.choices:
                raise DesignFileError(f"tune: {self.key} = {value!r} is not one of "
                                      f"{list(self.choices)}")
            return (self.choices.index(value) + 0.5) / len(self.choices)
        if self.kind in ("linear", "int"):
            z = (float(value) - self.low) / (self.high - self.low)
        else:
            number = 1.0 if self.kind == "scale" else float(value)
            z = ((math.log(number) - math.log(self.low))
                 / (math.log(self.high) - math.log(self.low)))
        return float(min(max(z, 0.0), 1.0))


def _fields(obj) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(obj)) if dataclasses.is_dataclass(obj) \
        else ()


def get_value(spec: DesignSpec, key: str):
    """The value of ``section.key`` (or a top-level key) of ``spec``.

    Raises
    ------
    DesignFileError
        ``key`` names no key of a design file (one line, with the closest known key).
    """
    if not isinstance(key, str):
        raise DesignFileError(f"tune: a parameter must be a design-file key such as "
                              f"'adaptation.k', got {key!r}")
    section, _, name = key.rpartition(".")
    owner = getattr(spec, section) if section in _fields(spec) else None if section else spec
    known = [f"{s}.{n}" for s in _fields(spec) for n in _fields(getattr(spec, s))]
    if owner is None or name not in _fields(owner) or dataclasses.is_dataclass(
            getattr(owner, name)):
        raise DesignFileError(f"tune: unknown design-file key {key!r}{closest(key, known)}")
    return getattr(owner, name)


def set_value(spec: DesignSpec, key: str, value) -> DesignSpec:
    """``spec`` with ``section.key`` set to ``value``."""
    section, _, name = key.rpartition(".")
    if not section:
        return dataclasses.replace(spec, **{name: value})
    return dataclasses.replace(spec, **{section: dataclasses.replace(getattr(spec, section),
                                                                     **{name: value})})


#: The Q window a candidate with concurrent learning and no window gets, in samples.
CL_WINDOW_SAMPLES = 10
#: The keys :func:`with_sizes` may change: a tuned file writes them when they changed.
SIZED_KEYS = ("compensator.feedback_poles", "observer.poles", "lyapunov.q_diag",
              "compensator.integral_freeze", "compensator.integral_bound",
              "adaptation.q_window")


def sized_changes(start: DesignSpec, spec: DesignSpec) -> dict:
    """``{key: value}`` of the :data:`SIZED_KEYS` whose value in ``spec`` is not the start's
    (what :func:`with_sizes` changed besides the tuned keys)."""
    return {key: get_value(spec, key) for key in SIZED_KEYS
            if get_value(spec, key) != get_value(start, key)}


def with_sizes(spec: DesignSpec) -> DesignSpec:
    """``spec`` with as many poles and Q entries as its extensions need, and the options
    another option needs (docs/extensions.md).

    Switching integral action or the measurement filter on or off changes the order of the
    compensator: a missing feedback pole is added at half the slowest one (the integrator's
    mode, slow), a missing observer pole beyond the fastest (times 1.1), a missing Q entry as
    1; surplus ones are dropped from the end. Without integral action its options are off;
    concurrent learning without a Q window gets one of :data:`CL_WINDOW_SAMPLES` samples.
    """
    if not spec.compensator.integral:
        spec = dataclasses.replace(spec, compensator=dataclasses.replace(
            spec.compensator, integral_freeze=False, integral_bound=0.0))
    if spec.adaptation.cl_points and not spec.adaptation.q_window:
        spec = set_value(spec, "adaptation.q_window",
                         rounded(CL_WINDOW_SAMPLES * spec.sample_time))
    r, comp = spec.relative_degree, spec.compensator
    n_fb, n_e = r + int(comp.integral), 2 * r - 1 + comp.extra_states

    def fit(values: tuple, n: int, new) -> tuple:
        values = tuple(values[:n])
        while len(values) < n:
            values += (new(values),)
        return values
    feedback = fit(comp.feedback_poles, n_fb,
                   lambda v: complex(rounded(0.5 * max(p.real for p in v)), 0.0))
    observer = fit(spec.observer.poles, n_e,
                   lambda v: complex(rounded(1.1 * min(p.real for p in v)), 0.0))
    q = fit(spec.lyapunov.q_diag, n_e, lambda v: 1.0)
    return dataclasses.replace(
        spec, compensator=dataclasses.replace(comp, feedback_poles=feedback),
        observer=dataclasses.replace(spec.observer, poles=observer),
        lyapunov=dataclasses.replace(spec.lyapunov, q_diag=q))


def _with_start(choices: tuple, start) -> tuple:
    """``choices`` and the starting design's value, in order."""
    return tuple(sorted({*choices, start}))


def default_parameters(spec: DesignSpec) -> tuple[Parameter, ...]:
    """The parameters tuned when the design names none: around the starting design."""
    ad, net = spec.adaptation, spec.network
    out = [Parameter("adaptation.gamma_w", "log", ad.gamma_w / 10, ad.gamma_w * 10),
           Parameter("adaptation.gamma_v", "log", ad.gamma_v / 10, ad.gamma_v * 10),
           Parameter("adaptation.k", "linear", 0.0, max(4.0, 2 * ad.k)),
           Parameter("adaptation.w_norm_bound", "log", ad.w_norm_bound / 4, ad.w_norm_bound * 4),
           Parameter("adaptation.v_norm_bound", "log", ad.v_norm_bound / 4, ad.v_norm_bound * 4),
           Parameter("adaptation.projection", "choice", choices=PROJECTIONS),
           Parameter("actuator.hedge", "choice", choices=HEDGES),
           Parameter("compensator.integral", "choice", choices=(False, True)),
           Parameter("compensator.integral_freeze", "choice", choices=(False, True)),
           Parameter("adaptation.limited", "choice", choices=LIMITED),
           Parameter("adaptation.limited_leak", "log", 1.0, 100.0),
           Parameter("adaptation.hold_time", "choice",
                     choices=_with_start((0.0, 2.0, 5.0, 10.0), ad.hold_time)),
           Parameter("adaptation.hold_ramp", "log", 0.2, 5.0),
           Parameter("adaptation.damping", "choice", choices=DAMPINGS),
           Parameter("adaptation.q_window", "choice", choices=_with_start(
               (0.0, rounded(10 * spec.sample_time), rounded(50 * spec.sample_time)),
               ad.q_window)),
           Parameter("adaptation.gamma_q", "log", ad.gamma_q / 100, ad.gamma_q * 100),
           Parameter("adaptation.cl_points", "choice", choices=_with_start((0, 5, 10),
                                                                          ad.cl_points)),
           Parameter("adaptation.gamma_cl", "log", ad.gamma_cl / 100, ad.gamma_cl * 100),
           Parameter("compensator.filter_time_constant", "choice",
                     choices=(0.0, 3 * spec.sample_time, 6 * spec.sample_time)),
           Parameter("compensator.feedback_poles", "scale", 0.5, 2.0),
           Parameter("observer.poles", "scale", 0.5, 2.0),
           Parameter("network.n2", "int", max(2, net.n2 // 2), 2 * net.n2),
           Parameter("network.n1", "int", net.n1, 2 * net.n1),  # never below n (the start's)
           Parameter("network.sample_spacing", "choice", choices=tuple(sorted(
               {spec.sample_time, net.sample_spacing, 2 * net.sample_spacing})))]
    if spec.relative_degree > 1:
        out.append(Parameter("compensator.observer_poles", "scale", 0.5, 2.0))
    return tuple(out)


@dataclass(frozen=True)
class Space:
    """The tuned parameters around a starting design."""

    start: DesignSpec
    parameters: tuple[Parameter, ...]

    @property
    def dimension(self) -> int:
        """Number of coordinates."""
        return len(self.parameters)

    def decode(self, z) -> DesignSpec:
        """The design at the unit coordinates ``z`` (the starting design itself at x0)."""
        spec = self.start
        x0 = self.x0()
        for p, zi, z0 in zip(self.parameters, np.asarray(z, dtype=float), x0, strict=True):
            start = get_value(self.start, p.key)
            spec = set_value(spec, p.key, start if zi == z0 else p.value(zi, start))
        return with_sizes(spec)

    def x0(self) -> np.ndarray:
        """The starting design's coordinates."""
        return np.array([p.coordinate(get_value(self.start, p.key), get_value(self.start, p.key))
                         for p in self.parameters])

    def values(self, spec: DesignSpec) -> dict:
        """``{key: value}`` of the tuned keys in ``spec``."""
        return {p.key: get_value(spec, p.key) for p in self.parameters}


def space_of(spec: DesignSpec) -> Space:
    """The space of the design's ``[tune]`` section (``parameters``, ``ranges``), or the
    defaults.

    ``parameters`` lists keys of :func:`default_parameters` (their kinds and ranges) or
    other numeric keys (log-uniform within a factor 4 of their value); ``ranges`` maps a
    key to ``[low, high]`` (or, for a choice, its list of choices).
    """
    defaults = {p.key: p for p in default_parameters(spec)}
    keys = list(spec.tune.parameters) or list(defaults)
    ranges = spec.tune.ranges
    for key in ranges:
        if key not in keys:
            raise DesignFileError(f"tune.ranges: {key!r} is not among tune.parameters")
    params = []
    for key in keys:
        base = defaults.get(key) or _extra(spec, key, ranges.get(key))
        if key in ranges:
            value = ranges[key]
            numbers = isinstance(value, list) and len(value) == 2 and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                for v in value)
            if base.kind == "choice" and not (isinstance(value, list) and value):
                raise DesignFileError(f"tune.ranges.{key}: expected a list of choices, got "
                                      f"{value!r}")
            if base.kind != "choice" and not numbers:
                raise DesignFileError(f"tune.ranges.{key}: expected [low, high], two finite "
                                      f"numbers, got {value!r}")
            base = (dataclasses.replace(base, choices=tuple(value)) if base.kind == "choice"
                    else dataclasses.replace(base, low=float(value[0]), high=float(value[1])))
        params.append(base)
    return Space(spec, tuple(params))


def _extra(spec: DesignSpec, key: str, given=None) -> Parameter:
    """A parameter outside the defaults: by the range ``given`` in tune.ranges (two numbers:
    linear between them; another list: its choices), else a number by its current value
    (log around it)."""
    value = get_value(spec, key)
    if isinstance(given, list) and given:
        numbers = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in given)
        if numbers and len(given) == 2 and not isinstance(value, bool):
            return Parameter(key, "int" if isinstance(value, int) else "linear",
                             float(given[0]), float(given[1]))
        return Parameter(key, "choice", choices=tuple(given))
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value <= 0:
        raise DesignFileError(f"tune: {key!r} has no default range: give one in tune.ranges")
    kind = "int" if isinstance(value, int) else "log"
    return Parameter(key, kind, value / 4, value * 4)
