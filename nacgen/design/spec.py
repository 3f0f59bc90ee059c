"""Design specifications: the dataclasses behind a design file (TOML).

A design file holds every parameter of one controller design. Its tables map
one-to-one onto the dataclasses below; unknown keys, missing keys and wrong
types are :class:`~nacgen.errors.DesignFileError` with a one-line message.
Poles are written as a real number, or ``[re, im]`` for the pair re +- j im.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import typing
from dataclasses import dataclass
from pathlib import Path

from nacgen.errors import DesignFileError

Poles = tuple[complex, ...]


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

    magnitude_limit: float  # |delta_c| bound, rad
    rate_limit: float  # |d delta_c / dt| bound, rad/s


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

    @property
    def delay_samples(self) -> int:
        """Spacing d of the delay lines, in controller samples."""
        return int(round(self.network.sample_spacing / self.sample_time))


def _type_name(tp) -> str:
    return getattr(tp, "__name__", str(tp))


def _convert(value, tp, where: str):
    """Check and convert one TOML value to the annotated type ``tp``."""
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
        raise DesignFileError(f"{where}: unknown key(s) {', '.join(unknown)}")
    missing = [n for n in names if n not in table]
    if missing:
        raise DesignFileError(f"{where}: missing key(s) {', '.join(missing)}")
    kwargs = {n: _convert(table[n], hints[n], f"{where}.{n}" if where else n) for n in names}
    return cls(**kwargs)


def _validate(spec: DesignSpec) -> None:
    """Checks that need only the file (the plant-dependent ones are in the linear design)."""
    r = spec.relative_degree

    def need(cond: bool, msg: str) -> None:
        if not cond:
            raise DesignFileError(msg)

    need(r >= 1, f"relative_degree must be >= 1, got {r}")
    need(spec.sample_time > 0, f"sample_time must be > 0, got {spec.sample_time}")
    need(spec.plant_substeps >= 1, "plant_substeps must be >= 1")
    need(spec.name.isidentifier(), f"name must be a C identifier, got {spec.name!r}")
    need(spec.target.b0 > 0, "target.b0 must be > 0")
    need(len(spec.target.a) == r, f"target.a must have r={r} entries a_0..a_{r-1}")
    need(len(spec.reference_model.poles) == r, f"reference_model.poles: need {r} poles")
    need(len(spec.compensator.feedback_poles) == r, f"compensator.feedback_poles: need {r} poles")
    need(len(spec.compensator.observer_poles) == r - 1,
         f"compensator.observer_poles: need {r - 1} poles")
    need(len(spec.observer.poles) == 2 * r - 1, f"observer.poles: need {2 * r - 1} poles")
    need(len(spec.lyapunov.q_diag) == 2 * r - 1, f"lyapunov.q_diag: need {2 * r - 1} entries")
    need(all(q > 0 for q in spec.lyapunov.q_diag), "lyapunov.q_diag: entries must be > 0 (Q > 0)")
    net = spec.network
    need(net.n1 >= r, f"network.n1 must be >= relative_degree={r}")
    need(net.n2 >= 1, "network.n2 must be >= 1")
    need(net.activation_potential > 0, "network.activation_potential must be > 0")
    need(net.y_scale > 0 and net.v_scale > 0, "network.y_scale and v_scale must be > 0")
    need(net.init_scale >= 0, "network.init_scale must be >= 0")
    ratio = net.sample_spacing / spec.sample_time
    need(net.sample_spacing > 0 and abs(ratio - round(ratio)) < 1e-9,
         "network.sample_spacing must be a positive multiple of sample_time")
    ad = spec.adaptation
    need(ad.gamma_v >= 0 and ad.gamma_w >= 0 and ad.k >= 0, "adaptation gains must be >= 0")
    need(ad.v_norm_bound > 0 and ad.w_norm_bound > 0, "adaptation norm bounds must be > 0")
    need(spec.actuator.magnitude_limit > 0 and spec.actuator.rate_limit > 0,
         "actuator limits must be > 0")
    need(1 <= spec.inversion.newton_iterations <= 50, "inversion.newton_iterations: 1 to 50")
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
