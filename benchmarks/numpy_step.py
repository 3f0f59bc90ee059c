"""The controller step written directly in numpy: the benchmark's like-for-like baseline.

Not library code: a benchmark baseline (``nacgen bench`` loads it from a checkout's
``benchmarks/`` folder) and a test oracle (``tests/``).

``ReferenceStep(prepared).step(state, y, ybar, y_c, params) -> (state_next, delta_c, diag)``
computes the same sample as :mod:`nacgen.controller.step` (equations (11)-(35)),
the way a user would write it with numpy and no code generation: the same
discrete matrices of :class:`~nacgen.design.linear.LinearDesign`, the same
V0/W0, state and parameter layouts, network and weight laws (27) with the norm
bounds, affine inversion (34), hedge (35), guard and status flags. ``step``
makes no CasADi call.

What it supports
----------------
The approximate model must be affine in u (inverted exactly by (34); the
Newton inversion of non-affine models is not implemented here), and there
must be a hand-written numpy counterpart of its derivatives: a function
``(y, ybar, estimates) -> (base, gain)`` with
``[y', ..., y^(r)] = base + [0, ..., 0, gain] u``. :data:`NUMPY_MODELS` holds
one for the R-50 model (33), ``r50_pitch_plant.py:model``; another can be
passed as ``derivatives=``. At construction the numpy model is compared with
the design's CasADi model at random points, so a wrong or missing one raises
:class:`~nacgen.errors.DesignCheckError` instead of benchmarking something else.
"""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import numpy as np

from nacgen.controller import inversion
from nacgen.controller.guard import (
    COMMAND_BOUND,
    INPUT_BOUND,
    INTEGRITY_SLACK,
    PARAM_BOUND,
    STATE_BOUND,
)
from nacgen.controller.status import Status
from nacgen.controller.step import DIAGNOSTICS, network_sizes
from nacgen.errors import DesignCheckError

#: The R-50 actuator time constant tau, s (design/r50_pitch_plant.py; the check against
#: the design's CasADi model at construction catches a mismatch).
R50_TAU = 0.04

#: ``(y, ybar, theta) -> (base, gain)``: the model's derivatives at u = 0 and du-gain of y^(r).
Derivatives = Callable[[float, np.ndarray, np.ndarray], tuple[np.ndarray, float]]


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


def _clamp(x: float, lo: float, hi: float) -> float:
    """``lo <= x <= hi`` by comparisons, so that NaN propagates (as in the step)."""
    return hi if x > hi else (lo if x < lo else x)


def _sequential_sum(x: np.ndarray) -> float:
    """``x[0] + x[1] + ...`` left to right, as the generated C sums (numpy sums pairwise)."""
    total = 0.0
    for value in np.ravel(x):
        total += value
    return total


def _norm_bound(x: np.ndarray, bound: float) -> np.ndarray:
    """``x`` scaled onto ``||x||_F <= bound`` when outside."""
    norm = np.sqrt(np.sum(x * x))
    return x * (bound / norm if norm > bound else 1.0)


class ReferenceStep:
    """The controller step of a prepared design, in numpy (a backend: ``.name``, ``.step``).

    Parameters
    ----------
    prepared : nacgen.pipeline.PreparedDesign
        The design (spec, approximate model, linear design and step layouts).
    derivatives : callable, optional
        The numpy model ``(y, ybar, theta) -> (base, gain)``; default from
        :data:`NUMPY_MODELS` by ``prepared.spec.model``.

    Raises
    ------
    DesignCheckError
        The model is not affine in u, no numpy model is known for it, or the
        numpy model differs from the CasADi model.
    """

    name = "numpy"

    def __init__(self, prepared, derivatives: Derivatives | None = None):
        spec, lin, model, step = prepared.spec, prepared.linear, prepared.model, prepared.step
        if not inversion.is_affine(model):
            raise DesignCheckError("numpy reference: the approximate model is not affine in u; "
                                   "only the exact inversion (34) is implemented")
        if derivatives is None:
            if spec.model not in NUMPY_MODELS:
                raise DesignCheckError(f"numpy reference: no numpy model for {spec.model!r} "
                                       f"(known: {', '.join(NUMPY_MODELS)}); pass derivatives=")
            derivatives = NUMPY_MODELS[spec.model]
        self.derivatives = derivatives
        self.state_layout, self.param_layout = step.state_layout, step.param_layout
        self._slices = step.state_layout.slices()
        p_slices = step.param_layout.slices()
        self._p = {name: s.start for name, s in p_slices.items()}
        self._theta = [p_slices[n].start for n in model.parameter_names]
        self._flags = [self._p[n] for n in ("nn_enabled", "hedging_enabled")]
        self._gains = [self._p[n] for n in ("gamma_v", "gamma_w", "k")]
        self._limits = [self._p[n] for n in ("magnitude_limit", "rate_limit", "v_norm_bound",
                                             "w_norm_bound")]
        self._order = step.state_layout.names
        self._n_ybar = int(model.ybar.numel())
        _, n_mu, _, _ = network_sizes(spec)
        self._n_mu, self._n2 = n_mu, spec.network.n2
        r, n1, m = spec.relative_degree, spec.network.n1, spec.delay_samples
        self._r = r
        self._v_idx = np.array([i * m for i in range(n1 - r)], dtype=int)
        self._y_idx = np.array([i * m - 1 for i in range(1, n1)], dtype=int)
        self._v_scale, self._y_scale = spec.network.v_scale, spec.network.y_scale
        self._a_sig = spec.network.activation_potential
        self._ts = spec.sample_time
        # Linear parts, as plain arrays.
        rm, comp = lin.reference_model, lin.compensator
        self._alpha = np.asarray(rm.alpha, dtype=float)
        self._a = np.asarray(lin.a, dtype=float)
        self._b0 = float(lin.b0)
        self._phi_rm, self._gamma_rm = rm.discrete.phi, rm.discrete.gamma
        self._c_c, self._d_c = comp.c_c.ravel(), float(comp.d_c[0, 0])
        self._phi_c, self._gamma_c = comp.discrete.phi, comp.discrete.gamma[:, 0]
        self._phi_o, self._gamma_o = lin.observer.phi, lin.observer.gamma
        self._p_bbar = (lin.p @ lin.bbar).ravel()  # xi = E_hat^T (P bbar)
        self._v0, self._w0 = step.v0, step.w0
        self._initial_state, self._safe = step.initial_state, float(step.safe_command)
        self._check_model(model)

    # -- the approximate model and the inversion (34), hedge (35) ---------------------------

    def _check_model(self, model, samples: int = 16, seed: int = 0) -> None:
        """The numpy model against the CasADi one at random points (construction only)."""
        if len(self._a) != self._r:
            raise DesignCheckError(f"numpy reference: target.a has {len(self._a)} entries, "
                                   f"the relative degree is {self._r}")
        fn = ca.Function("model", [model.y, model.ybar, model.u, model.parameters],
                         [model.derivatives])
        rng = np.random.default_rng(seed)
        theta0 = np.array(model.parameter_nominal, dtype=float)
        for _ in range(samples):
            y, u = rng.uniform(-0.5, 0.5, 2)
            ybar = rng.uniform(-1.0, 1.0, self._n_ybar)
            theta = theta0 * rng.uniform(0.5, 1.5, theta0.size)
            expected = np.array(fn(y, ybar, u, theta)).ravel()
            base, gain = self.derivatives(y, ybar, theta)
            got = np.array(base, dtype=float).copy()
            got[-1] += gain * u
            if got.shape != expected.shape or not np.allclose(
                    got, expected, rtol=MODEL_TOLERANCE, atol=1e-14):
                raise DesignCheckError("numpy reference: the numpy model differs from the "
                                       f"design's model ({got} vs {expected} at y={y:.3g}, "
                                       f"ybar={ybar}, u={u:.3g}, theta={theta})")

    def _g(self, y: float, base: np.ndarray, gain: float, u: float) -> float:
        """Pseudo-control map (3): ``(y^(r) + a_{r-1} y^(r-1) + ... + a_0 y) / b0``."""
        total = (base[-1] + gain * u) + self._a[0] * y
        for i in range(1, self._r):
            total = total + self._a[i] * base[i - 1]
        return total / self._b0

    # -- one sample ------------------------------------------------------------------------

    def _params_ok(self, params: np.ndarray) -> bool:
        """Runtime parameters finite and in range: flags in [0, 1], gains >= 0, limits > 0."""
        flags, gains, limits = params[self._flags], params[self._gains], params[self._limits]
        return bool(np.all(np.abs(params) <= PARAM_BOUND) and np.all(flags >= 0)
                    and np.all(flags <= 1) and np.all(gains >= 0) and np.all(limits > 0))

    def step(self, state, y, ybar, y_c, params):
        """One controller sample; same inputs and outputs as the CasADi step."""
        state = np.asarray(state, dtype=float)
        params = np.asarray(params, dtype=float)
        ybar = np.asarray(ybar, dtype=float).reshape(-1)[:self._n_ybar]
        y, y_c = float(y), float(y_c)
        with np.errstate(all="ignore"):  # rejected inputs may overflow; the guard decides
            return self._step(state, y, ybar, y_c, params)

    def _step(self, state, y, ybar, y_c, params):
        sl, p = self._slices, self._p
        x_rm, eta, e_hat = state[sl["x_rm"]], state[sl["eta"]], state[sl["E_hat"]]
        v_w = state[sl["V"]].reshape((self._n_mu, self._n2), order="F")
        w_w = state[sl["W"]]
        v_hist, y_hist = state[sl["v_hist"]], state[sl["y_hist"]]
        prev = state[sl["delta_c_hat"]][0]
        nn, hedging = params[p["nn_enabled"]], params[p["hedging_enabled"]]
        theta = params[self._theta]

        # Reference model (30), its pseudo-control (13), error, compensator (17).
        f_rm = -(self._alpha @ x_rm) + self._alpha[0] * y_c
        v_rm = (f_rm + self._a @ x_rm) / self._b0
        e = x_rm[0] - y
        v_dc = self._c_c @ eta + self._d_c * e
        # Network (21), (25), (28).
        mu = np.concatenate(([1.0], v_hist[self._v_idx] / self._v_scale, [y / self._y_scale],
                             y_hist[self._y_idx] / self._y_scale))
        z = v_w.T @ mu
        s = 1.0 / (1.0 + np.exp(-self._a_sig * z))
        sigma_bar = np.concatenate(([1.0], s))
        ds = self._a_sig * s * (1.0 - s)  # the diagonal of sigma'
        v_ad = nn * (w_w @ sigma_bar)
        # Pseudo-control (11), inversion (34), actuator estimate, hedge (35).
        v = v_rm + v_dc - v_ad
        base, gain = self.derivatives(y, ybar, theta)
        inverted = gain != 0  # zero control power: no inverse, hold the last command
        delta_c = (v - self._g(y, base, gain, 0.0)) / (gain / self._b0) if inverted else prev
        step_max = params[p["rate_limit"]] * self._ts
        limit = params[p["magnitude_limit"]]
        delta_c_hat = _clamp(_clamp(delta_c, prev - step_max, prev + step_max), -limit, limit)
        v_h = hedging * (self._g(y, base, gain, delta_c) - self._g(y, base, gain, delta_c_hat))
        # Linear updates: reference model with hedge, compensator, observer (20).
        x_rm_next = self._phi_rm @ x_rm + self._gamma_rm @ np.array([y_c, v_h])
        eta_next = self._phi_c @ eta + self._gamma_c * e
        e_hat_next = self._phi_o @ e_hat + self._gamma_o @ np.concatenate(([e], eta))
        # Weight laws (27), one Euler step, then the norm bounds.
        xi = e_hat @ self._p_bbar
        gamma_v, gamma_w, k = params[p["gamma_v"]], params[p["gamma_w"]], params[p["k"]]
        v_dot = -gamma_v * (np.outer(mu * xi, w_w[1:] * ds) + k * (v_w - self._v0))
        w_dot = -gamma_w * ((sigma_bar - np.concatenate(([0.0], ds * z))) * xi
                            + k * (w_w - self._w0))
        gate = nn * self._ts
        v_next = _norm_bound(v_w + gate * v_dot, params[p["v_norm_bound"]])
        w_next = _norm_bound(w_w + gate * w_dot, params[p["w_norm_bound"]])
        parts = {
            "x_rm": x_rm_next, "eta": eta_next, "E_hat": e_hat_next,
            "V": v_next.ravel(order="F"), "W": w_next,
            "v_hist": np.concatenate(([v], v_hist[:-1])) if v_hist.size else v_hist,
            "y_hist": np.concatenate(([y], y_hist[:-1])) if y_hist.size else y_hist,
            "delta_c_hat": [delta_c_hat],
        }
        state_next = np.concatenate([parts[name] for name in self._order])

        # Guard and status (nacgen.controller.guard).
        params_ok = self._params_ok(params)
        intact = self._intact(state, params, params_ok)
        inputs_ok = bool(abs(y) <= INPUT_BOUND and abs(y_c) <= INPUT_BOUND
                         and np.all(np.abs(ybar) <= INPUT_BOUND) and params_ok)
        update_ok = bool(_sequential_sum(np.abs(state_next)) <= STATE_BOUND
                         and abs(delta_c) <= COMMAND_BOUND)
        ok = intact and inputs_ok and update_ok
        status = float(int(Status.INPUT_REJECTED) * (not inputs_ok)
                       + int(Status.UPDATE_REJECTED) * (intact and inputs_ok and not update_ok)
                       + int(Status.ACTUATOR_LIMITED) * (ok and delta_c_hat != delta_c)
                       + int(Status.INVERSION_FALLBACK) * (ok and not inverted)
                       + int(Status.STATE_RESET) * (not intact))
        if ok:
            diag = np.array([v, v_rm, v_dc, v_ad, v_h, e, e_hat[0], x_rm[0], delta_c_hat,
                             status])
            return state_next, float(delta_c), diag
        if intact:
            out, command = state.copy(), float(prev)
        else:
            out = self._initial_state(y if abs(y) <= INPUT_BOUND else 0.0)
            command = self._safe
        sl = self._slices
        diag = np.zeros(len(DIAGNOSTICS))
        diag[-4:] = [out[sl["E_hat"]][0], out[sl["x_rm"]][0], out[sl["delta_c_hat"]][0], status]
        return out, command, diag

    def _intact(self, state: np.ndarray, params: np.ndarray, params_ok: bool) -> bool:
        """:func:`nacgen.controller.guard.state_intact`, with the same order of sums."""
        sl, p = self._slices, self._p
        linear = np.concatenate([state[sl[n]] for n in ("x_rm", "eta", "E_hat", "v_hist",
                                                        "delta_c_hat")])
        y_hist = state[sl["y_hist"]]
        ss_v = _sequential_sum(state[sl["V"]] ** 2)
        ss_w = _sequential_sum(state[sl["W"]] ** 2)
        in_range = (_sequential_sum(np.abs(linear)) <= STATE_BOUND
                    and _sequential_sum(np.abs(y_hist)) <= INPUT_BOUND * y_hist.size
                    and ss_v <= STATE_BOUND ** 2 and ss_w <= STATE_BOUND ** 2)
        slack = INTEGRITY_SLACK
        bounded = (ss_v <= (slack * params[p["v_norm_bound"]]) ** 2
                   and ss_w <= (slack * params[p["w_norm_bound"]]) ** 2
                   and abs(state[sl["delta_c_hat"]][0]) <= slack * params[p["magnitude_limit"]])
        return bool(in_range and (bounded or not params_ok))
