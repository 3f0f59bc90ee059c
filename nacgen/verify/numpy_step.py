"""The controller step written directly in numpy: the benchmark's like-for-like baseline.

``ReferenceStep(prepared).step(state, y, ybar, y_c, params) -> (state_next, delta_c,
diag)`` is the per-step oracle (:mod:`nacgen.verify.oracle`: equations (11)-(35), guard
and status, in numpy, from the documented equations) driven by a hand-written numpy model
of the plant's derivatives, so that ``step`` makes no CasADi call: the way a user would
write the controller with numpy and no code generation. ``nacgen bench`` times it
(``numpy_step_us``).

What it supports
----------------
The approximate model must be affine in u (the oracle inverts it exactly, (34)), and
there must be a hand-written numpy counterpart of its derivatives: a function
``(y, ybar, estimates) -> (base, gain)`` with ``[y', ..., y^(r)] = base + [0, ..., 0,
gain] u``, named after the model's function with ``_numpy`` appended, in the model's own
module (:func:`numpy_twin`: ``model_numpy`` beside ``model`` in
the committed r = 3 design's plant module); another can be passed as ``derivatives=``. At
construction the numpy model is compared with the design's CasADi model at random points,
so a wrong or missing one raises :class:`~nacgen.errors.DesignCheckError` instead of
benchmarking something else.
"""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import numpy as np

from nacgen.controller import inversion
from nacgen.errors import DesignCheckError
from nacgen.verify import oracle

#: ``(y, ybar, estimates) -> (base, gain)``: a numpy model affine in u.
Derivatives = Callable[[float, np.ndarray, np.ndarray], tuple[np.ndarray, float]]

#: What a model function's numpy twin is called: its name with this appended.
TWIN_SUFFIX = "_numpy"

#: Largest relative difference accepted between the numpy and the CasADi model.
MODEL_TOLERANCE = 1e-12


def numpy_twin(prepared) -> Derivatives:
    """The numpy twin of the design's model: ``<function>_numpy`` in the model's module.

    Raises
    ------
    DesignCheckError
        The model's module defines no such function.
    """
    from nacgen import pipeline

    function = pipeline.resolve(prepared.spec.model, prepared.source.resolve().parent)
    name = getattr(function, "__name__", "model") + TWIN_SUFFIX
    twin = getattr(function, "__globals__", {}).get(name)  # the module the model is in
    if not callable(twin):
        raise DesignCheckError(f"numpy reference: the model {prepared.spec.model!r} has no "
                               f"numpy twin (define {name}(y, ybar, estimates) -> (base, "
                               "gain) in its module)")
    return twin


class NumpyModel:
    """A hand-written affine model as the oracle's model evaluator."""

    affine = True

    def __init__(self, derivatives: Derivatives):
        self._derivatives = derivatives

    def derivatives(self, y: float, ybar: np.ndarray, u: float, theta: np.ndarray
                    ) -> np.ndarray:
        """``[y', ..., y^(r)]`` at input u."""
        base, gain = self._derivatives(y, ybar, theta)
        out = np.array(base, dtype=float)
        out[-1] = out[-1] + gain * u
        return out

    def slope(self, y: float, ybar: np.ndarray, u: float, theta: np.ndarray) -> float:
        """``d y^(r) / d u``: the gain."""
        return float(self._derivatives(y, ybar, theta)[1])


def check_model(model, derivatives: Derivatives, samples: int = 16, seed: int = 0) -> None:
    """The numpy model against the design's CasADi one at random points.

    Raises
    ------
    DesignCheckError
        They differ beyond :data:`MODEL_TOLERANCE`.
    """
    fn = ca.Function("model", [model.y, model.ybar, model.u, model.parameters],
                     [model.derivatives])
    rng = np.random.default_rng(seed)
    theta0 = np.array(model.parameter_nominal, dtype=float)
    n_ybar = int(model.ybar.numel())
    for _ in range(samples):
        y, u = rng.uniform(-0.5, 0.5, 2)
        ybar = rng.uniform(-1.0, 1.0, n_ybar)
        theta = theta0 * rng.uniform(0.5, 1.5, theta0.size)
        expected = np.array(fn(y, ybar, u, theta)).ravel()
        got = NumpyModel(derivatives).derivatives(y, ybar, u, theta)
        if got.shape != expected.shape or not np.allclose(
                got, expected, rtol=MODEL_TOLERANCE, atol=1e-14):
            raise DesignCheckError("numpy reference: the numpy model differs from the "
                                   f"design's model ({got} vs {expected} at y={y:.3g}, "
                                   f"ybar={ybar}, u={u:.3g}, theta={theta})")


class ReferenceStep:
    """The controller step of a prepared design, in numpy (a backend: ``.name``, ``.step``).

    Parameters
    ----------
    prepared : nacgen.pipeline.PreparedDesign
        The design (spec, approximate model, linear design).
    derivatives : callable, optional
        The numpy model ``(y, ybar, theta) -> (base, gain)``; default
        :func:`numpy_twin`.

    Raises
    ------
    DesignCheckError
        The model is not affine in u, no numpy model is known for it, the numpy model
        differs from the CasADi model, or the oracle cannot compute the design.
    """

    name = "numpy"

    def __init__(self, prepared, derivatives: Derivatives | None = None):
        model = prepared.model
        if not inversion.is_affine(model):
            raise DesignCheckError("numpy reference: the approximate model is not affine in u; "
                                   "only the exact inversion (34) is implemented")
        if derivatives is None:
            derivatives = numpy_twin(prepared)
        check_model(model, derivatives)
        try:
            self._step = oracle.OracleStep(prepared, NumpyModel(derivatives))
        except oracle.OracleError as exc:
            raise DesignCheckError(f"numpy reference: {exc}") from None

    def step(self, state, y, ybar, y_c, params):
        """One controller sample; same inputs and outputs as the CasADi step."""
        return self._step.step(state, y, ybar, y_c, params)
