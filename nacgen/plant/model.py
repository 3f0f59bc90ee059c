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

    @property
    def in_degrees(self) -> bool:
        """Computed in radians (rad/s) and shown in degrees (deg/s), as :meth:`degrees` makes."""
        return self.unit in ("deg", "deg/s") and self.scale == 180.0 / math.pi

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
    parameters : casadi.SX, optional
        Symbols of the true plant's physical parameters (p x 1) that ``xdot``,
        ``y`` and ``ybar`` may depend on: the entries a Monte Carlo campaign
        varies (``[uncertainty]`` of the design file). They are runtime inputs of
        the generated plant C. Distinct from the designer's estimates
        (:class:`ApproximateModel` ``parameters``, e.g. ``M_q_hat``).
    parameter_names : tuple of str
        One name per parameter (``M_q``, ``tau``).
    parameter_nominal : tuple of float
        Their nominal (true) values, used when a run does not vary them.

    A linear plant can be given as a ``control.StateSpace``:
    :meth:`from_state_space`.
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
    parameters: ca.SX | None = None
    parameter_names: tuple[str, ...] = ()
    parameter_nominal: tuple[float, ...] = ()

    def __post_init__(self):
        n_p = 0 if self.parameters is None else int(self.parameters.numel())
        if not (n_p == len(self.parameter_names) == len(self.parameter_nominal)):
            raise DesignCheckError(f"plant {self.name!r}: {n_p} parameters, "
                                   f"{len(self.parameter_names)} names and "
                                   f"{len(self.parameter_nominal)} nominal values")
        if len(set(self.parameter_names)) != n_p:
            raise DesignCheckError(f"plant {self.name!r}: parameter names repeat")
        if not all(math.isfinite(v) for v in self.parameter_nominal):
            raise DesignCheckError(f"plant {self.name!r}: a nominal parameter is not finite")

    @classmethod
    def from_state_space(cls, name: str, system, input_delay: float = 0.0,
                         output: Signal | None = None, input: Signal | None = None,
                         state_names: tuple[str, ...] | None = None) -> Plant:
        """A linear plant ``x' = A x + B u``, ``[y; ybar] = C x`` from a ``control.StateSpace``.

        The first output is the controlled output y, the others are ybar; D must be
        zero (relative degree >= 1) and the system continuous and single-input.

        Raises
        ------
        DesignCheckError
            A discrete system, several inputs, or a direct feedthrough.
        """
        if getattr(system, "dt", 0) not in (0, None):
            raise DesignCheckError(f"plant {name!r}: the state space is discrete (dt = "
                                   f"{system.dt}); give the continuous one")
        a, b, c, d = (np.asarray(m, dtype=float) for m in (system.A, system.B, system.C,
                                                            system.D))
        if b.shape[1] != 1:
            raise DesignCheckError(f"plant {name!r}: {b.shape[1]} inputs; nacgen's plants "
                                   "are single-input")
        if np.any(d != 0):
            raise DesignCheckError(f"plant {name!r}: D is not zero (relative degree 0)")
        x, u = ca.SX.sym("x", a.shape[0]), ca.SX.sym("u")
        xdot = ca.mtimes(ca.DM(a), x) + ca.DM(b) * u
        outputs = ca.mtimes(ca.DM(c), x)
        names = state_names or tuple(f"x{i}" for i in range(a.shape[0]))
        return cls(name, x, u, xdot, outputs[0], outputs[1:], names, input_delay,
                   output=output, input=input)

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

    @property
    def p(self) -> ca.SX:
        """The parameter symbols (p x 1; 0 x 1 when the plant declares none)."""
        return ca.SX(0, 1) if self.parameters is None else self.parameters

    @property
    def n_parameters(self) -> int:
        """Number of physical parameters."""
        return int(self.p.numel())

    @property
    def nominal_parameters(self) -> np.ndarray:
        """The parameters' nominal values."""
        return np.array(self.parameter_nominal, dtype=float)

    def dynamics_function(self) -> ca.Function:
        """``f(x, u, p) -> xdot`` as a CasADi Function."""
        return ca.Function("f", [self.x, self.u, self.p], [self.xdot], ["x", "u", "p"],
                           ["xdot"])

    def output_function(self) -> ca.Function:
        """``(x, p) -> (y, ybar)`` as a CasADi Function."""
        return ca.Function("g", [self.x, self.p], [self.y, self.ybar], ["x", "p"],
                           ["y", "ybar"])

    def outputs_at(self, x, p=None) -> tuple[float, np.ndarray]:
        """``(y, ybar)`` at state x (nominal parameters by default), as floats."""
        p = self.nominal_parameters if p is None else p
        y, ybar = self.output_function()(x, p)
        return float(y), np.array(ybar, dtype=float).ravel()

    def nominal(self) -> tuple[ca.SX, ca.SX, ca.SX]:
        """``(xdot, y, ybar)`` with the parameters at their nominal values."""
        values = ca.DM(self.nominal_parameters)
        return tuple(ca.substitute(e, self.p, values) for e in (self.xdot, self.y, self.ybar))

    def lie_derivatives(self, order: int) -> list[ca.SX]:
        """``[y, y', ..., y^(order)]`` along f at the nominal parameters (2), (5)."""
        xdot, y, _ = self.nominal()
        derivs = [y]
        for _ in range(order):
            derivs.append(ca.jtimes(derivs[-1], self.x, xdot))
        return derivs

    def linearization(self, x0: np.ndarray | None = None, u0: float = 0.0):
        """Jacobians ``(A, B, C)`` of f and g at (x0, u0) and the nominal parameters."""
        x0 = np.zeros(self.n) if x0 is None else np.asarray(x0, dtype=float)
        xdot, y, _ = self.nominal()
        jac = ca.Function(
            "lin",
            [self.x, self.u],
            [ca.jacobian(xdot, self.x), ca.jacobian(xdot, self.u), ca.jacobian(y, self.x)],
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
