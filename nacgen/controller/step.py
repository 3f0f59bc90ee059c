"""The controller step: one sample of equations (11)-(35) as a CasADi Function.

``step(state, y, ybar, y_c, params) -> (state_next, delta_c, diag)``.

Discretisation, at the sample time T_s:

* reference model (30), compensator (17) and observer (19)-(20) are linear
  and are advanced exactly for inputs held over the sample (zero-order hold,
  matrices from :mod:`nacgen.design.linear`);
* the weight laws (27) are advanced by one explicit Euler step, then each
  weight matrix is scaled back onto the ball ``||.||_F <= bound`` if it left
  it (a norm projection applied after the discrete update), so the weights
  stay bounded whatever the gains;
* the delay lines of the network input (25) hold past samples of y and v.

The algebraic loop v -> mu -> v_ad -> v (Remark after (28)) is broken by
using the previous sample v(k-1) where (25) has v(t): the network never sees
the pseudo-control it is computing.

The hedge (35) is computed after the actuator estimate and enters the
reference model's update from k to k+1, so v_rm(k) does not depend on v_h(k).

Inversion (34): exact when the model is affine in u; otherwise a fixed
number of Newton iterations from the last achievable command. When there is
no inverse (zero control power) or the Newton residual test fails, delta_c
holds that command (status 8); the rest of the state updates as usual.

No division in the generated C divides by zero, not even in a branch that
``if_else`` discards (every divisor goes through :func:`safe_divisor`).

Guard: when an input or runtime parameter is non-finite or out of range, or
the updated state is not finite, the state is left unchanged and delta_c is
held at the last achievable command; the status output says which.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from nacgen.controller import inversion, network
from nacgen.controller.layout import Layout
from nacgen.design.linear import LinearDesign, canonical
from nacgen.design.spec import DesignSpec
from nacgen.errors import DesignCheckError
from nacgen.plant.model import ApproximateModel

#: Inputs y, ybar, y_c beyond this magnitude are rejected by the guard.
INPUT_BOUND = 1e6
#: Runtime parameters beyond this magnitude are rejected by the guard.
PARAM_BOUND = 1e12
#: An updated state entry beyond this magnitude counts as diverged.
STATE_BOUND = 1e12

#: Status bits (the ``status`` diagnostic is their sum).
STATUS_INPUT_REJECTED = 1
STATUS_UPDATE_REJECTED = 2
STATUS_ACTUATOR_LIMITED = 4
STATUS_INVERSION_FALLBACK = 8

#: Runtime parameters besides the model's own (theta_hat), in order.
BASE_PARAMS = ("nn_enabled", "hedging_enabled", "gamma_v", "gamma_w", "k", "v_norm_bound",
               "w_norm_bound", "magnitude_limit", "rate_limit")
#: Diagnostics output, in order.
DIAGNOSTICS = ("v", "v_rm", "v_dc", "v_ad", "v_h", "e", "e_hat", "y_rm", "delta_c_hat",
               "status")


@dataclass(frozen=True)
class ControllerStep:
    """The symbolic controller step and the layouts of its vectors."""

    function: ca.Function
    state_layout: Layout
    param_layout: Layout
    v0: np.ndarray  # initial V (n_mu x n2)
    w0: np.ndarray  # initial W (n2 + 1)
    default_params: np.ndarray
    delay_samples: int

    @property
    def name(self) -> str:
        """Name of the Function (and of the generated C symbol)."""
        return self.function.name()

    def initial_state(self, y0: float = 0.0) -> np.ndarray:
        """State at rest at output y0: reference model at y0, weights (V0, W0)."""
        parts = {name: np.zeros(n) for name, n in self.state_layout.entries}
        parts["x_rm"][0] = y0
        parts["y_hist"][:] = y0
        parts["V"] = self.v0
        parts["W"] = self.w0
        return self.state_layout.join(parts)

    def params(self, **overrides: float) -> np.ndarray:
        """Runtime parameters: the design's defaults with ``overrides`` by name."""
        p = self.default_params.copy()
        slices = self.param_layout.slices()
        for name, value in overrides.items():
            if name not in slices:
                raise KeyError(f"unknown runtime parameter {name!r}")
            p[slices[name]] = value
        return p


def network_sizes(spec: DesignSpec) -> tuple[int, int, int, int]:
    """``(n_v, n_mu, len(v_hist), len(y_hist))`` of the network input (25)."""
    r, n1, m = spec.relative_degree, spec.network.n1, spec.delay_samples
    n_v = n1 - r
    n_mu = 1 + n_v + n1
    return n_v, n_mu, ((n_v - 1) * m + 1 if n_v > 0 else 0), (n1 - 1) * m


def state_layout(spec: DesignSpec) -> Layout:
    """Layout of the controller state."""
    r, n2 = spec.relative_degree, spec.network.n2
    _, n_mu, n_vh, n_yh = network_sizes(spec)
    return Layout((("x_rm", r), ("eta", r - 1), ("E_hat", 2 * r - 1), ("V", n_mu * n2),
                   ("W", n2 + 1), ("v_hist", n_vh), ("y_hist", n_yh), ("delta_c_hat", 1)))


def initial_weights(spec: DesignSpec) -> tuple[np.ndarray, np.ndarray]:
    """``(V0, W0)``: V0 seeded random (breaks the symmetry of the hidden units), W0 = 0."""
    _, n_mu, _, _ = network_sizes(spec)
    rng = np.random.default_rng(spec.network.seed)
    v0 = canonical(spec.network.init_scale * rng.standard_normal((n_mu, spec.network.n2)))
    return v0, np.zeros(spec.network.n2 + 1)


def _all_within(x: ca.SX, bound: float) -> ca.SX:
    """1 when every entry is finite and within +-bound (false for NaN: no fmin/fmax)."""
    ok = ca.SX(1)
    for i in range(x.numel()):
        ok = ca.logic_and(ok, ca.fabs(x[i]) <= bound)
    return ok


def _shift_in(line: ca.SX, sample: ca.SX) -> ca.SX:
    """A delay line advanced by one sample: ``[sample, line[0], ..., line[-2]]``."""
    n = line.numel()
    if n == 0:
        return line
    return ca.vertcat(sample, *[line[i] for i in range(n - 1)])


def clamp(x, lo, hi):
    """``lo <= x <= hi`` by comparisons, so that NaN propagates (fmin/fmax would hide it)."""
    return ca.if_else(x > hi, hi, ca.if_else(x < lo, lo, x))


def safe_divisor(d):
    """``d``, or 1 where it is 0: SX ``if_else`` evaluates both branches, so a quotient
    that a branch discards must still not divide by zero (the C must be free of it)."""
    return ca.if_else(d != 0, d, 1.0)


def norm_bound(x, bound):
    """``x`` scaled onto ``||x||_F <= bound`` when outside (NaN propagates to the guard)."""
    norm = ca.sqrt(ca.sumsqr(x))
    return x * ca.if_else(norm > bound, bound / safe_divisor(norm), 1.0)


def _mu(spec: DesignSpec, y, v_hist, y_hist) -> ca.SX:
    """Network input (25): ``[1, v(k-1), v(k-1-m), ..., y(k), y(k-m), ...]``, normalised."""
    r, n1, m = spec.relative_degree, spec.network.n1, spec.delay_samples
    v_samples = [v_hist[i * m] for i in range(n1 - r)]
    y_samples = [y] + [y_hist[i * m - 1] for i in range(1, n1)]
    return ca.vertcat(1.0, *[s / spec.network.v_scale for s in v_samples],
                      *[s / spec.network.y_scale for s in y_samples])


def build_step(spec: DesignSpec, lin: LinearDesign, model: ApproximateModel) -> ControllerStep:
    """The controller step of ``spec`` as an SX Function named ``<name>_step``."""
    if model.r != spec.relative_degree:
        raise DesignCheckError(f"the approximate model has relative degree {model.r}, "
                               f"the design declares {spec.relative_degree}")
    model.check()
    n_ybar = int(model.ybar.numel())
    s_layout = state_layout(spec)
    p_layout = Layout(tuple((n, 1) for n in BASE_PARAMS + model.theta_names))
    v0, w0 = initial_weights(spec)
    n_mu, n2, ts = v0.shape[0], spec.network.n2, spec.sample_time

    state = ca.SX.sym("state", s_layout.size)
    y = ca.SX.sym("y")
    ybar = ca.SX.sym("ybar", n_ybar)
    y_c = ca.SX.sym("y_c")
    params = ca.SX.sym("params", p_layout.size)
    x = s_layout.split(state)
    p = p_layout.split(params)
    theta = ca.vertcat(*[p[n] for n in model.theta_names])
    v_w = ca.reshape(x["V"], n_mu, n2)
    w_w = x["W"]

    # Reference model (30) and its pseudo-control (13): v_rm = (y_rm^(r) + a . x_rm) / b0.
    rm = lin.reference_model
    x_rm = x["x_rm"]
    f_rm = -ca.mtimes(ca.DM(rm.alpha[None, :]), x_rm) + rm.alpha[0] * y_c
    v_rm = (f_rm + ca.mtimes(ca.DM(lin.a[None, :]), x_rm)) / lin.b0
    # Tracking error and compensator (17).
    e = x_rm[0] - y
    comp = lin.compensator
    eta = x["eta"]
    v_dc = ca.mtimes(ca.DM(comp.c_c), eta) + float(comp.d_c[0, 0]) * e
    # Network (21), (25), (28).
    mu = _mu(spec, y, x["v_hist"], x["y_hist"])
    a_sig = spec.network.activation_potential
    v_ad = p["nn_enabled"] * network.output(v_w, w_w, mu, a_sig)
    # Pseudo-control (11) and approximate inversion (34).
    v = v_rm + v_dc - v_ad
    g_hat = inversion.pseudo_control_map(model, lin.b0, lin.a)
    prev = x["delta_c_hat"]
    if inversion.is_affine(model):
        delta_c, inverted = inversion.invert(g_hat, y, ybar, v, theta, safe_divisor)
    else:
        delta_c, inverted = inversion.newton(g_hat, y, ybar, v, theta, prev,
                                             spec.inversion.newton_iterations,
                                             spec.inversion.tolerance, safe_divisor)
    delta_c = ca.if_else(inverted, delta_c, prev)  # fallback: hold the last command
    # Actuator estimate (rate, then magnitude) and hedge (35).
    step_max = p["rate_limit"] * ts
    delta_c_hat = clamp(clamp(delta_c, prev - step_max, prev + step_max),
                        -p["magnitude_limit"], p["magnitude_limit"])
    v_h = p["hedging_enabled"] * inversion.hedge(g_hat, y, ybar, delta_c, delta_c_hat, theta)
    # Linear updates: reference model with hedge, compensator, observer (20).
    x_rm_next = ca.mtimes(ca.DM(rm.discrete.phi), x_rm) + ca.mtimes(
        ca.DM(rm.discrete.gamma), ca.vertcat(y_c, v_h))
    eta_next = ca.mtimes(ca.DM(comp.discrete.phi), eta) + ca.mtimes(ca.DM(comp.discrete.gamma), e)
    e_hat = x["E_hat"]
    z = ca.vertcat(e, eta)
    e_hat_next = ca.mtimes(ca.DM(lin.observer.phi), e_hat) + ca.mtimes(
        ca.DM(lin.observer.gamma), z)
    # Weight laws (27), one Euler step; frozen when the network is off.
    xi = ca.mtimes(ca.mtimes(e_hat.T, ca.DM(lin.p)), ca.DM(lin.bbar))
    v_dot, w_dot = network.weight_rates(v_w, w_w, mu, xi, ca.DM(v0), ca.DM(w0), p["gamma_v"],
                                        p["gamma_w"], p["k"], a_sig)
    gate = p["nn_enabled"] * ts
    new = {
        "x_rm": x_rm_next, "eta": eta_next, "E_hat": e_hat_next,
        "V": norm_bound(v_w + gate * v_dot, p["v_norm_bound"]),
        "W": norm_bound(w_w + gate * w_dot, p["w_norm_bound"]),
        "v_hist": _shift_in(x["v_hist"], v),
        "y_hist": _shift_in(x["y_hist"], y),
        "delta_c_hat": delta_c_hat,
    }
    state_next = s_layout.join_sx(new)

    # Guard.
    inputs_ok = ca.logic_and(_all_within(ca.vertcat(y, ybar, y_c), INPUT_BOUND),
                             _range_ok(p))
    update_ok = ca.logic_and(_all_within(state_next, STATE_BOUND), _all_within(delta_c, 1e300))
    ok = ca.logic_and(inputs_ok, update_ok)
    status = (STATUS_INPUT_REJECTED * ca.logic_not(inputs_ok)
              + STATUS_UPDATE_REJECTED * ca.logic_and(inputs_ok, ca.logic_not(update_ok))
              + STATUS_ACTUATOR_LIMITED * ca.logic_and(ok, delta_c_hat != delta_c)
              + STATUS_INVERSION_FALLBACK * ca.logic_and(ok, ca.logic_not(inverted)))
    state_out = ca.if_else(ok, state_next, state)
    delta_out = ca.if_else(ok, delta_c, prev)
    diag = ca.vertcat(v, v_rm, v_dc, v_ad, v_h, e, e_hat[0], x_rm[0], delta_c_hat, status)
    diag = ca.if_else(ok, diag, ca.vertcat(ca.DM.zeros(len(DIAGNOSTICS) - 1), status))

    fn = ca.Function(f"{spec.name}_step", [state, y, ybar, y_c, params],
                     [ca.densify(state_out), ca.densify(delta_out), ca.densify(diag)],
                     ["state", "y", "ybar", "y_c", "params"], ["state_next", "delta_c", "diag"])
    defaults = p_layout.join({
        "nn_enabled": 1.0, "hedging_enabled": 1.0,
        "gamma_v": spec.adaptation.gamma_v, "gamma_w": spec.adaptation.gamma_w,
        "k": spec.adaptation.k, "v_norm_bound": spec.adaptation.v_norm_bound,
        "w_norm_bound": spec.adaptation.w_norm_bound,
        "magnitude_limit": spec.actuator.magnitude_limit,
        "rate_limit": spec.actuator.rate_limit,
        **dict(zip(model.theta_names, model.theta_nominal, strict=True)),
    })
    return ControllerStep(fn, s_layout, p_layout, v0, w0, defaults, spec.delay_samples)


def _range_ok(p: dict) -> ca.SX:
    """Runtime parameters finite and in range: flags in [0, 1], gains >= 0, limits > 0."""
    ok = _all_within(ca.vertcat(*p.values()), PARAM_BOUND)
    for flag in ("nn_enabled", "hedging_enabled"):
        ok = ca.logic_and(ok, ca.logic_and(p[flag] >= 0, p[flag] <= 1))
    for gain in ("gamma_v", "gamma_w", "k"):
        ok = ca.logic_and(ok, p[gain] >= 0)
    for limit in ("magnitude_limit", "rate_limit", "v_norm_bound", "w_norm_bound"):
        ok = ca.logic_and(ok, p[limit] > 0)
    return ok
