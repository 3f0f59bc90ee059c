"""Design specifications: the dataclasses behind a design file (TOML).

A design file holds every parameter of one controller design. Its tables map
one-to-one onto the dataclasses below; unknown keys, missing keys and wrong
types are :class:`~nacgen.errors.DesignFileError` with a one-line message.
Poles are written as a real number, or ``[re, im]`` for the pair re +- j im.
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
import types
import typing
from dataclasses import dataclass
from pathlib import Path

from nacgen.choices import PRECISIONS
from nacgen.design import runtime_parameters
from nacgen.design.true_plant import TruePlantSpec
from nacgen.design.uncertainty import UncertaintySpec
from nacgen.errors import DesignFileError, closest  # closest: re-exported (0.2's home)
from nacgen.limits import DESIGN as DESIGN_LIMITS

#: The weight bounds of (27) (``[adaptation] projection``); the first is the default.
PROJECTIONS = ("norm", "smooth")
#: What the hedge (35) reacts to (``[actuator] hedge``); the first is the default.
HEDGES = ("full", "magnitude")
#: Anti-windup of the weights while the actuator is limited (``[adaptation] limited``).
LIMITED = ("none", "freeze", "leak")
#: The damping of (27) (``[adaptation] damping``): the paper's constant k (a
#: sigma-modification) or k |xi| (the e-modification).
DAMPINGS = ("sigma", "e")

Poles = tuple[complex, ...]

#: Resource limits: sizes beyond them are refused before anything is built
#: (:data:`nacgen.limits.DESIGN`).
LIMITS = DESIGN_LIMITS
#: The keywords of C99 (no design name may be one: it prefixes C symbols).
C_KEYWORDS = frozenset({
    "auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else",
    "enum", "extern", "float", "for", "goto", "if", "inline", "int", "long", "register",
    "restrict", "return", "short", "signed", "sizeof", "static", "struct", "switch", "typedef",
    "union", "unsigned", "void", "volatile", "while", "_Bool", "_Complex", "_Imaginary"})
_C_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def c_identifier(name: str) -> bool:
    """Whether ``name`` can prefix C symbols: ASCII letters, digits, underscores, no keyword."""
    return bool(_C_IDENTIFIER.fullmatch(name)) and name not in C_KEYWORDS





@dataclass(frozen=True)
class TargetSpec:
    """The linear target G_d(s) = b0 / (s^r + a_{r-1} s^{r-1} + ... + a_0), (12)/(32)."""

    b0: float
    a: tuple[float, ...]  # a_0 ... a_{r-1}


@dataclass(frozen=True)
class ReferenceModelSpec:
    """Reference model (30): poles of a unit-DC-gain model of order r."""

    poles: Poles


@dataclass(frozen=True)
class CompensatorSpec:
    """Compensator (17) of order r-1: state-feedback poles (r) and reduced-observer poles (r-1).

    Extensions (docs/extensions.md), off by default: ``integral = true`` adds integral
    action on the tracking error (one more state, r + 1 feedback poles), with
    ``integral_freeze`` (the integrator stops while the weights are limited) and
    ``integral_bound`` (its state clamped, a runtime parameter);
    ``filter_time_constant > 0`` puts a first-order filter on the measured error in the
    compensator's path (one more state), included in Abar, P and the observer.
    """

    feedback_poles: Poles
    observer_poles: Poles
    integral: bool = False
    filter_time_constant: float = 0.0  # s; 0: no measurement filter
    integral_freeze: bool = False  # the integrator stops while the weights are limited
    integral_bound: float = 0.0  # |integrator| <= this after each update; 0: none

    @property
    def extra_states(self) -> int:
        """States beyond the paper's r - 1: one for the integrator, one for the filter."""
        return int(self.integral) + int(self.filter_time_constant > 0)


@dataclass(frozen=True)
class ObserverSpec:
    """Error observer (19): the 2r-1 poles of Abar - K Cbar."""

    poles: Poles


@dataclass(frozen=True)
class LyapunovSpec:
    """Q of (27), diagonal, 2r-1 entries."""

    q_diag: tuple[float, ...]


@dataclass(frozen=True)
class NetworkSpec:
    """Single-hidden-layer network (21), (25), (28)."""

    n1: int  # samples of y in mu (n1 >= n); n1 - r samples of v
    n2: int  # hidden neurons
    activation_potential: float  # a of (28)
    sample_spacing: float  # d of (8), a multiple of the sample time
    y_scale: float  # normalisation of the y samples in mu
    v_scale: float  # normalisation of the v samples in mu
    init_scale: float  # standard deviation of the random initial V0
    seed: int  # seed of V0
    ybar_samples: int = 0  # samples of each further measured output (ybar) in mu; 0: none
    ybar_scale: float = 1.0  # normalisation of the ybar samples in mu


@dataclass(frozen=True)
class AdaptationSpec:
    """Weight laws (27) and their robustness modifications: defaults of runtime parameters."""

    gamma_v: float
    gamma_w: float
    k: float  # damping towards (V0, W0): sigma-modification (k |xi| with damping = "e")
    v_norm_bound: float  # ||V||_F after each update is at most this (norm projection)
    w_norm_bound: float  # ||W||_F after each update is at most this
    projection: str = "norm"  # "norm": the bound only; "smooth": also the projection operator
    projection_tolerance: float = 0.2  # epsilon of the smooth projection's boundary layer
    limited: str = "none"  # anti-windup while limited: "none", "freeze", "leak"
    limited_leak: float = 10.0  # "leak": k times (1 + this) while limited
    hold_time: float = 0.0  # s: adaptation pauses on a command held this long; 0: never
    hold_ramp: float = 1.0  # s: the pause's ramp
    damping: str = "sigma"  # "sigma": k (W - W0) as (27); "e": k |xi| (W - W0)
    q_window: float = 0.0  # s: the Q-modification's window; 0: none
    gamma_q: float = 1.0  # the Q-modification's gain
    cl_points: int = 0  # concurrent learning: recorded points; 0: none
    cl_spacing: float = 0.0  # s between recorded points; 0: the Q window's length
    gamma_cl: float = 1.0  # concurrent learning's gain


@dataclass(frozen=True)
class ActuatorSpec:
    """Known actuator limits used by the hedge (35) and the simulated actuator."""

    magnitude_limit: float  # |delta_c| bound, in the input's model unit
    rate_limit: float  # |d delta_c / dt| bound, per second
    safe_command: float = 0.0  # the command after a state reset (optional, default 0)
    hedge: str = "full"  # (35) of both limits; "magnitude": of the magnitude limit only


@dataclass(frozen=True)
class InversionSpec:
    """Approximate inversion (3)/(34): exact when the model is affine in u, else Newton."""

    newton_iterations: int  # fixed at generation time; unused for an affine model
    tolerance: float  # |g_r_hat(u) - v| <= tolerance (1 + |v|) counts as converged
    fallback: str = "best"  # when Newton fails: "best" of prev, +-limit, last iterate; "hold"


@dataclass(frozen=True)
class CodegenSpec:
    """Options of the generated C (the optional section ``[codegen]``)."""

    precision: str = "double"  # the scalar type of the generated C: "double" or "float"


@dataclass(frozen=True)
class OperationSpec:
    """Scenario classes of realistic operation added to the design's library (the optional
    section ``[operation]``, :mod:`nacgen.simulation.operation`); no part of the generated code.

    Amplitudes and noise levels are in the unit shown of the plant's output (ybar's own
    unit for ``noise_ybar``); an amplitude of 0 leaves its class out.
    """

    hold_duration: float = 120.0  # s, every hold
    hold_window: float = 60.0  # s: holds are scored over their last window
    hold_fractions: tuple[float, ...] = (0.5, 0.9)  # of the largest exactly-trackable hold
    dc_hold_fraction: float = 0.6  # of the DC limit: a hold beyond the trackable one; 0 none
    infeasible_hold: float = 0.0  # beyond the DC limit; 0: four times the DC limit
    noise_y: tuple[float, ...] = ()  # white noise on y, one scenario per level
    noise_ybar: tuple[float, ...] = ()  # on every ybar entry, per level (or empty: none)
    noise_seed: int = 7
    random_amplitude: float = 0.0  # random steps within +-amplitude; 0: none
    random_duration: float = 300.0  # s
    random_dwell: tuple[float, ...] = (2.0, 8.0)  # s, each level held between these
    random_seed: int = 11
    delay: float = 0.0  # s: a true input delay near the margin; 0: none
    recover_level: float = 0.0  # a command beyond reach; 0: twice the true DC limit
    recover_hold: float = 60.0  # s it is held (the actuator saturated for long) ...
    recover_after: float = 60.0  # s ... then the command returns within reach for this long
    recover_window: float = 30.0  # s: the recover runs are scored over their last window
    recover_fraction: float = 0.5  # the second return: this share of the trackable hold; 0 none
    sine_duration: float = 100.0  # s of each sine class; 0: no sine classes
    sine_fraction: float = 0.5  # of the output amplitude the actuator can drive at the frequency
    sine_actuator_factor: float = 0.5  # sine-actuator at this many times the actuator bandwidth
    exclude: tuple[str, ...] = ()  # classes left out, by name pattern ("hold-infeasible")
    # classes run and judged as ever but expected unhealthy, by name pattern: a limitation
    # the design states (its comment says why), which validate reports and does not fail on
    known_unhealthy: tuple[str, ...] = ()


@dataclass(frozen=True)
class TuneSpec:
    """What ``nacgen tune`` searches (the optional section ``[tune]``, :mod:`nacgen.tune`);
    no part of the generated code.

    ``parameters`` lists design-file keys (``section.key``; empty: the defaults of
    :func:`nacgen.tune.space.default_parameters`); ``ranges`` maps a key to ``[low, high]``
    or, for a choice, to its choices; ``targets`` maps a scenario name pattern to the error
    (unit shown) it should reach (the others: no worse than the starting design);
    ``exclude`` names scenarios (a trailing ``*`` matches
    a prefix) whose error is not minimised (they count for health and the wrong side only).
    """

    parameters: tuple[str, ...] = ()
    ranges: dict = dataclasses.field(default_factory=dict)
    targets: dict = dataclasses.field(default_factory=dict)  # scenario pattern -> error
    network_factor: float = 3.0  # the network must make nominal this many times better
    delay_floor: float = 0.0  # s of true input delay the tuned design must stay healthy at
    exclude: tuple[str, ...] = ("hold-dc-*", "hold-infeasible", "limits-unhedged")


@dataclass(frozen=True)
class DesignSpec:
    """One whole controller design, as read from a design file."""

    name: str
    plant: str  # "module:function" returning a Plant
    model: str  # "module:function" returning an ApproximateModel
    scenarios: str  # "module:function" returning a list of Scenario (one named "nominal")
    relative_degree: int
    sample_time: float  # controller sample time T_s, s
    plant_substeps: int  # RK4 steps of the simulated plant per controller sample
    target: TargetSpec
    reference_model: ReferenceModelSpec
    compensator: CompensatorSpec
    observer: ObserverSpec
    lyapunov: LyapunovSpec
    network: NetworkSpec
    adaptation: AdaptationSpec
    actuator: ActuatorSpec
    inversion: InversionSpec
    codegen: CodegenSpec = CodegenSpec()  # optional section: the default is double
    operation: OperationSpec = OperationSpec()  # optional: scenario classes of operation
    tune: TuneSpec = TuneSpec()  # optional: what nacgen tune searches
    uncertainty: UncertaintySpec | None = None  # optional: what nacgen montecarlo samples
    true_plant: TruePlantSpec = TruePlantSpec()  # optional: what the controller does not know

    @property
    def delay_samples(self) -> int:
        """Spacing d of the delay lines, in controller samples."""
        return int(round(self.network.sample_spacing / self.sample_time))


def _type_name(tp) -> str:
    return getattr(tp, "__name__", str(tp))


def _convert(value, tp, where: str):
    """Check and convert one TOML value to the annotated type ``tp``."""
    if isinstance(tp, types.UnionType):  # an optional section: ``X | None``
        tp = next(t for t in typing.get_args(tp) if t is not type(None))
    if hasattr(tp, "from_table"):  # a section with its own parser
        return tp.from_table(value, where)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise DesignFileError(f"{where}: expected a table")
        return _build(tp, value, where)
    if tp == Poles:
        if not isinstance(value, list):
            raise DesignFileError(f"{where}: expected a list of poles")
        return tuple(p for i, v in enumerate(value) for p in _pole(v, f"{where}[{i}]"))
    if typing.get_origin(tp) is tuple:
        item = typing.get_args(tp)[0]
        if not isinstance(value, list):
            raise DesignFileError(f"{where}: expected a list of {_plural(item)}")
        return tuple(_convert(v, item, f"{where}[{i}]") for i, v in enumerate(value))
    if tp is dict:
        if not isinstance(value, dict):
            raise DesignFileError(f"{where}: expected a table")
        return dict(value)
    if tp is bool:
        if not isinstance(value, bool):
            raise DesignFileError(f"{where}: expected true or false, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise DesignFileError(f"{where}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise DesignFileError(f"{where}: expected a finite number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise DesignFileError(f"{where}: expected an integer, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise DesignFileError(f"{where}: expected a string, got {value!r}")
        return value
    raise TypeError(f"unsupported field type {_type_name(tp)}")  # pragma: no cover


def _plural(tp) -> str:
    return {float: "numbers", str: "strings", int: "integers"}.get(tp, "values")


def _pole(value, where: str) -> tuple[complex, ...]:
    """A real pole, or ``[re, im]`` giving the pair re +- j im."""
    if isinstance(value, list):
        if len(value) != 2:
            raise DesignFileError(f"{where}: a complex pole pair is [re, im]")
        re = _convert(value[0], float, where)
        im = _convert(value[1], float, where)
        if im <= 0:
            raise DesignFileError(f"{where}: the imaginary part of [re, im] must be > 0")
        return (complex(re, im), complex(re, -im))
    return (complex(_convert(value, float, where), 0.0),)


def _build(cls, table: dict, where: str):
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(table) - set(names))
    if unknown:
        kind = "key" if where else "key or section"
        raise DesignFileError(f"{where or 'top level'}: unknown {kind}(s) "
                              f"{', '.join(unknown)}{closest(unknown[0], names)}; known: "
                              f"{', '.join(names)}")
    required = [f.name for f in dataclasses.fields(cls)
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    missing = [n for n in required if n not in table]
    if missing:
        raise DesignFileError(f"{where or 'top level'}: missing key(s) {', '.join(missing)}")
    kwargs = {n: _convert(table[n], hints[n], f"{where}.{n}" if where else n) for n in names
              if n in table}
    return cls(**kwargs)


def _need(cond: bool, msg: str) -> None:
    """Raise :class:`DesignFileError` with ``msg`` unless ``cond``."""
    if not cond:
        raise DesignFileError(msg)


def _validate(spec: DesignSpec) -> None:
    """Checks that need only the file (the plant-dependent ones are in the linear design),
    in the file's order: timing and name, the linear parts, the network, the adaptation
    and actuator, the inversion and the rest."""
    for check in (_validate_timing, _validate_linear, _validate_network,
                  _validate_adaptation, _validate_rest):
        check(spec)


def _validate_timing(spec: DesignSpec) -> None:
    """Relative degree, sample time, plant substeps, name."""
    r = spec.relative_degree
    _need(r >= 1, f"relative_degree must be >= 1, got {r}")
    _need(spec.sample_time > 0, f"sample_time must be > 0, got {spec.sample_time}")
    _need(LIMITS["sample_time_min"] <= spec.sample_time <= LIMITS["sample_time_max"],
          f"sample_time = {spec.sample_time} s is outside {LIMITS['sample_time_min']:g}.."
          f"{LIMITS['sample_time_max']:g} s")
    _need(1 <= spec.plant_substeps <= LIMITS["plant_substeps"],
          f"plant_substeps must be 1..{LIMITS['plant_substeps']}, got {spec.plant_substeps}")
    _need(c_identifier(spec.name), f"name must be a C identifier (ASCII letters, digits, _; "
          f"not a C keyword), got {spec.name!r}")


def _validate_linear(spec: DesignSpec) -> None:
    """The target dynamics, reference model (30), compensator (17), observer (19), Q."""
    r = spec.relative_degree
    _need(spec.target.b0 > 0, "target.b0 must be > 0")
    _need(len(spec.target.a) == r, f"target.a has {len(spec.target.a)} entries, but "
          f"relative_degree = {r} needs {r} (a_0..a_{r - 1}): fix target.a, or relative_degree "
          f"if it is not the plant's")
    _need(len(spec.reference_model.poles) == r, f"reference_model.poles: need {r} poles")
    n_i = int(spec.compensator.integral)
    _need(len(spec.compensator.feedback_poles) == r + n_i,
          f"compensator.feedback_poles: need {r + n_i} poles"
          + (" (r + 1 with integral action)" if n_i else ""))
    _need(len(spec.compensator.observer_poles) == r - 1,
          f"compensator.observer_poles: need {r - 1} poles")
    tau_f = spec.compensator.filter_time_constant
    _need(tau_f == 0 or 2 * spec.sample_time <= tau_f <= 1.0,
          f"compensator.filter_time_constant must be 0 (none) or {2 * spec.sample_time:g}..1 s "
          f"(at least 2 samples), got {tau_f}")
    n_e = 2 * r - 1 + spec.compensator.extra_states
    extra = spec.compensator.extra_states
    _need(len(spec.observer.poles) == n_e, f"observer.poles: need {n_e} poles"
          + (f" (2r - 1 + {extra} for the compensator's extensions)" if extra else ""))
    _need(len(spec.lyapunov.q_diag) == n_e, f"lyapunov.q_diag: need {n_e} entries")
    _need(all(q > 0 for q in spec.lyapunov.q_diag), "lyapunov.q_diag: entries must be > 0 (Q > 0)")


def _validate_network(spec: DesignSpec) -> None:
    """The network (21), (25): sizes, scales, its delay line."""
    r = spec.relative_degree
    net = spec.network
    _need(net.n1 >= r, f"network.n1 must be >= relative_degree={r}")
    _need(net.n1 <= LIMITS["n1"], f"network.n1 = {net.n1} exceeds the limit {LIMITS['n1']}")
    _need(1 <= net.n2 <= LIMITS["n2"], f"network.n2 must be 1..{LIMITS['n2']}, got {net.n2}")
    n_mu = 1 + 2 * net.n1 - r
    weights = n_mu * net.n2 + net.n2 + 1
    _need(weights <= LIMITS["weights"], f"network: n1 = {net.n1}, n2 = {net.n2} give {weights} "
          f"weights, above the limit {LIMITS['weights']}")
    _need(net.seed >= 0, f"network.seed must be >= 0, got {net.seed}")
    _need(0 <= net.ybar_samples <= LIMITS["n1"], f"network.ybar_samples must be 0.."
          f"{LIMITS['n1']}, got {net.ybar_samples}")
    _need(net.ybar_scale > 0, "network.ybar_scale must be > 0")
    _need(net.activation_potential > 0, "network.activation_potential must be > 0")
    _need(net.y_scale > 0 and net.v_scale > 0, "network.y_scale and v_scale must be > 0")
    _need(net.init_scale >= 0, "network.init_scale must be >= 0")
    ratio = net.sample_spacing / spec.sample_time
    _need(net.sample_spacing > 0 and abs(ratio - round(ratio)) < 1e-9,
          "network.sample_spacing must be a positive multiple of sample_time")
    line = (net.n1 - 1) * round(ratio)
    _need(line <= LIMITS["delay_line"], f"network: n1 = {net.n1} samples spaced "
          f"{net.sample_spacing} s hold {line} samples, above the limit {LIMITS['delay_line']}")


def _validate_adaptation(spec: DesignSpec) -> None:
    """The weight laws (27), the hedge (35), the options."""
    ad = spec.adaptation
    _need(ad.projection in PROJECTIONS, f"adaptation.projection must be one of "
          f"{', '.join(repr(p) for p in PROJECTIONS)}, got {ad.projection!r}")
    _need(0 < ad.projection_tolerance < 1, "adaptation.projection_tolerance must be in (0, 1), "
          f"got {ad.projection_tolerance}")
    _need(spec.actuator.hedge in HEDGES, f"actuator.hedge must be one of "
          f"{', '.join(repr(h) for h in HEDGES)}, got {spec.actuator.hedge!r}")
    _validate_options(spec, _need)
    _need(ad.gamma_v >= 0 and ad.gamma_w >= 0 and ad.k >= 0, "adaptation gains must be >= 0")
    _need(ad.v_norm_bound > 0 and ad.w_norm_bound > 0, "adaptation norm bounds must be > 0")
    _need(spec.actuator.magnitude_limit > 0 and spec.actuator.rate_limit > 0,
          "actuator limits must be > 0")
    _need(abs(spec.actuator.safe_command) <= spec.actuator.magnitude_limit,
          f"actuator.safe_command = {spec.actuator.safe_command} is outside the magnitude "
          f"limit +-{spec.actuator.magnitude_limit}")


def _validate_rest(spec: DesignSpec) -> None:
    """Inversion (34), operation classes, tune, code generation."""
    _need(1 <= spec.inversion.newton_iterations <= LIMITS["newton_iterations"],
          f"inversion.newton_iterations must be 1..{LIMITS['newton_iterations']}")
    _need(spec.inversion.tolerance > 0, "inversion.tolerance must be > 0")
    _need(spec.inversion.fallback in ("best", "hold"),
          f"inversion.fallback must be 'best' or 'hold', got {spec.inversion.fallback!r}")
    _validate_operation(spec.operation, _need)
    _need(spec.tune.delay_floor >= 0, "tune.delay_floor must be >= 0")
    _need(spec.tune.network_factor >= 0, "tune.network_factor must be >= 0")
    _need(all(isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0
              for v in spec.tune.targets.values()), "tune.targets: each must be a number > 0")
    _need(spec.codegen.precision in PRECISIONS, f"codegen.precision must be one of "
          f"{', '.join(repr(p) for p in PRECISIONS)}, got {spec.codegen.precision!r}")


def window_samples(seconds: float, sample_time: float) -> int | None:
    """``seconds`` in samples when it is a positive multiple of ``sample_time``, else None."""
    ratio = seconds / sample_time
    return int(round(ratio)) if seconds > 0 and abs(ratio - round(ratio)) < 1e-9 else None


def _validate_options(spec: DesignSpec, need) -> None:
    """Checks of the options of the weight laws and of integral action (docs/extensions.md)."""
    ad, comp, ts = spec.adaptation, spec.compensator, spec.sample_time

    def choice(key: str, value: str, choices: tuple[str, ...]) -> None:
        need(value in choices, f"adaptation.{key} must be one of "
             f"{', '.join(repr(c) for c in choices)}, got {value!r}")

    choice("limited", ad.limited, LIMITED)
    choice("damping", ad.damping, DAMPINGS)
    need(ad.limited_leak >= 0, f"adaptation.limited_leak must be >= 0, got {ad.limited_leak}")
    need(ad.hold_time >= 0, f"adaptation.hold_time must be >= 0 (0: off), got {ad.hold_time}")
    need(ad.hold_ramp > 0, f"adaptation.hold_ramp must be > 0, got {ad.hold_ramp}")
    need(ad.gamma_q >= 0 and ad.gamma_cl >= 0, "adaptation.gamma_q and gamma_cl must be >= 0")
    n_q = window_samples(ad.q_window, ts)
    need(ad.q_window == 0 or n_q is not None, f"adaptation.q_window must be 0 (off) or a "
         f"positive multiple of sample_time, got {ad.q_window}")
    need(ad.q_window == 0 or n_q <= LIMITS["q_window"], f"adaptation.q_window = "
         f"{ad.q_window} s is {n_q} samples, above the limit {LIMITS['q_window']}")
    need(0 <= ad.cl_points <= LIMITS["cl_points"], f"adaptation.cl_points must be "
         f"0..{LIMITS['cl_points']}, got {ad.cl_points}")
    need(ad.cl_points == 0 or ad.q_window > 0, "adaptation.cl_points > 0 needs q_window > 0: "
         "concurrent learning records the Q window's estimate of the model error")
    need(ad.cl_spacing == 0 or window_samples(ad.cl_spacing, ts) is not None,
         f"adaptation.cl_spacing must be 0 (the Q window) or a positive multiple of "
         f"sample_time, got {ad.cl_spacing}")
    need(comp.integral_bound >= 0, f"compensator.integral_bound must be >= 0 (0: none), got "
         f"{comp.integral_bound}")
    need(comp.integral or not (comp.integral_freeze or comp.integral_bound),
         "compensator.integral_freeze and integral_bound need integral = true")


def _validate_operation(op: OperationSpec, need) -> None:
    """Checks of the ``[operation]`` section."""
    need(op.hold_duration > 0 and 0 < op.hold_window <= op.hold_duration,
         "operation: hold_duration must be > 0 and 0 < hold_window <= hold_duration")
    need(all(0 < f <= 1 for f in op.hold_fractions),
         "operation.hold_fractions: each must be in (0, 1] (of the trackable hold)")
    need(0 <= op.dc_hold_fraction <= 1, "operation.dc_hold_fraction must be in [0, 1]")
    need(op.infeasible_hold >= 0, "operation.infeasible_hold must be >= 0")
    need(all(n > 0 for n in op.noise_y + op.noise_ybar), "operation: noise levels must be > 0")
    need(not op.noise_ybar or len(op.noise_ybar) == len(op.noise_y),
         f"operation.noise_ybar: need {len(op.noise_y)} levels (one per noise_y) or none")
    need(op.random_amplitude >= 0 and op.random_duration > 0,
         "operation: random_amplitude must be >= 0 and random_duration > 0")
    need(len(op.random_dwell) == 2 and 0 < op.random_dwell[0] <= op.random_dwell[1],
         "operation.random_dwell: [shortest, longest] with 0 < shortest <= longest")
    need(op.delay >= 0, "operation.delay must be >= 0")
    need(op.recover_level >= 0 and op.recover_hold > 0 and op.recover_after > 0
         and 0 < op.recover_window <= op.recover_after,
         "operation: recover_level must be >= 0, recover_hold and recover_after > 0, and "
         "0 < recover_window <= recover_after")
    need(0 <= op.recover_fraction <= 1, "operation.recover_fraction must be in [0, 1]")
    need(op.sine_duration >= 0 and 0 < op.sine_fraction <= 1 and op.sine_actuator_factor > 0,
         "operation: sine_duration must be >= 0, sine_fraction in (0, 1], "
         "sine_actuator_factor > 0")


#: Keys of the design file that only set defaults of runtime parameters: the generated
#: code does not depend on them (section -> keys; :mod:`nacgen.design.runtime_parameters`).
RUNTIME_KEYS: dict[str, tuple[str, ...]] = runtime_parameters.runtime_keys()
#: The extensions (docs/extensions.md): left out of the record at their defaults, so
#: that a design without them keeps the identity and code it had before they existed.
EXTENSION_DEFAULTS = {
    ("compensator", "integral"): False, ("compensator", "filter_time_constant"): 0.0,
    ("adaptation", "projection"): "norm", ("actuator", "hedge"): "full",
    ("adaptation", "limited"): "none", ("adaptation", "hold_time"): 0.0,
    ("adaptation", "damping"): "sigma", ("adaptation", "q_window"): 0.0,
    ("adaptation", "cl_points"): 0, ("adaptation", "cl_spacing"): 0.0,
    ("compensator", "integral_freeze"): False, ("compensator", "integral_bound"): 0.0}


def structural_dict(spec: DesignSpec) -> dict:
    """The design file's values that the generated code depends on (runtime defaults left out).

    Poles as ``[re, im]``; the runtime keys (:data:`RUNTIME_KEYS`) are not in it, so
    changing a gain in the design file does not make the generated files stale; a key that
    also switches an option (``hold_time``, ``integral_bound``: 0 is off) is ``true`` when
    the option is on.
    """
    def plain(obj):
        if isinstance(obj, complex):
            return [obj.real, obj.imag]
        if isinstance(obj, (list, tuple)):
            return [plain(o) for o in obj]
        if isinstance(obj, dict):
            return {k: plain(v) for k, v in obj.items()}
        return obj
    table = plain(dataclasses.asdict(spec))
    table.pop("codegen", None)  # the record states the precision it was generated in
    table.pop("operation", None)  # scenarios only
    table.pop("tune", None)  # the tuner's search only
    table.pop("uncertainty", None)  # Monte Carlo campaigns only
    table.pop("true_plant", None)  # the simulated runs only
    for section, keys in RUNTIME_KEYS.items():
        for key in keys:
            table[section].pop(key, None)
        if not table[section]:
            table.pop(section, None)
    for param in runtime_parameters.switches():
        if param.present(spec):
            section, key = param.design_key.split(".")
            table.setdefault(section, {})[key] = True
    if spec.adaptation.projection == "norm":  # the tolerance has no effect then
        table["adaptation"].pop("projection_tolerance", None)
    for (section, key), default in EXTENSION_DEFAULTS.items():
        if section in table and table[section].get(key) == default:
            del table[section][key]
            if not table[section]:
                del table[section]
    return table


def load_design(path: str | Path) -> DesignSpec:
    """Read, check and return the design file at ``path``.

    Raises
    ------
    DesignFileError
        The file is missing, not TOML, or its content does not fit the spec.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise DesignFileError(f"{path}: cannot read design file ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise DesignFileError(f"{path}: not a text (UTF-8) file, byte {exc.start} "
                              f"({exc.reason}): is this the design file?") from None
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DesignFileError(f"{path}: not valid TOML ({exc})") from None
    try:
        spec = _build(DesignSpec, table, "")
        _validate(spec)
    except DesignFileError as exc:
        raise DesignFileError(f"{path}: {exc}") from None
    return spec
