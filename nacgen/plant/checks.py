"""Checks of a plant and its approximate model before anything is generated.

* :func:`check_finite` - every expression of the plant and the model is finite
  somewhere: a ``math.sin`` (or any ``math`` function) applied to a CasADi symbol
  silently gives a NaN constant, which would be generated into the C.
* :func:`input_map` - for a model that is not affine in u, the slope of
  ``g_r_hat`` in u over the declared input range (``+-magnitude_limit``) at rest:
  the approximate inversion (34) needs a model monotonic in u, with a slope that
  neither vanishes nor changes sign; and the range of pseudo-control the input can
  deliver (:class:`InputMap`), which the CLI reports when it is bounded.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from nacgen.errors import DesignCheckError
from nacgen.plant.model import ApproximateModel, Plant

#: Points of the input range at which the model's slope is checked.
GRID = 201
#: A slope changing by more than this factor over the range is reported as ill-conditioned.
SLOPE_RATIO = 1e3


def _all_nan(fn: ca.Function, points: list[list]) -> list[int]:
    """Indices of the outputs of ``fn`` that are NaN or inf at every point."""
    bad = None
    for point in points:
        out = fn.call(point)
        flags = np.concatenate([~np.isfinite(np.asarray(o, dtype=float).ravel()) for o in out])
        bad = flags if bad is None else bad & flags
    return [] if bad is None else [int(i) for i in np.flatnonzero(bad)]


def check_finite(plant: Plant, model: ApproximateModel, seed: int = 0) -> None:
    """Refuse a plant or model expression that is NaN or inf at every point tried.

    Raises
    ------
    DesignCheckError
        Naming the expression (``xdot[1]``, ``y``, the model's ``y''``).
    """
    rng = np.random.default_rng(seed)
    n_y = int(model.ybar.numel())
    f = ca.Function("plant_exprs", [plant.x, plant.u, plant.p],
                    [ca.vertcat(plant.xdot, plant.y, plant.ybar)])
    points = [[rng.uniform(-0.3, 0.3, plant.n), rng.uniform(-0.3, 0.3),
               plant.nominal_parameters] for _ in range(6)]
    names = [f"xdot[{i}]" for i in range(plant.n)] + ["y"] + \
            [f"ybar[{i}]" for i in range(plant.n_ybar)]
    for i in _all_nan(f, points):
        raise DesignCheckError(f"plant {plant.name!r}: {names[i]} is NaN or inf wherever it "
                               "was evaluated: a math.* function applied to a CasADi symbol "
                               "gives a NaN constant; use casadi's (ca.sin, ca.sqrt, ...)")
    g = ca.Function("model_exprs", [model.y, model.ybar, model.u, model.parameters],
                    [model.derivatives])
    nominal = np.array(model.parameter_nominal, dtype=float)
    points = [[rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3, n_y), rng.uniform(-0.3, 0.3),
               nominal] for _ in range(6)]
    for i in _all_nan(g, points):
        raise DesignCheckError(f"approximate model: y^({i + 1}) is NaN or inf wherever it was "
                               "evaluated: a math.* function applied to a CasADi symbol gives a "
                               "NaN constant; use casadi's (ca.sin, ca.sqrt, ...)")


@dataclass(frozen=True)
class InputMap:
    """The model's pseudo-control over the input range, at rest (y = 0, ybar = 0).

    Attributes
    ----------
    u_range : tuple of float
        The input range checked: ``(-magnitude_limit, +magnitude_limit)``.
    v_range : tuple of float
        The pseudo-control it can deliver, ``(min, max)`` of ``g_r_hat``.
    slope_range : tuple of float
        The smallest and largest ``|d g_r_hat / du|`` over the range.
    """

    u_range: tuple[float, float]
    v_range: tuple[float, float]
    slope_range: tuple[float, float]

    @property
    def ill_conditioned(self) -> bool:
        """The slope varies by more than :data:`SLOPE_RATIO` over the range."""
        low, high = self.slope_range
        return low * SLOPE_RATIO < high


def _intervals(u: np.ndarray, mask: np.ndarray) -> str:
    """``[a, b]`` of the points where ``mask`` holds (the first and last of them)."""
    where = u[mask]
    return f"[{where.min():.3g}, {where.max():.3g}]"


def input_map(g_hat: ca.Function, n_ybar: int, estimates: np.ndarray, limit: float
              ) -> InputMap:
    """The slope and range of ``g_r_hat(0, 0, u)`` over ``u in [-limit, limit]``.

    Raises
    ------
    DesignCheckError
        The slope is not finite, vanishes, or changes sign somewhere in the range:
        the inversion (34) would fall back there at every step.
    """
    u_sym = ca.SX.sym("u")
    value = g_hat(0.0, ca.DM.zeros(n_ybar), u_sym, estimates)
    fn = ca.Function("g_u", [u_sym], [value, ca.jacobian(value, u_sym)])
    u = np.linspace(-limit, limit, GRID)
    v, slope = (np.array(o, dtype=float).ravel() for o in fn.map(GRID)(u[None, :]))
    where = f"over the input range [{-limit:g}, {limit:g}] at rest"
    if not np.all(np.isfinite(slope)):
        raise DesignCheckError(f"approximate model: d y^(r)/du is not finite {where} (at u "
                               f"in {_intervals(u, ~np.isfinite(slope))}): the model is not "
                               "differentiable in u there; the inversion needs a smooth model")
    if np.any(slope == 0) or (np.any(slope > 0) and np.any(slope < 0)):
        negative, positive = slope < 0, slope > 0
        parts = [f"{name} on {_intervals(u, m)}" for name, m in
                 (("negative", negative), ("zero", slope == 0), ("positive", positive))
                 if m.any()]
        raise DesignCheckError(f"approximate model: d y^(r)/du changes sign or vanishes {where} "
                               f"({', '.join(parts)}): the inversion (34) needs a model "
                               "monotonic in u; Newton would fall back there at every step")
    magnitude = np.abs(slope)
    return InputMap((-limit, limit), (float(v.min()), float(v.max())),
                    (float(magnitude.min()), float(magnitude.max())))
