"""The controller step written directly in numpy: the benchmark's like-for-like baseline.

Not library code: a benchmark baseline (``nacgen bench`` loads it from a checkout's
``benchmarks/`` folder). ``ReferenceStep(prepared).step(state, y, ybar, y_c, params) ->
(state_next, delta_c, diag)`` is the tests' per-step oracle (``tests/oracle.py``: equations
(11)-(35), guard and status, in numpy, from the documented equations) driven by a
hand-written numpy model of the plant's derivatives, so that ``step`` makes no CasADi
call: the way a user would write the controller with numpy and no code generation.

What it supports
----------------
The approximate model must be affine in u (the oracle inverts it exactly, (34)), and
there must be a hand-written numpy counterpart of its derivatives: a function
``(y, ybar, estimates) -> (base, gain)`` with ``[y', ..., y^(r)] = base + [0, ..., 0,
gain] u``. :data:`NUMPY_MODELS` holds one for the R-50 model (33),
``r50_pitch_plant.py:model``; another can be passed as ``derivatives=``. At construction
the numpy model is compared with the design's CasADi model at random points, so a wrong
or missing one raises :class:`~nacgen.errors.DesignCheckError` instead of benchmarking
something else.
"""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Callable
from pathlib import Path

import casadi as ca
import numpy as np

from nacgen.controller import inversion
from nacgen.errors import DesignCheckError

#: The R-50 actuator time constant tau, s (design/r50_pitch_plant.py; the check against
#: the design's CasADi model at construction catches a mismatch).
R50_TAU = 0.04

#: ``(y, ybar, theta) -> (base, gain)``: the model's derivatives at u = 0 and du-gain of y^(r).
Derivatives = Callable[[float, np.ndarray, np.ndarray], tuple[np.ndarray, float]]

#: The oracle's module name once loaded (from tests/oracle.py of this checkout).
ORACLE_MODULE = "nacgen_bench_oracle"


def _oracle():
    """``tests/oracle.py`` of this checkout (loaded by path: ``tests`` need not be importable)."""
    if ORACLE_MODULE not in sys.modules:
        path = Path(__file__).resolve().parents[1] / "tests" / "oracle.py"
        spec = importlib.util.spec_from_file_location(ORACLE_MODULE, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[ORACLE_MODULE] = module
        spec.loader.exec_module(module)
    return sys.modules[ORACLE_MODULE]


def r50_pitch_derivatives(y: float, ybar: np.ndarray, theta: np.ndarray
                          ) -> tuple[np.ndarray, float]:
    """The R-50 model (33) in numpy: ``[q, M_q q, M_q^2 q] + [0, 0, M_delta / tau] u``."""
    q = ybar[0]
    m_q, m_d = theta[0], theta[1]
    return np.array([q, m_q * q, m_q * m_q * q]), m_d / R50_TAU


#: Hand-written numpy models, by the design file's ``model`` reference.
NUMPY_MODELS: dict[str, Derivatives] = {"r50_pitch_plant.py:model": r50_pitch_derivatives}

#: Largest relative difference accepted between the numpy and the CasADi model.
MODEL_TOLERANCE = 1e-12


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
        The numpy model ``(y, ybar, theta) -> (base, gain)``; default from
        :data:`NUMPY_MODELS` by ``prepared.spec.model``.

    Raises
    ------
    DesignCheckError
        The model is not affine in u, no numpy model is known for it, the numpy model
        differs from the CasADi model, or the oracle cannot compute the design.
    """

    name = "numpy"

    def __init__(self, prepared, derivatives: Derivatives | None = None):
        spec, model = prepared.spec, prepared.model
        if not inversion.is_affine(model):
            raise DesignCheckError("numpy reference: the approximate model is not affine in u; "
                                   "only the exact inversion (34) is implemented")
        if derivatives is None:
            if spec.model not in NUMPY_MODELS:
                raise DesignCheckError(f"numpy reference: no numpy model for {spec.model!r} "
                                       f"(known: {', '.join(NUMPY_MODELS)}); pass derivatives=")
            derivatives = NUMPY_MODELS[spec.model]
        check_model(model, derivatives)
        oracle = _oracle()
        try:
            self._step = oracle.OracleStep(prepared, NumpyModel(derivatives))
        except oracle.OracleError as exc:
            raise DesignCheckError(f"numpy reference: {exc}") from None

    def step(self, state, y, ybar, y_c, params):
        """One controller sample; same inputs and outputs as the CasADi step."""
        return self._step.step(state, y, ybar, y_c, params)
