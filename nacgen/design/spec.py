"""Design specifications: the dataclasses behind a design file (TOML).

A design file holds every parameter of one controller design. Its tables map
one-to-one onto the dataclasses below; unknown keys, missing keys and wrong
types are :class:`~nacgen.errors.DesignFileError` with a one-line message.
Poles are written as a real number, or ``[re, im]`` for the pair re +- j im.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
import tomllib
import types
import typing
from dataclasses import dataclass
from pathlib import Path

from nacgen.design.uncertainty import UncertaintySpec
from nacgen.errors import DesignFileError

Poles = tuple[complex, ...]

#: Resource limits: sizes beyond them are refused before anything is built.
LIMITS = {
    "sample_time_min": 1e-5,  # s
    "sample_time_max": 10.0,  # s
    "plant_substeps": 1000,
    "n1": 100,
    "n2": 500,
    "weights": 20_000,  # entries of V and W together
    "delay_line": 10_000,  # samples held in the network's delay lines
    "newton_iterations": 50,
}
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


def closest(name: str, known) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``known``, or empty."""
    match = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    return f" (did you mean {match[0]!r}?)" if match else ""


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
    """Compensator (17) of order r-1: state-feedback poles (r) and reduced-observer poles (r-1)."""

    feedback_poles: Poles
    observer_poles: Poles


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


@dataclass(frozen=True)
class AdaptationSpec:
    """Weight laws (27) and their robustness modifications: defaults of runtime parameters."""

    gamma_v: float
    gamma_w: float
    k: float  # e-modification-like damping towards (V0, W0)
    v_norm_bound: float  # ||V||_F after each update is at most this (norm projection)
    w_norm_bound: float  # ||W||_F after each update is at most this


@dataclass(frozen=True)
class ActuatorSpec:
    """Known actuator limits used by the hedge (35) and the simulated actuator."""

    magnitude_limit: float  # |delta_c| bound, in the input's model unit
    rate_limit: float  # |d delta_c / dt| bound, per second
    safe_command: float = 0.0  # the command after a state reset (optional, default 0)


@dataclass(frozen=True)
class InversionSpec:
    """Approximate inversion (3)/(34): exact when the model is affine in u, else Newton."""

    newton_iterations: int  # fixed at generation time; unused for an affine model
    tolerance: float  # |g_r_hat(u) - v| <= tolerance (1 + |v|) counts as converged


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
    #: What a Monte Carlo campaign samples (optional; no part of the generated code).
    uncertainty: UncertaintySpec | None = None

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
        if not isinstance(value, list):
            raise DesignFileError(f"{where}: expected a list of numbers")
        return tuple(_convert(v, float, f"{where}[{i}]") for i, v in enumerate(value))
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


def _validate(spec: DesignSpec) -> None:
    """Checks that need only the file (the plant-dependent ones are in the linear design)."""
    r = spec.relative_degree

    def need(cond: bool, msg: str) -> None:
        if not cond:
            raise DesignFileError(msg)

    need(r >= 1, f"relative_degree must be >= 1, got {r}")
    need(spec.sample_time > 0, f"sample_time must be > 0, got {spec.sample_time}")
    need(LIMITS["sample_time_min"] <= spec.sample_time <= LIMITS["sample_time_max"],
         f"sample_time = {spec.sample_time} s is outside {LIMITS['sample_time_min']:g}.."
         f"{LIMITS['sample_time_max']:g} s")
    need(1 <= spec.plant_substeps <= LIMITS["plant_substeps"],
         f"plant_substeps must be 1..{LIMITS['plant_substeps']}, got {spec.plant_substeps}")
    need(c_identifier(spec.name), f"name must be a C identifier (ASCII letters, digits, _; "
         f"not a C keyword), got {spec.name!r}")
    need(spec.target.b0 > 0, "target.b0 must be > 0")
    need(len(spec.target.a) == r, f"target.a has {len(spec.target.a)} entries, but "
         f"relative_degree = {r} needs {r} (a_0..a_{r - 1}): fix target.a, or relative_degree "
         f"if it is not the plant's")
    need(len(spec.reference_model.poles) == r, f"reference_model.poles: need {r} poles")
    need(len(spec.compensator.feedback_poles) == r, f"compensator.feedback_poles: need {r} poles")
    need(len(spec.compensator.observer_poles) == r - 1,
         f"compensator.observer_poles: need {r - 1} poles")
    need(len(spec.observer.poles) == 2 * r - 1, f"observer.poles: need {2 * r - 1} poles")
    need(len(spec.lyapunov.q_diag) == 2 * r - 1, f"lyapunov.q_diag: need {2 * r - 1} entries")
    need(all(q > 0 for q in spec.lyapunov.q_diag), "lyapunov.q_diag: entries must be > 0 (Q > 0)")
    net = spec.network
    need(net.n1 >= r, f"network.n1 must be >= relative_degree={r}")
    need(net.n1 <= LIMITS["n1"], f"network.n1 = {net.n1} exceeds the limit {LIMITS['n1']}")
    need(1 <= net.n2 <= LIMITS["n2"], f"network.n2 must be 1..{LIMITS['n2']}, got {net.n2}")
    n_mu = 1 + 2 * net.n1 - r
    weights = n_mu * net.n2 + net.n2 + 1
    need(weights <= LIMITS["weights"], f"network: n1 = {net.n1}, n2 = {net.n2} give {weights} "
         f"weights, above the limit {LIMITS['weights']}")
    need(net.seed >= 0, f"network.seed must be >= 0, got {net.seed}")
    need(net.activation_potential > 0, "network.activation_potential must be > 0")
    need(net.y_scale > 0 and net.v_scale > 0, "network.y_scale and v_scale must be > 0")
    need(net.init_scale >= 0, "network.init_scale must be >= 0")
    ratio = net.sample_spacing / spec.sample_time
    need(net.sample_spacing > 0 and abs(ratio - round(ratio)) < 1e-9,
         "network.sample_spacing must be a positive multiple of sample_time")
    line = (net.n1 - 1) * round(ratio)
    need(line <= LIMITS["delay_line"], f"network: n1 = {net.n1} samples spaced "
         f"{net.sample_spacing} s hold {line} samples, above the limit {LIMITS['delay_line']}")
    ad = spec.adaptation
    need(ad.gamma_v >= 0 and ad.gamma_w >= 0 and ad.k >= 0, "adaptation gains must be >= 0")
    need(ad.v_norm_bound > 0 and ad.w_norm_bound > 0, "adaptation norm bounds must be > 0")
    need(spec.actuator.magnitude_limit > 0 and spec.actuator.rate_limit > 0,
         "actuator limits must be > 0")
    need(abs(spec.actuator.safe_command) <= spec.actuator.magnitude_limit,
         f"actuator.safe_command = {spec.actuator.safe_command} is outside the magnitude "
         f"limit +-{spec.actuator.magnitude_limit}")
    need(1 <= spec.inversion.newton_iterations <= LIMITS["newton_iterations"],
         f"inversion.newton_iterations must be 1..{LIMITS['newton_iterations']}")
    need(spec.inversion.tolerance > 0, "inversion.tolerance must be > 0")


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
