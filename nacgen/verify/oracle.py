"""An independent numpy reference of one controller sample: the tests' per-step oracle.

``OracleStep(prepared).step(state, y, ybar, y_c, params) -> (state_next, delta_c, diag)``
computes the sample that ``nacgen.controller.step`` builds symbolically, from the
documented equations (README "The controller step", ``docs/equations.md``,
``docs/extensions.md``) and not from the CasADi construction: this module imports no
part of nacgen. It reads of the prepared design only its *data*: the design file
(``prepared.spec``), the linear design's matrices (``prepared.linear``) and the user's
approximate model (``prepared.model``). Everything else is numpy here: layouts, V0, the
reference model, compensator and observer, the network input (25) and output (21),
the weight laws (27) with the smooth projection and the norm bounds, the options of the
weight laws (anti-windup, the hold pause, the e-modification, the Q-modification and
concurrent learning) and of integral action, the inversion
(exact (34), or Newton with its "best"/"hold" fallback), the actuator estimate, the
hedge (35), the guard with its documented bounds, the status bits, the reset and the
command clipped to the magnitude limit.

The model's own expressions (``[y', ..., y^(r)]`` and the slope of ``y^(r)`` in u) are
evaluated numerically by a CasADi Function of the *model only* (:class:`CasadiModel`);
another evaluator with the same two methods can be passed (the benchmark's
hand-written numpy model, :mod:`nacgen.verify.numpy_step`).

Operations are done in the order of the documented equations, sums left to right as
the generated code sums, so the results agree with the symbolic and compiled steps to
about 1e-12 relative, and the guard's comparisons agree exactly at their bounds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import casadi as ca
import numpy as np

if TYPE_CHECKING:  # for annotations only: the oracle runs without importing nacgen
    from nacgen.design.spec import DesignSpec
    from nacgen.pipeline import PreparedDesign
    from nacgen.plant.model import ApproximateModel

#: Inputs y, ybar, y_c beyond this magnitude are rejected (README, guard).
INPUT_BOUND = 1e6
#: Runtime parameters beyond this magnitude are rejected.
PARAM_BOUND = 1e12
#: An updated state beyond this 1-norm, or an incoming linear state, counts as diverged.
STATE_BOUND = 1e12
#: A command beyond this magnitude counts as diverged.
COMMAND_BOUND = 1e12
#: An incoming state is intact with weights within this factor of their bounds and the
#: actuator estimate within this factor of the magnitude limit.
SLACK = 2.0

#: The status bits (README, "status is the sum of").
INPUT_REJECTED, UPDATE_REJECTED, ACTUATOR_LIMITED, INVERSION_FALLBACK, STATE_RESET = (
    1, 2, 4, 8, 16)
#: The diagnostics, in order.
DIAGNOSTICS = ("v", "v_rm", "v_dc", "v_ad", "v_h", "e", "e_hat", "y_rm", "delta_c_hat",
               "delta_c_unclipped", "status")
#: Runtime parameters of every design, in order (the options' follow, then the model's
#: estimates).
BASE_PARAMETERS = ("nn_enabled", "hedging_enabled", "gamma_v", "gamma_w", "k",
                   "v_norm_bound", "w_norm_bound", "magnitude_limit", "rate_limit")
#: The options' runtime parameters (docs/extensions.md), in order, each with whether a
#: design has it.
OPTION_PARAMETERS = (
    ("limited_leak", lambda spec: spec.adaptation.limited == "leak"),
    ("hold_time", lambda spec: spec.adaptation.hold_time > 0),
    ("hold_ramp", lambda spec: spec.adaptation.hold_time > 0),
    ("gamma_q", lambda spec: spec.adaptation.q_window > 0),
    ("gamma_cl", lambda spec: spec.adaptation.cl_points > 0),
    ("integral_bound", lambda spec: spec.compensator.integral_bound > 0),
)


@dataclass(frozen=True)
class Range:
    """The values the guard accepts for one runtime parameter: ``lo (<|<=) p (<|<=) hi``."""

    lo: float
    lo_closed: bool
    hi: float
    hi_closed: bool
    rule: str

    def accepts(self, value: float) -> bool:
        """Whether ``value`` lies in the range (False for NaN)."""
        above = value >= self.lo if self.lo_closed else value > self.lo
        below = value <= self.hi if self.hi_closed else value < self.hi
        return bool(above and below)


#: The documented range of every base runtime parameter (README, guard: non-finite or
#: beyond 1e12, a negative gain, a non-positive limit or bound, a flag outside [0, 1]).
RANGES = {
    **{flag: Range(0.0, True, 1.0, True, "a flag in [0, 1]")
       for flag in ("nn_enabled", "hedging_enabled")},
    **{gain: Range(0.0, True, PARAM_BOUND, True, "a gain >= 0")
       for gain in ("gamma_v", "gamma_w", "k")},
    **{limit: Range(0.0, False, PARAM_BOUND, True, "a limit or bound > 0")
       for limit in ("v_norm_bound", "w_norm_bound", "magnitude_limit", "rate_limit")},
    # the options' (docs/extensions.md)
    **{gain: Range(0.0, True, PARAM_BOUND, True, "a gain >= 0")
       for gain in ("limited_leak", "gamma_q", "gamma_cl")},
    **{limit: Range(0.0, False, PARAM_BOUND, True, "a limit or bound > 0")
       for limit in ("hold_time", "hold_ramp", "integral_bound")},
}
#: The range of a model estimate (``M_q_hat``...): finite and within +-1e12, any sign.
ESTIMATE = Range(-PARAM_BOUND, True, PARAM_BOUND, True, "an estimate within +-1e12")


class OracleError(Exception):
    """The oracle does not know how to compute a design (a parameter without a range...)."""


def parameter_range(name: str, estimates: tuple[str, ...]) -> Range:
    """The documented range of runtime parameter ``name``.

    Raises
    ------
    OracleError
        ``name`` is neither a base parameter nor one of the model's ``estimates``.
    """
    if name in RANGES:
        return RANGES[name]
    if name in estimates:
        return ESTIMATE
    raise OracleError(f"runtime parameter {name!r} has no documented range: add it to "
                      "nacgen/verify/oracle.py RANGES (and its check to "
                      "nacgen/controller/guard.py)")


def delay_samples(spec: DesignSpec) -> int:
    """Spacing d of the delay lines in samples."""
    return int(round(spec.network.sample_spacing / spec.sample_time))


def network_input_size(spec: DesignSpec, n_ybar: int) -> int:
    """Length of mu (25): bias, n1 - r samples of v, n1 of y, and the ybar samples."""
    net = spec.network
    return 1 + (net.n1 - spec.relative_degree) + net.n1 + net.ybar_samples * n_ybar


def samples_of(seconds: float, spec: DesignSpec) -> int:
    """``seconds`` in samples of the design (0 for 0)."""
    return int(round(seconds / spec.sample_time))


def q_samples(spec: DesignSpec) -> int:
    """N: samples of the Q window (0: off)."""
    return samples_of(spec.adaptation.q_window, spec)


def state_segments(spec: DesignSpec, n_ybar: int) -> tuple[tuple[str, int], ...]:
    """The documented state layout: ``(name, size)`` of each segment, in order.

    The v line holds v(k-1) ... v(k-1-(n1-r-1)d), the y line y(k-1) ... y(k-(n1-1)d),
    the ybar line (only with ybar samples beyond the current one) whole ybar vectors;
    then the options' state (docs/extensions.md): the previous command and the hold timer,
    the Q window (N samples of sigma_bar, N of Delta_hat), the CL stack (p points of mu and
    of Delta_hat) and its counter; the actuator estimate last.
    """
    r, net, d = spec.relative_degree, spec.network, delay_samples(spec)
    comp = spec.compensator
    n_eta = r - 1 + int(comp.integral) + int(comp.filter_time_constant > 0)
    n_v = net.n1 - r
    segments = [("x_rm", r), ("eta", n_eta), ("E_hat", r + n_eta),
                ("V", network_input_size(spec, n_ybar) * net.n2), ("W", net.n2 + 1),
                ("v_hist", (n_v - 1) * d + 1 if n_v > 0 else 0), ("y_hist", (net.n1 - 1) * d)]
    if net.ybar_samples > 1 and n_ybar:
        segments.append(("ybar_hist", (net.ybar_samples - 1) * d * n_ybar))
    ad = spec.adaptation
    if ad.hold_time > 0:
        segments += [("command_prev", 1), ("hold_timer", 1)]
    if q_samples(spec):
        segments += [("q_sigma", q_samples(spec) * (net.n2 + 1)), ("q_delta", q_samples(spec))]
    if ad.cl_points:
        n_mu = network_input_size(spec, n_ybar)
        segments += [("cl_mu", ad.cl_points * n_mu), ("cl_delta", ad.cl_points),
                     ("cl_count", 1)]
    return (*segments, ("delta_c_hat", 1))


def parameter_names(model: ApproximateModel, spec: DesignSpec) -> tuple[str, ...]:
    """The documented parameter layout: the base parameters, those of the design's options,
    then the model's estimates."""
    options = tuple(name for name, present in OPTION_PARAMETERS if present(spec))
    return (*BASE_PARAMETERS, *options, *model.parameter_names)


def slices(segments: tuple[tuple[str, int], ...]) -> dict[str, slice]:
    """Segment name -> slice of the flat vector."""
    out, start = {}, 0
    for name, n in segments:
        out[name] = slice(start, start + n)
        start += n
    return out


def canonical(x: np.ndarray) -> np.ndarray:
    """Rounded to 12 significant digits, as every design constant is."""
    return np.array([float(f"{v:.12g}") for v in np.ravel(x)]).reshape(np.shape(x))


def initial_weights(spec: DesignSpec, n_ybar: int) -> tuple[np.ndarray, np.ndarray]:
    """``(V0, W0)``: ``init_scale`` times standard normals of the design's seed, W0 = 0."""
    n_mu, n2 = network_input_size(spec, n_ybar), spec.network.n2
    rng = np.random.default_rng(spec.network.seed)
    return (canonical(spec.network.init_scale * rng.standard_normal((n_mu, n2))),
            np.zeros(n2 + 1))


class ModelEvaluator(Protocol):
    """The model's derivatives and the slope of ``y^(r)`` in u, at one point."""

    def derivatives(self, y: float, ybar: np.ndarray, u: float, theta: np.ndarray
                    ) -> np.ndarray:
        """``[y', ..., y^(r)]``."""

    def slope(self, y: float, ybar: np.ndarray, u: float, theta: np.ndarray) -> float:
        """``d y^(r) / d u``."""


class CasadiModel:
    """The user's approximate model, evaluated by a CasADi Function of the model alone."""

    def __init__(self, model: ApproximateModel):
        r = int(model.derivatives.numel())
        last = model.derivatives[r - 1]
        slope = ca.jacobian(last, model.u)
        self.affine = not ca.depends_on(slope, model.u)
        self._fn = ca.Function("oracle_model", [model.y, model.ybar, model.u,
                                                model.parameters], [model.derivatives, slope])

    def _eval(self, y: float, ybar: np.ndarray, u: float, theta: np.ndarray) -> list:
        return self._fn(y, ca.DM(np.reshape(ybar, (-1, 1))), u, theta)

    def derivatives(self, y: float, ybar: np.ndarray, u: float, theta: np.ndarray
                    ) -> np.ndarray:
        """``[y', ..., y^(r)]``."""
        return np.array(self._eval(y, ybar, u, theta)[0], dtype=float).ravel()

    def slope(self, y: float, ybar: np.ndarray, u: float, theta: np.ndarray) -> float:
        """``d y^(r) / d u``."""
        return float(self._eval(y, ybar, u, theta)[1])


def clamp(x: float, lo: float, hi: float) -> float:
    """``x`` clipped to ``[lo, hi]`` by comparisons, so that NaN passes through."""
    return hi if x > hi else (lo if x < lo else x)


def nonzero(d: float) -> float:
    """A divisor: ``d``, or 1 where it is 0 (no division by zero anywhere in the step)."""
    return d if d != 0 else 1.0


def _flat(x: np.ndarray | list) -> np.ndarray:
    """``x`` as a float vector, column-major for a matrix."""
    x = np.asarray(x, dtype=float)
    return x if x.ndim == 1 else x.ravel(order="F")


def total(x: np.ndarray | list) -> float:
    """``x[0] + x[1] + ...`` left to right (column-major for a matrix)."""
    flat = _flat(x)
    return float(np.cumsum(flat)[-1]) if flat.size else 0.0


def dot(a: np.ndarray, b: np.ndarray) -> float:
    """``sum a_i b_i`` left to right."""
    return total(_flat(a) * _flat(b))


def one_norm(x: np.ndarray) -> float:
    """``sum |x_i|`` left to right: NaN or inf when an entry is."""
    return total(np.abs(_flat(x)))


def all_within(values: np.ndarray, bound: float) -> bool:
    """Every entry finite and within +-bound."""
    return bool(np.all(np.abs(np.asarray(values, dtype=float)) <= bound))


@dataclass
class Sample:
    """The quantities of one sample, as they are formed."""

    v: float = 0.0
    v_rm: float = 0.0
    v_dc: float = 0.0
    v_ad: float = 0.0
    v_h: float = 0.0
    e: float = 0.0
    delta_c: float = 0.0
    delta_c_hat: float = 0.0
    hedged: float = 0.0  # the command after the limits the hedge reacts to
    inverted: bool = True
    hidden: tuple = ()  # z, sigma_bar and the diagonal of sigma' (28)


class OracleStep:
    """One controller sample of a prepared design, in numpy (a backend: ``name``, ``step``).

    Parameters
    ----------
    prepared : nacgen.pipeline.PreparedDesign
        Read for ``spec``, ``linear`` and ``model`` only.
    model : ModelEvaluator, optional
        Evaluator of the approximate model; default :class:`CasadiModel`.

    Raises
    ------
    OracleError
        A runtime parameter has no documented range.
    """

    name = "oracle"

    def __init__(self, prepared: PreparedDesign, model: ModelEvaluator | None = None):
        spec, lin = prepared.spec, prepared.linear
        self.spec, self.lin = spec, lin
        self.model = model if model is not None else CasadiModel(prepared.model)
        self.affine = getattr(self.model, "affine", True)
        self.n_ybar = int(prepared.model.ybar.numel())
        self.segments = state_segments(spec, self.n_ybar)
        self.sl = slices(self.segments)
        self.parameter_names = parameter_names(prepared.model, spec)
        estimates = tuple(prepared.model.parameter_names)
        self.ranges = [parameter_range(n, estimates) for n in self.parameter_names]
        self.p = {name: i for i, name in enumerate(self.parameter_names)}
        self.theta = [self.p[n] for n in estimates]
        self.v0, self.w0 = initial_weights(spec, self.n_ybar)
        self.n_mu, self.n2 = self.v0.shape
        self.d = delay_samples(spec)
        self.r = spec.relative_degree
        self.n_q = q_samples(spec)
        if self.n_q:  # the left inverse of the innovation's DC gain (docs/extensions.md)
            h0 = -lin.cbar @ np.linalg.solve(lin.abar - lin.k @ lin.cbar, lin.bbar)
            self.h = canonical(h0.ravel() / dot(h0, h0))
        cl_spacing = samples_of(spec.adaptation.cl_spacing, spec)
        self.cl_spacing = cl_spacing if cl_spacing else self.n_q

    # -- layouts -----------------------------------------------------------------------

    @property
    def state_size(self) -> int:
        """Length of the state vector."""
        return sum(n for _, n in self.segments)

    def split(self, state: np.ndarray) -> dict[str, np.ndarray]:
        """The state's segments by name."""
        return {name: state[s] for name, s in self.sl.items()}

    def join(self, parts: dict[str, np.ndarray]) -> np.ndarray:
        """The flat state from its segments."""
        return np.concatenate([np.ravel(np.asarray(parts[name], dtype=float), order="F")
                               for name, _ in self.segments])

    def initial_state(self, y0: float) -> np.ndarray:
        """The state at rest at output y0: reference model at y0, y line at y0, V0, W0,
        the safe command as actuator estimate, zeros elsewhere."""
        parts = {name: np.zeros(n) for name, n in self.segments}
        parts["x_rm"][0] = y0
        parts["y_hist"][:] = y0
        parts["V"], parts["W"] = self.v0, self.w0
        parts["delta_c_hat"][0] = self.spec.actuator.safe_command
        if "command_prev" in parts:
            parts["command_prev"][0] = y0
        return self.join(parts)

    # -- the model and the inversion (3)/(34) --------------------------------------------

    def g(self, y: float, ybar: np.ndarray, u: float, theta: np.ndarray) -> float:
        """The pseudo-control map (3): ``(y^(r) + a_{r-1} y^(r-1) + ... + a_0 y) / b0``."""
        deriv = self.model.derivatives(y, ybar, u, theta)
        a, r = self.lin.a, self.r
        acc = deriv[r - 1] + a[0] * y
        for i in range(1, r):
            acc = acc + a[i] * deriv[i - 1]
        return acc / self.lin.b0

    def g_slope(self, y: float, ybar: np.ndarray, u: float, theta: np.ndarray) -> float:
        """``d g / d u``."""
        return self.model.slope(y, ybar, u, theta) / self.lin.b0

    def invert(self, y: float, ybar: np.ndarray, v: float, theta: np.ndarray, prev: float,
               limit: float) -> tuple[float, bool]:
        """delta_c of (34) and whether the inversion succeeded."""
        if self.affine:
            gain = self.g_slope(y, ybar, 0.0, theta)
            exact = (v - self.g(y, ybar, 0.0, theta)) / nonzero(gain)
            return (exact, True) if gain != 0 else (prev, False)
        u, converged = self.newton(y, ybar, v, theta, prev)
        if converged:
            return u, True
        if self.spec.inversion.fallback == "hold":
            return prev, False
        return self.best(y, ybar, v, theta, [prev, -limit, limit, clamp(u, -limit, limit)]), False

    def newton(self, y: float, ybar: np.ndarray, v: float, theta: np.ndarray, u0: float
               ) -> tuple[float, bool]:
        """``inversion.newton_iterations`` Newton steps on ``g(u) = v`` from u0, and whether
        ``|g(u) - v| <= tolerance (1 + |v|)`` at the last iterate."""
        u = u0
        for _ in range(self.spec.inversion.newton_iterations):
            u = u - (self.g(y, ybar, u, theta) - v) / nonzero(self.g_slope(y, ybar, u, theta))
        residual = self.g(y, ybar, u, theta) - v
        return u, bool(abs(residual) <= self.spec.inversion.tolerance * (1.0 + abs(v)))

    def best(self, y: float, ybar: np.ndarray, v: float, theta: np.ndarray,
             candidates: list[float]) -> float:
        """The first candidate whose pseudo-control is nearest to v (NaN never wins)."""
        best, best_error = candidates[0], abs(self.g(y, ybar, candidates[0], theta) - v)
        for u in candidates[1:]:
            error = abs(self.g(y, ybar, u, theta) - v)
            if error < best_error:
                best, best_error = u, error
        return best

    # -- the parts of one sample ---------------------------------------------------------

    def network_input(self, y: float, ybar: np.ndarray, x: dict) -> np.ndarray:
        """mu of (25): ``[1, v(k-1), v(k-1-d), ..., y(k), y(k-d), ..., ybar(k), ...]``
        normalised, with ``v(k-1)`` where (25) has v(t)."""
        net, r, d = self.spec.network, self.r, self.d

        def ago(line: np.ndarray, j: int, n: int = 1) -> np.ndarray:
            """The sample j steps back (n entries each) of a line whose first is 1 back."""
            return line[(j - 1) * n:j * n]

        v_samples = [ago(x["v_hist"], 1 + i * d)[0] / net.v_scale for i in range(net.n1 - r)]
        y_samples = [y / net.y_scale] + [ago(x["y_hist"], i * d)[0] / net.y_scale
                                         for i in range(1, net.n1)]
        parts = [np.array([1.0]), np.array(v_samples), np.array(y_samples)]
        if net.ybar_samples and self.n_ybar:
            blocks = [np.asarray(ybar, dtype=float)] + [
                ago(x["ybar_hist"], i * d, self.n_ybar) for i in range(1, net.ybar_samples)]
            parts += [np.concatenate(blocks) / net.ybar_scale]
        return np.concatenate(parts)

    def hidden(self, v_w: np.ndarray, mu: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``z = V^T mu``, ``sigma_bar = [1; sigma(z)]`` and the diagonal of sigma' (28)."""
        a = self.spec.network.activation_potential
        z = v_w.T @ mu
        s = 1.0 / (1.0 + np.exp(-a * z))
        return z, np.concatenate(([1.0], s)), a * s * (1.0 - s)

    def weight_rates(self, v_w: np.ndarray, w_w: np.ndarray, mu: np.ndarray, xi: float,
                     hidden: tuple, params: np.ndarray, k: float, fit: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
        """The right-hand sides of the weight laws (27) with training signal ``xi`` (gated),
        damping gain ``k`` and the further training terms ``fit`` of W (Q, CL; gated)."""
        p = self.p
        gamma_v, gamma_w = params[p["gamma_v"]], params[p["gamma_w"]]
        z, sigma_bar, ds = hidden
        v_dot = -gamma_v * (np.outer(mu * xi, w_w[1:] * ds) + k * (v_w - self.v0))
        w_dot = -gamma_w * ((sigma_bar - np.concatenate(([0.0], ds * z))) * xi
                            + k * (w_w - self.w0))
        return v_dot, w_dot - gamma_w * fit

    # -- the options of the weight laws (docs/extensions.md) ----------------------------

    def limited(self, s: Sample, params: np.ndarray) -> bool:
        """The weights are limited: the hedge's limits change delta_c, the network is on."""
        return bool(s.hedged != s.delta_c and params[self.p["nn_enabled"]] > 0)

    def hold(self, x: dict, y_c: float, params: np.ndarray) -> tuple[float, float]:
        """The hold timer after this sample and the pause's gate."""
        hold_time, ramp = params[self.p["hold_time"]], params[self.p["hold_ramp"]]
        top = hold_time + ramp
        timer = min(x["hold_timer"][0] + self.spec.sample_time, top) \
            if y_c == x["command_prev"][0] else 0.0
        return timer, clamp((top - timer) / nonzero(ramp), 0.0, 1.0)

    def model_error(self, x: dict, s: Sample) -> float:
        """Delta_hat = v_ad - h . nu, nu = [e; eta] - Cbar E_hat (the observer's innovation)."""
        nu = np.concatenate(([s.e], x["eta"])) - self.lin.cbar @ x["E_hat"]
        return s.v_ad - dot(self.h, nu)

    def q_fit(self, x: dict, w_w: np.ndarray) -> np.ndarray:
        """(W^T S - D) S with S, D the rectangle-rule integrals of the Q window."""
        n = self.n2 + 1
        sigma = x["q_sigma"].reshape((self.n_q, n))
        s_int = self.spec.sample_time * np.sum(sigma, axis=0)
        d_int = self.spec.sample_time * total(x["q_delta"])
        return (dot(w_w, s_int) - d_int) * s_int

    def cl_fit(self, x: dict, v_w: np.ndarray, w_w: np.ndarray) -> np.ndarray:
        """sum_j m_j sigma_bar(V^T mu_j) (W^T sigma_bar(V^T mu_j) - Delta_j), m_j = mu_j[0]."""
        stack = x["cl_mu"].reshape((self.spec.adaptation.cl_points, self.n_mu))
        out = np.zeros(self.n2 + 1)
        for mu_j, delta_j in zip(stack, x["cl_delta"], strict=True):
            _, sigma_bar, _ = self.hidden(v_w, mu_j)
            out = out + mu_j[0] * sigma_bar * (dot(w_w, sigma_bar) - delta_j)
        return out

    def cl_stack(self, x: dict, mu: np.ndarray) -> dict:
        """The CL stack and counter after this sample: (mu, the Q window's mean Delta_hat)
        pushed every ``cl_spacing`` samples when the window is full."""
        count = x["cl_count"][0]
        due = count + 1 >= self.cl_spacing
        full = total(x["q_sigma"][::self.n2 + 1]) == self.n_q
        out = {"cl_mu": x["cl_mu"], "cl_delta": x["cl_delta"],
               "cl_count": [0.0 if due else count + 1]}
        if due and full:
            mean = total(x["q_delta"]) / self.n_q
            out["cl_mu"] = np.concatenate((mu, x["cl_mu"][:-self.n_mu]))
            out["cl_delta"] = np.concatenate(([mean], x["cl_delta"][:-1]))
        return out

    def projection(self, theta: np.ndarray, rate: np.ndarray, bound: float) -> np.ndarray:
        """The smooth projection operator (docs/extensions.md) of ``rate`` at ``theta``."""
        eps = self.spec.adaptation.projection_tolerance
        norm2, bound2 = dot(theta, theta), bound * bound
        f = ((1.0 + eps) * norm2 - bound2) / nonzero(eps * bound2)
        outward = dot(theta, rate)
        scale = f * outward / nonzero(norm2) if (f > 0 and outward > 0) else 0.0
        return rate - scale * theta

    @staticmethod
    def onto_ball(x: np.ndarray, bound: float) -> np.ndarray:
        """``x`` scaled back onto ``||x||_F <= bound`` when outside."""
        norm = np.sqrt(dot(x, x))
        return x * (bound / nonzero(norm) if norm > bound else 1.0)

    def weights(self, x: dict, mu: np.ndarray, s: Sample, y_c: float, params: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, dict]:
        """(V, W) after one Euler step of (27) with the design's options (frozen with the
        network off), each projected onto its norm bound; and the options' next state."""
        p, lin, ad = self.p, self.lin, self.spec.adaptation
        v_w = x["V"].reshape((self.n_mu, self.n2), order="F")
        w_w = x["W"]
        xi = float(np.ravel((x["E_hat"] @ lin.p) @ lin.bbar)[0])
        gate, options = 1.0, {}
        if ad.hold_time > 0:
            timer, gate = self.hold(x, y_c, params)
            options.update(command_prev=[y_c], hold_timer=[timer])
        limited = ad.limited != "none" and self.limited(s, params)
        if limited:
            gate = 0.0
        k = params[p["k"]] * (abs(xi) if ad.damping == "e" else 1.0)
        if ad.limited == "leak" and limited:
            k = k * (1.0 + params[p["limited_leak"]])
        fit = np.zeros(self.n2 + 1)
        if self.n_q:
            fit = fit + params[p["gamma_q"]] * self.q_fit(x, w_w)
            options.update(q_sigma=np.concatenate((s.hidden[1], x["q_sigma"][:-self.n2 - 1])),
                           q_delta=np.concatenate(([self.model_error(x, s)],
                                                   x["q_delta"][:-1])))
        if ad.cl_points:
            fit = fit + params[p["gamma_cl"]] * self.cl_fit(x, v_w, w_w)
            options.update(self.cl_stack(x, mu))
        v_dot, w_dot = self.weight_rates(v_w, w_w, mu, gate * xi, s.hidden, params, k,
                                         gate * fit)
        v_bound, w_bound = params[p["v_norm_bound"]], params[p["w_norm_bound"]]
        if self.spec.adaptation.projection == "smooth":
            v_dot = self.projection(v_w, v_dot, v_bound)
            w_dot = self.projection(w_w, w_dot, w_bound)
        step = params[p["nn_enabled"]] * self.spec.sample_time
        return (self.onto_ball(v_w + step * v_dot, v_bound),
                self.onto_ball(w_w + step * w_dot, w_bound), options)

    def compensator(self, x: dict, s: Sample, params: np.ndarray) -> np.ndarray:
        """eta(k+1) of (17); with integral action's options the integrator (eta[0]) keeps
        its value while the weights are limited and is clamped to +-integral_bound."""
        comp, spec = self.lin.compensator.discrete, self.spec.compensator
        eta = comp.phi @ x["eta"] + comp.gamma @ np.array([s.e])
        if spec.integral_freeze and self.limited(s, params):
            eta[0] = x["eta"][0]
        if spec.integral_bound > 0:
            bound = params[self.p["integral_bound"]]
            eta[0] = clamp(eta[0], -bound, bound)
        return eta

    def actuator_estimate(self, delta_c: float, prev: float, params: np.ndarray) -> float:
        """delta_c_hat: delta_c after the rate limit (from the last estimate), then the
        magnitude limit."""
        step_max = params[self.p["rate_limit"]] * self.spec.sample_time
        limit = params[self.p["magnitude_limit"]]
        return clamp(clamp(delta_c, prev - step_max, prev + step_max), -limit, limit)

    def control(self, x: dict, y: float, ybar: np.ndarray, y_c: float, params: np.ndarray
                ) -> tuple[Sample, np.ndarray]:
        """(11)-(35) up to the hedge: the sample's quantities and mu."""
        lin, p, s = self.lin, self.p, Sample()
        rm, comp = lin.reference_model, lin.compensator
        x_rm = x["x_rm"]
        f_rm = -dot(rm.alpha, x_rm) + rm.alpha[0] * y_c
        s.v_rm = (f_rm + dot(lin.a, x_rm)) / lin.b0
        s.e = x_rm[0] - y
        s.v_dc = dot(comp.c_c, x["eta"]) + float(comp.d_c[0, 0]) * s.e
        mu = self.network_input(y, ybar, x)
        s.hidden = self.hidden(x["V"].reshape((self.n_mu, self.n2), order="F"), mu)
        s.v_ad = params[p["nn_enabled"]] * dot(x["W"], s.hidden[1])
        s.v = s.v_rm + s.v_dc - s.v_ad
        theta, prev = params[self.theta], x["delta_c_hat"][0]
        limit = params[p["magnitude_limit"]]
        s.delta_c, s.inverted = self.invert(y, ybar, s.v, theta, prev, limit)
        s.delta_c_hat = self.actuator_estimate(s.delta_c, prev, params)
        s.hedged = s.delta_c_hat
        if self.spec.actuator.hedge == "magnitude":
            s.hedged = clamp(s.delta_c, -limit, limit)
        s.v_h = params[p["hedging_enabled"]] * (self.g(y, ybar, s.delta_c, theta)
                                                - self.g(y, ybar, s.hedged, theta))
        return s, mu

    def update(self, x: dict, s: Sample, mu: np.ndarray, y: float, ybar: np.ndarray,
               y_c: float, params: np.ndarray) -> np.ndarray:
        """The next state: linear parts advanced by their discrete matrices, the weights,
        the delay lines and the actuator estimate."""
        lin = self.lin
        rm = lin.reference_model.discrete
        v_next, w_next, options = self.weights(x, mu, s, y_c, params)

        def shift(line: np.ndarray, sample) -> np.ndarray:
            sample = np.atleast_1d(np.asarray(sample, dtype=float))
            return np.concatenate((sample, line[:line.size - sample.size])) if line.size \
                else line

        parts = {
            "x_rm": rm.phi @ x["x_rm"] + rm.gamma @ np.array([y_c, s.v_h]),
            "eta": self.compensator(x, s, params),
            "E_hat": lin.observer.phi @ x["E_hat"]
            + lin.observer.gamma @ np.concatenate(([s.e], x["eta"])),
            "V": v_next, "W": w_next,
            "v_hist": shift(x["v_hist"], s.v), "y_hist": shift(x["y_hist"], y),
            "delta_c_hat": [s.delta_c_hat], **options}
        if "ybar_hist" in x:
            parts["ybar_hist"] = shift(x["ybar_hist"], ybar)
        return self.join(parts)

    # -- the guard -----------------------------------------------------------------------

    def params_ok(self, params: np.ndarray) -> bool:
        """Every runtime parameter finite, within 1e12 and in its documented range."""
        return all_within(params, PARAM_BOUND) and all(
            rng.accepts(value) for rng, value in zip(self.ranges, params, strict=True))

    def intact(self, x: dict, params: np.ndarray, params_ok: bool) -> bool:
        """Whether the incoming state may be used (its documented ranges)."""
        options = ("hold_timer", "q_sigma", "q_delta", "cl_mu", "cl_delta", "cl_count")
        linear = np.concatenate([x[n] for n in ("x_rm", "eta", "E_hat", "v_hist", *options,
                                                "delta_c_hat") if n in x])
        measured = np.concatenate([x[n] for n in ("y_hist", "ybar_hist", "command_prev")
                                   if n in x])
        ss_v, ss_w = dot(x["V"], x["V"]), dot(x["W"], x["W"])
        in_range = (one_norm(linear) <= STATE_BOUND and all_within(measured, INPUT_BOUND)
                    and ss_v <= STATE_BOUND * STATE_BOUND and ss_w <= STATE_BOUND * STATE_BOUND)
        b_v = SLACK * params[self.p["v_norm_bound"]]
        b_w = SLACK * params[self.p["w_norm_bound"]]
        bounded = (ss_v <= b_v * b_v and ss_w <= b_w * b_w and abs(x["delta_c_hat"][0])
                   <= SLACK * params[self.p["magnitude_limit"]])
        return bool(in_range and (bounded or not params_ok))

    def command(self, delta_c_hat: float, params: np.ndarray) -> float:
        """The command sent to the actuator: the returned state's actuator estimate within
        +-magnitude_limit (the design's limit when the parameter is not a valid limit)."""
        limit = params[self.p["magnitude_limit"]]
        if not 0 < limit <= PARAM_BOUND:
            limit = self.spec.actuator.magnitude_limit
        return float(clamp(delta_c_hat, -limit, limit))

    # -- one sample ----------------------------------------------------------------------

    def step(self, state: np.ndarray, y: float, ybar: np.ndarray, y_c: float,
             params: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
        """One controller sample; the inputs and outputs of the generated step."""
        state = np.asarray(state, dtype=float).ravel()
        params = np.asarray(params, dtype=float).ravel()
        ybar = np.asarray(ybar, dtype=float).reshape(-1)[:self.n_ybar]
        with np.errstate(all="ignore"):  # rejected inputs overflow; the guard decides
            return self._step(state, np.float64(y), ybar, np.float64(y_c), params)

    def _step(self, state: np.ndarray, y: float, ybar: np.ndarray, y_c: float,
              params: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
        """:meth:`step` on checked arrays."""
        x = self.split(state)
        s, mu = self.control(x, y, ybar, y_c, params)
        state_next = self.update(x, s, mu, y, ybar, y_c, params)
        params_ok = self.params_ok(params)
        intact = self.intact(x, params, params_ok)
        inputs_ok = all_within(np.concatenate(([y], ybar, [y_c])), INPUT_BOUND) and params_ok
        update_ok = one_norm(state_next) <= STATE_BOUND and abs(s.delta_c) <= COMMAND_BOUND
        ok = intact and inputs_ok and update_ok
        status = float(INPUT_REJECTED * (not inputs_ok)
                       + UPDATE_REJECTED * (intact and inputs_ok and not update_ok)
                       + ACTUATOR_LIMITED * (ok and s.delta_c_hat != s.delta_c)
                       + INVERSION_FALLBACK * (ok and not s.inverted)
                       + STATE_RESET * (not intact))
        if ok:
            diag = [s.v, s.v_rm, s.v_dc, s.v_ad, s.v_h, s.e, x["E_hat"][0], x["x_rm"][0],
                    s.delta_c_hat, s.delta_c, status]
            return state_next, self.command(s.delta_c_hat, params), np.array(diag, dtype=float)
        if intact:
            out = state.copy()
        else:
            out = self.initial_state(float(y) if abs(y) <= INPUT_BOUND else 0.0)
        held = self.split(out)
        last = held["delta_c_hat"][0]  # the held command, or the safe command after a reset
        diag = [0.0] * 6 + [held["E_hat"][0], held["x_rm"][0], last, last, status]
        return out, self.command(last, params), np.array(diag, dtype=float)
