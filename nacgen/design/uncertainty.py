"""The ``[uncertainty]`` section of a design file: what a Monte Carlo campaign samples.

::

    [uncertainty]
    scenario = "nominal"                          # the base run (command, settings)
    duration = 20.0                               # optional: each run's length, s
    input_delay = { uniform = [0.02, 0.06] }      # s
    noise_y = { uniform = [0.0, 0.0017] }         # std on y, model units

    [uncertainty.plant]                           # the TRUE plant's parameters
    M_q = { uniform = [0.7, 1.3], factor = true } # factor on the nominal value
    tau = { uniform = [0.03, 0.05] }              # a value

    [uncertainty.params]                          # the controller's estimates
    M_q_hat = { normal = [1.0, 0.2], within = [0.5, 1.5], bounds = "truncate", factor = true }

    [uncertainty.command]                         # optional: a random command per run
    level = [-10.0, 10.0]                         # unit shown of the output
    hold = [1.0, 4.0]                             # s
    ramp = [0.2, 1.5]                             # s, for the changes that are ramps
    ramp_probability = 0.3

A distribution is one of ``uniform = [low, high]``, ``normal = [mean, std]`` or
``lognormal = [median, sigma]`` (sigma of the logarithm). A normal or log-normal
may be bounded by ``within = [low, high]``: ``bounds = "truncate"`` (the default)
draws from the distribution conditioned on the interval, ``bounds = "clip"``
draws unbounded and clips to it. Every quantity uses one uniform number of the
run's stream, so the draws of one quantity never shift another's. The order of
the quantities in the file is the order of the draws.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from nacgen.design import run_quantities
from nacgen.errors import DesignFileError, closest, refuse_unknown_keys

#: The distributions and the names of their two parameters.
KINDS = {"uniform": ("low", "high"), "normal": ("mean", "std"), "lognormal": ("median", "sigma")}
BOUNDS = ("truncate", "clip")


#: The run quantities a campaign may sample (the other keys of ``[uncertainty]``), by name
#: (:mod:`nacgen.design.run_quantities`).
RUN_QUANTITIES = {q.name: q for q in run_quantities.varying("uncertainty")}
#: Groups of named quantities: the true plant's parameters and the step's runtime parameters.
GROUPS = ("plant", "params")


def _number(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value):
        raise DesignFileError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def _pair(value, where: str) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise DesignFileError(f"{where}: expected [a, b], got {value!r}")
    return _number(value[0], f"{where}[0]"), _number(value[1], f"{where}[1]")


@dataclass(frozen=True)
class Distribution:
    """One sampled quantity's distribution.

    Attributes
    ----------
    kind : {"uniform", "normal", "lognormal"}
    a, b : float
        ``low, high`` (uniform), ``mean, std`` (normal) or ``median, sigma``
        (log-normal, sigma of the natural logarithm).
    within : tuple of float or None
        Bounds of a normal or log-normal.
    bounds : {"truncate", "clip"}
        How ``within`` applies: the distribution conditioned on it, or clipped to it.
    """

    kind: str
    a: float
    b: float
    within: tuple[float, float] | None = None
    bounds: str = "truncate"

    @property
    def support(self) -> tuple[float, float]:
        """The smallest and largest value a draw can take."""
        if self.kind == "uniform":
            return self.a, self.b
        if self.within is not None:
            return self.within
        return (0.0 if self.kind == "lognormal" else -math.inf), math.inf

    def _to_standard(self, x: float) -> float:
        """The standard-normal value of ``x`` (normal and log-normal)."""
        if self.kind == "lognormal":
            return (math.log(x) - math.log(self.a)) / self.b if x > 0 else -math.inf
        return (x - self.a) / self.b

    def _from_standard(self, z: float) -> float:
        if self.kind == "lognormal":
            return self.a * math.exp(self.b * z)
        return self.a + self.b * z

    def mass(self) -> float:
        """The probability of ``within`` under the unbounded distribution (1 without it)."""
        if self.within is None or self.kind == "uniform":
            return 1.0
        lo, hi = (self._to_standard(w) for w in self.within)
        return 0.5 * (math.erfc(-hi / math.sqrt(2.0)) - math.erfc(-lo / math.sqrt(2.0)))

    def draw(self, rng: np.random.Generator) -> float:
        """One value, from exactly one uniform number of ``rng``."""
        from scipy import special  # here: seconds of start-up for a design file's load

        u = float(rng.random()) + 2.0 ** -54  # in (0, 1): finite quantiles
        if self.kind == "uniform":
            return self.a + (self.b - self.a) * (u - 2.0 ** -54)
        if self.within is None or self.bounds == "clip":
            x = self._from_standard(float(special.ndtri(u)))
            return x if self.within is None else min(max(x, self.within[0]), self.within[1])
        lo, hi = (self._to_standard(w) for w in self.within)
        if lo > 0:  # the upper tail: work with the survival function, which keeps its digits
            p_lo, p_hi = special.ndtr(-lo), special.ndtr(-hi)
            z = -float(special.ndtri(p_lo - u * (p_lo - p_hi)))
        else:
            p_lo, p_hi = special.ndtr(lo), special.ndtr(hi)
            z = float(special.ndtri(p_lo + u * (p_hi - p_lo)))
        return min(max(self._from_standard(z), self.within[0]), self.within[1])

    def describe(self) -> str:
        """A short text: ``uniform [0.7, 1.3]``, ``normal(1, 0.2) truncated to [0.5, 1.5]``."""
        if self.kind == "uniform":
            return f"uniform [{self.a:g}, {self.b:g}]"
        text = f"{self.kind}({self.a:g}, {self.b:g})"
        if self.within is not None:
            verb = "truncated" if self.bounds == "truncate" else "clipped"
            text += f" {verb} to [{self.within[0]:g}, {self.within[1]:g}]"
        return text

    @classmethod
    def from_table(cls, table, where: str, allow_factor: bool) -> tuple[Distribution, bool]:
        """``(distribution, factor)`` of an inline table such as ``{ uniform = [a, b] }``.

        Raises
        ------
        DesignFileError
            An unknown key or kind, bounds that are not increasing or hold no
            probability, a non-positive spread.
        """
        if not isinstance(table, dict):
            raise DesignFileError(f"{where}: expected a distribution such as "
                                  f"{{ uniform = [low, high] }}, got {table!r}")
        refuse_unknown_keys(table, [*KINDS, "within", "bounds",
                                    *(["factor"] if allow_factor else [])], where)
        kinds = [k for k in KINDS if k in table]
        if len(kinds) != 1:
            raise DesignFileError(f"{where}: give exactly one of {', '.join(KINDS)} (got "
                                  f"{', '.join(kinds) or 'none'})")
        kind = kinds[0]
        a, b = _pair(table[kind], f"{where}.{kind}")
        names = KINDS[kind]
        if kind == "uniform" and not a < b:
            raise DesignFileError(f"{where}: uniform needs low < high, got [{a:g}, {b:g}]")
        if kind != "uniform" and not b > 0:
            raise DesignFileError(f"{where}: {kind} needs {names[1]} > 0, got {b:g}")
        if kind == "lognormal" and not a > 0:
            raise DesignFileError(f"{where}: lognormal needs median > 0, got {a:g}")
        within, bounds = None, table.get("bounds", "truncate")
        if kind == "uniform" and ("within" in table or "bounds" in table):
            raise DesignFileError(f"{where}: a uniform is bounded already; within and bounds "
                                  "are for normal and lognormal")
        if bounds not in BOUNDS:
            raise DesignFileError(f"{where}.bounds: expected 'truncate' or 'clip', got "
                                  f"{bounds!r}")
        if "within" in table:
            within = _pair(table["within"], f"{where}.within")
            if not within[0] < within[1]:
                raise DesignFileError(f"{where}.within: needs low < high, got "
                                      f"[{within[0]:g}, {within[1]:g}]")
            if kind == "lognormal" and within[0] < 0:
                raise DesignFileError(f"{where}.within: a lognormal is positive, got "
                                      f"[{within[0]:g}, {within[1]:g}]")
        elif "bounds" in table:
            raise DesignFileError(f"{where}: bounds without within = [low, high]")
        factor = table.get("factor", False)
        if not isinstance(factor, bool):
            raise DesignFileError(f"{where}.factor: expected true or false, got {factor!r}")
        dist = cls(kind, a, b, within, bounds)
        if dist.mass() < 1e-12:
            raise DesignFileError(f"{where}.within: [{within[0]:g}, {within[1]:g}] holds no "
                                  f"probability of {kind}({a:g}, {b:g})")
        return dist, factor


@dataclass(frozen=True)
class Quantity:
    """One sampled quantity.

    Attributes
    ----------
    group : {"plant", "params", "run"}
        A true plant parameter, a runtime parameter of the step, or a run quantity
        (:data:`RUN_QUANTITIES`).
    name : str
    distribution : Distribution
    factor : bool
        The value is a factor on the nominal (plant) or default (params) value.
    """

    group: str
    name: str
    distribution: Distribution
    factor: bool = False

    @property
    def column(self) -> str:
        """Its column in ``runs.csv``: ``plant.M_q``, ``params.M_q_hat``, ``input_delay``."""
        return self.name if self.group == "run" else f"{self.group}.{self.name}"

    def describe(self) -> str:
        """``plant.M_q: uniform [0.7, 1.3] (factor)``."""
        return f"{self.column}: {self.distribution.describe()}" \
               f"{' (factor)' if self.factor else ''}"


@dataclass(frozen=True)
class RandomCommandSpec:
    """A random piecewise command per run: steps and ramps between held levels.

    From ``start`` on, each change goes to a level drawn uniformly in ``level``
    (the output's unit shown), as a ramp of a duration drawn in ``ramp`` with
    probability ``ramp_probability`` (else a step), then holds for a duration
    drawn in ``hold``, until the run ends. Before ``start`` the command is 0.
    """

    level: tuple[float, float]
    hold: tuple[float, float]
    ramp: tuple[float, float] = (0.0, 0.0)
    ramp_probability: float = 0.0
    start: float = 1.0

    @classmethod
    def from_table(cls, table, where: str) -> RandomCommandSpec:
        """The spec of ``[uncertainty.command]``, checked.

        Raises
        ------
        DesignFileError
            Unknown or missing keys, ranges that are not increasing, durations
            that are not positive, a probability outside [0, 1].
        """
        refuse_unknown_keys(table, [f.name for f in fields(cls)], where)
        missing = [k for k in ("level", "hold") if k not in table]
        if missing:
            raise DesignFileError(f"{where}: missing key(s) {', '.join(missing)}")
        kw = {k: _pair(table[k], f"{where}.{k}") for k in ("level", "hold", "ramp") if k in table}
        for k in ("ramp_probability", "start"):
            if k in table:
                kw[k] = _number(table[k], f"{where}.{k}")
        spec = cls(**kw)
        lo, hi = spec.level
        if not lo < hi:
            raise DesignFileError(f"{where}.level: needs low < high, got [{lo:g}, {hi:g}]")
        if not 0 < spec.hold[0] <= spec.hold[1]:
            raise DesignFileError(f"{where}.hold: needs 0 < low <= high, got "
                                  f"[{spec.hold[0]:g}, {spec.hold[1]:g}]")
        if not 0 <= spec.ramp[0] <= spec.ramp[1]:
            raise DesignFileError(f"{where}.ramp: needs 0 <= low <= high, got "
                                  f"[{spec.ramp[0]:g}, {spec.ramp[1]:g}]")
        if not 0 <= spec.ramp_probability <= 1:
            raise DesignFileError(f"{where}.ramp_probability: must be in [0, 1], got "
                                  f"{spec.ramp_probability:g}")
        if spec.start < 0:
            raise DesignFileError(f"{where}.start: must be >= 0, got {spec.start:g}")
        return spec

    def describe(self) -> str:
        """One line for summaries."""
        return (f"random profile from {self.start:g} s: levels in [{self.level[0]:g}, "
                f"{self.level[1]:g}], holds {self.hold[0]:g}-{self.hold[1]:g} s, ramps "
                f"{self.ramp[0]:g}-{self.ramp[1]:g} s with probability {self.ramp_probability:g}")


@dataclass(frozen=True)
class UncertaintySpec:
    """The ``[uncertainty]`` section: base scenario, run length, quantities, command.

    Attributes
    ----------
    scenario : str
        The scenario of the design's library each run starts from (its command,
        duration and settings); sampled quantities replace its values.
    duration : float or None
        Each run's length, s (None: the scenario's).
    quantities : tuple of Quantity
        In the order of the draws.
    command : RandomCommandSpec or None
        A random command instead of the scenario's.
    """

    scenario: str = "nominal"
    duration: float | None = None
    quantities: tuple[Quantity, ...] = ()
    command: RandomCommandSpec | None = None

    @property
    def columns(self) -> tuple[str, ...]:
        """The sampled columns of ``runs.csv``, in draw order."""
        return tuple(q.column for q in self.quantities)

    @classmethod
    def from_table(cls, table, where: str = "uncertainty") -> UncertaintySpec:
        """The section parsed and checked as far as the file alone allows.

        Names of plant and runtime parameters are checked against the design by
        :func:`nacgen.montecarlo.model.check_model`.

        Raises
        ------
        DesignFileError
            One line naming the key at fault.
        """
        if not isinstance(table, dict):
            raise DesignFileError(f"{where}: expected a table")
        known = ["scenario", "duration", *GROUPS, "command", *RUN_QUANTITIES]
        kw: dict = {}
        quantities = []
        for key, value in table.items():
            at = f"{where}.{key}"
            if key == "scenario":
                if not isinstance(value, str):
                    raise DesignFileError(f"{at}: expected a scenario name, got {value!r}")
                kw["scenario"] = value
            elif key == "duration":
                kw["duration"] = _number(value, at)
                if kw["duration"] <= 0:
                    raise DesignFileError(f"{at}: must be > 0, got {value!r}")
            elif key == "command":
                kw["command"] = RandomCommandSpec.from_table(value, at)
            elif key in GROUPS:
                if not isinstance(value, dict):
                    raise DesignFileError(f"{at}: expected a table of name = distribution")
                for name, dist in value.items():
                    d, factor = Distribution.from_table(dist, f"{at}.{name}", True)
                    quantities.append(Quantity(key, name, d, factor))
            elif key in RUN_QUANTITIES:
                d, _ = Distribution.from_table(value, at, False)
                quantities.append(Quantity("run", key, d))
                check_domain(key, d, at)
            else:
                raise DesignFileError(f"{where}: unknown quantity or key {key!r}"
                                      f"{closest(key, known)}; known: {', '.join(known)}")
        return cls(quantities=tuple(quantities), **kw)


def check_domain(name: str, dist: Distribution, where: str) -> None:
    """Refuse a distribution of a run quantity that reaches outside the quantity's domain."""
    q = RUN_QUANTITIES[name]
    lo = dist.support[0]
    if dist.kind == "lognormal" and dist.within is None and q.low <= 0:
        return  # positive, never 0
    if lo < q.low or (q.strict and lo <= q.low):
        sign = ">" if q.strict else ">="
        hint = " (give within = [low, high])" if dist.within is None \
            and dist.kind != "uniform" else ""
        raise DesignFileError(f"{where}: {dist.describe()} reaches {lo:g}, but {name} must be "
                              f"{sign} {q.low:g}{hint}")
