"""A SISO plant of known relative degree, given as CasADi expressions.

The plant is the paper's (1): ``xdot = f(x, u)``, controlled output
``y = g(x)``, further measured outputs ``ybar`` (10), an input delay and the
actuator limits. Beside it stands the designer's *approximate model* of the
output derivatives, from which the approximate inversion (3)/(34) and the
hedge (35) are formed for any linear target G_d (12).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import casadi as ca
import numpy as np

from nacgen.errors import DesignCheckError, NacgenDeprecationWarning


@dataclass(frozen=True)
class Signal:
    """A signal's name and the unit it is shown in.

    The plant computes in its own (model) units; tables, figures and commands
    use the unit shown: ``shown = scale * model value``.

    Attributes
    ----------
    name : str
        The signal's name in tables and figures (``angle``, ``p``, ``u``).
    unit : str
        The unit shown (``deg``, ``deg/s``, ``rad``, ``""`` for none).
    scale : float
        Factor from the model's unit to the unit shown (``180 / pi`` for a
        model in radians shown in degrees; 1 when they are the same).
    """

    name: str
    unit: str = ""
    scale: float = 1.0

    def __post_init__(self):
        if not (math.isfinite(self.scale) and self.scale > 0):
            raise DesignCheckError(f"signal {self.name!r}: scale must be finite and > 0, "
                                   f"got {self.scale!r}")

    @classmethod
    def degrees(cls, name: str, per_second: bool = False) -> Signal:
        """A signal computed in radians (or rad/s) and shown in degrees (or deg/s)."""
        return cls(name, "deg/s" if per_second else "deg", 180.0 / math.pi)

    def shown(self, value):
        """``value`` (model units) in the unit shown."""
        return value * self.scale

    def model(self, value):
        """``value`` (unit shown) in model units."""
        return value * (1.0 / self.scale)

    @property
    def label(self) -> str:
        """``"name, unit"`` (or the bare name without a unit), for axes and tables."""
        return f"{self.name}, {self.unit}" if self.unit else self.name


#: The convention of nacgen 0.1 for a plant that declares no signals: the output
#: computed in radians and shown in degrees, the input shown as it is computed.
LEGACY_OUTPUT = Signal("y", "deg", 180.0 / math.pi)
LEGACY_INPUT = Signal("u")


@dataclass(frozen=True)
class Plant:
    """The true (simulated) plant (1), (9)-(10).

    Attributes
    ----------
    name : str
        Short identifier.
    x, u : casadi.SX
        State (n x 1) and input (1 x 1) symbols.
    xdot : casadi.SX
        ``f(x, u)``, n x 1.
    y : casadi.SX
        Controlled output ``g(x)``, 1 x 1.
    ybar : casadi.SX
        Further measured outputs (m x 1, m may be 0), as in (10).
    state_names : tuple of str
        One name per state, for records and plots.
    input_delay : float
        Transport delay T_D of the input, seconds (9).
    output : Signal, optional
        Name and unit shown of y: every table, figure and command uses it. When
        omitted, nacgen 0.1's convention applies (:data:`LEGACY_OUTPUT`: y in
        radians, shown in degrees) with a deprecation warning.
    input : Signal, optional
        Name and unit shown of u (default: ``u``, no unit).
    """

    name: str
    x: ca.SX
    u: ca.SX
    xdot: ca.SX
    y: ca.SX
    ybar: ca.SX
    state_names: tuple[str, ...]
    input_delay: float
    output: Signal | None = None
    input: Signal | None = None

    @property
    def output_signal(self) -> Signal:
        """:attr:`output`, or nacgen 0.1's convention (with a warning) when not declared."""
        if self.output is None:
            warnings.warn(f"plant {self.name!r} declares no output signal: assuming y in "
                          "radians shown in degrees, as nacgen 0.1 did; pass "
                          "output=Signal(name, unit, scale) to Plant", NacgenDeprecationWarning,
                          stacklevel=2)
            return LEGACY_OUTPUT
        return self.output

    @property
    def input_signal(self) -> Signal:
        """:attr:`input`, or ``Signal("u")``."""
        return self.input or LEGACY_INPUT

    @property
    def n(self) -> int:
        """Plant order n."""
        return int(self.x.numel())

    @property
    def n_ybar(self) -> int:
        """Number of measured outputs besides y."""
        return int(self.ybar.numel())

    def dynamics_function(self) -> ca.Function:
        """``f(x, u) -> xdot`` as a CasADi Function."""
        return ca.Function("f", [self.x, self.u], [self.xdot], ["x", "u"], ["xdot"])

    def output_function(self) -> ca.Function:
        """``(x) -> (y, ybar)`` as a CasADi Function."""
        return ca.Function("g", [self.x], [self.y, self.ybar], ["x"], ["y", "ybar"])

    def lie_derivatives(self, order: int) -> list[ca.SX]:
        """``[y, y', ..., y^(order)]`` along f, each as an SX expression (2), (5)."""
        derivs = [self.y]
        for _ in range(order):
            derivs.append(ca.jtimes(derivs[-1], self.x, self.xdot))
        return derivs

    def linearization(self, x0: np.ndarray | None = None, u0: float = 0.0):
        """Jacobians ``(A, B, C)`` of f and g at (x0, u0), as numpy arrays."""
        x0 = np.zeros(self.n) if x0 is None else np.asarray(x0, dtype=float)
        jac = ca.Function(
            "lin",
            [self.x, self.u],
            [ca.jacobian(self.xdot, self.x), ca.jacobian(self.xdot, self.u),
             ca.jacobian(self.y, self.x)],
        )
        a, b, c = jac(x0, u0)
        return np.array(a), np.array(b), np.array(c)


def relative_degree(plant: Plant, samples: int = 8, seed: int = 0) -> int:
    """Relative degree r of y with respect to u (2).

    The smallest r such that the r-th Lie derivative of g depends on u. A
    derivative counts as independent of u when it does not depend on u
    structurally, or when its partial derivative vanishes at ``samples``
    random points (for expressions CasADi cannot simplify).

    Raises
    ------
    DesignCheckError
        If no derivative up to order n depends on u.
    """
    rng = np.random.default_rng(seed)
    derivs = plant.lie_derivatives(plant.n)
    for order, h in enumerate(derivs):
        if not ca.depends_on(h, plant.u):
            continue
        dh_du = ca.Function("dh", [plant.x, plant.u], [ca.jacobian(h, plant.u)])
        points = rng.uniform(-0.5, 0.5, size=(samples, plant.n + 1))
        if any(abs(float(dh_du(p[:-1], p[-1]))) > 1e-12 for p in points):
            return order
    raise DesignCheckError(
        f"plant '{plant.name}': output does not depend on the input up to order n={plant.n}"
    )


@dataclass(frozen=True, init=False)
class ApproximateModel:
    """The designer's approximate model of the output derivatives, (3), (31)-(33).

    ``derivatives`` estimates ``[y', y'', ..., y^(r)]`` from the measured
    outputs, the input and the designer's uncertain parameter estimates
    ``parameters``. Only the last entry may depend on u. The pseudo-control map
    of (3) is then ``v = g_r_hat(y, ybar, u) = (y^(r) + a_{r-1} y^(r-1) + ... +
    a_0 y) / b0`` for the target G_d (12), see :mod:`nacgen.controller.inversion`.

    Attributes
    ----------
    y, ybar, u : casadi.SX
        Symbols of the controlled output, the other measured outputs and the input.
    parameters : casadi.SX
        Uncertain model parameters, runtime parameters of the controller step.
    parameter_names : tuple of str
        Their names (e.g. ``M_q_hat``): the names of the runtime parameters.
    parameter_nominal : tuple of float
        Their true values, the defaults of the runtime parameters.
    derivatives : casadi.SX
        r x 1 expression of ``[y', ..., y^(r)]``.

    The arguments may be given by position in this order; the keyword names of
    nacgen 0.1 are accepted with a deprecation warning (:mod:`nacgen.compat`).
    """

    y: ca.SX
    ybar: ca.SX
    u: ca.SX
    parameters: ca.SX
    parameter_names: tuple[str, ...]
    parameter_nominal: tuple[float, ...]
    derivatives: ca.SX

    def __init__(self, y, ybar, u, parameters=None, parameter_names=None,
                 parameter_nominal=None, derivatives=None, **old_names):
        from nacgen.compat import model_keywords

        values = model_keywords(dict(parameters=parameters, parameter_names=parameter_names,
                                     parameter_nominal=parameter_nominal,
                                     derivatives=derivatives), old_names)
        for name, value in (("y", y), ("ybar", ybar), ("u", u), *values.items()):
            object.__setattr__(self, name, value)

    @property
    def r(self) -> int:
        """Relative degree the model is written for."""
        return int(self.derivatives.numel())

    def check(self) -> None:
        """Only ``y^(r)`` may depend on u, and it must (relative degree r)."""
        for i in range(self.r - 1):
            if ca.depends_on(self.derivatives[i], self.u):
                raise DesignCheckError(
                    f"approximate model: derivative y^({i + 1}) depends on u, "
                    f"but the declared relative degree is {self.r}"
                )
        if not ca.depends_on(self.derivatives[self.r - 1], self.u):
            raise DesignCheckError(
                f"approximate model: y^({self.r}) does not depend on u"
            )
