"""The controller step: one sample of equations (11)-(35) as a CasADi Function.

``step(state, y, ybar, y_c, params) -> (state_next, delta_c, diag)``.

``delta_c`` is the command to send to the actuator: the actuator estimate delta_c_hat
of the state returned, within the magnitude limit always (and within the rate limit of
the last command, except after a reset); the inversion's command (34) before the limits
is the diagnostic ``delta_c_unclipped``.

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

Extensions (docs/extensions.md, off by default): integral action (with its conditional
integration and bound) and a measurement filter in the compensator, the smooth projection
operator on the weight rates, a hedge of the magnitude limit only, and the options of the
weight laws (:mod:`nacgen.controller.adaptation`: anti-windup of the weights, a pause on a
sustained command, the e-modification, the Q-modification, concurrent learning).

Inversion (34): exact when the model is affine in u; otherwise a fixed
number of Newton iterations from the last achievable command. When there is
no inverse (zero control power) or the Newton residual test fails, delta_c
holds that command (status 8); the rest of the state updates as usual.

No division in the generated C divides by zero, not even in a branch that
``if_else`` discards (every divisor goes through :func:`safe_divisor`).

Guard (:mod:`nacgen.controller.guard`): a corrupt incoming state is
re-initialised from the measurement and the safe command is output (status 16);
when an input or runtime parameter is non-finite or out of range, or the
updated state is not finite, the state is left unchanged and delta_c is held at
the last achievable command (status 1 or 2). On a held or reset step the
diagnostics of the update (v, v_rm, v_dc, v_ad, v_h, e) are 0, while ``e_hat``,
``y_rm`` and ``delta_c_hat`` describe the state the step returns. The returned
state equals the incoming one only up to the sign of zeros and the payload of
NaNs (CasADi selects by arithmetic); the generated wrapper
``NAME_controller_step`` and the Python backends return the incoming state bit
for bit when it is held.

The generated C runs the step split (``ControllerStep.update`` and ``finish``) with the
guard's checks and selection of the state in C between them
(:mod:`nacgen.codegen.guard_c`): the same results bit for bit, at a pass of comparisons
and one branch where the Function selects each entry by arithmetic.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from nacgen.controller import adaptation, guard, inversion, linear_parts, network
from nacgen.controller.layout import Layout
from nacgen.design import runtime_parameters
from nacgen.design.linear import LinearDesign, canonical, model_error_estimator
from nacgen.design.spec import LIMITS, DesignSpec, window_samples
from nacgen.errors import DesignCheckError
from nacgen.plant.model import ApproximateModel

#: Options of the step's Function: common-subexpression elimination (the same values,
#: computed once; 4036 -> 3587 operations on the committed r = 3 design).
FUNCTION_OPTIONS = {"cse": True}
#: Runtime parameters besides the model's own estimates, in order: all declared ones; a
#: design has those of its options (:mod:`nacgen.design.runtime_parameters`).
BASE_PARAMS = runtime_parameters.NAMES
#: Diagnostics output, in order.
DIAGNOSTICS = ("v", "v_rm", "v_dc", "v_ad", "v_h", "e", "e_hat", "y_rm", "delta_c_hat",
               "delta_c_unclipped", "status")
#: What each diagnostic is.
DIAGNOSTIC_MEANINGS = {
    "v": "pseudo-control v = v_rm + v_dc - v_ad (11)",
    "v_rm": "the reference model's pseudo-control (30)",
    "v_dc": "the linear compensator's output (17)",
    "v_ad": "the network's output (21), (28)",
    "v_h": "the hedge signal (35)",
    "e": "tracking error y_rm - y",
    "e_hat": "the observer's estimate of the tracking error (19)",
    "y_rm": "the reference model's output (30)",
    "delta_c_hat": "the actuator estimate: the command within the limits (35)",
    "delta_c_unclipped": "the inversion's command (34) before the actuator's limits",
    "status": "status word, the sum of the bits that apply (Status)",
}
#: What each segment of the controller state is (:func:`state_layout`).
STATE_MEANINGS = {
    "x_rm": "the reference model's state (30)",
    "eta": "the linear compensator's state (17)",
    "E_hat": "the observer's estimate of the error state E (19)",
    "V": "the network's input weights (21), updated by (27)",
    "W": "the network's output weights with the bias (26), updated by (27)",
    "v_hist": "the delayed samples of v in the network's input (8), (25)",
    "y_hist": "the delayed samples of y in the network's input (8), (25)",
    "ybar_hist": "the delayed samples of the further measured outputs in the network's "
                 "input (25)",
    "command_prev": "the previous command (the weight laws' hold-time option)",
    "hold_timer": "the time since the command last changed (the hold-time option)",
    "q_sigma": "the window of sigma_bar samples of the Q-modification option",
    "q_delta": "the window of model-error samples of the Q-modification option",
    "cl_mu": "the stored network inputs of concurrent learning",
    "cl_delta": "the stored model errors of concurrent learning",
    "cl_count": "the number of points concurrent learning has stored",
    "delta_c_hat": "the actuator estimate: the last command within the limits (35)",
}
#: Where the status word sits in the diagnostics vector.
STATUS_INDEX = DIAGNOSTICS.index("status")
#: Outputs ``aux`` of the split step's update (``ControllerStep.update``), in order: the
#: diagnostics before the guard, the inversion's success, the guard's checks of the
#: parameters and inputs, the magnitude limit.
AUX = (*DIAGNOSTICS[:-1], "inverted", "params_ok", "inputs_ok", "magnitude_limit")
#: Inputs ``checks`` of the split step's finish: the state intact, the updated state's
#: 1-norm within STATE_BOUND (the checks the generated C makes).
CHECKS = ("intact", "norm_ok")
#: Inputs ``returned`` of the finish: the first entries of these segments of the state
#: returned (after the C's selection).
RETURNED = ("E_hat", "x_rm", "delta_c_hat")


@dataclass(frozen=True)
class ControllerStep:
    """The symbolic controller step and the layouts of its vectors.

    Attributes
    ----------
    function : casadi.Function
        ``<name>_step(state, y, ybar, y_c, params) -> (state_next, delta_c, diag)``.
    initial : casadi.Function
        ``<name>_initial_state(y) -> state``: the state at rest at output y, which
        :meth:`initial_state` computes in numpy and the step uses for a reset.
    state_layout, param_layout : Layout
    v0, w0 : ndarray
        Initial weights V0 (n_mu x n2) and W0 (n2 + 1).
    default_params : ndarray
    delay_samples : int
    safe_command : float
        The command output after a state reset (the initial delta_c_hat).
    update, finish : casadi.Function
        The step split for the generated C, whose guard checks and selects the state
        (one pass of comparisons, a branch): ``<name>_step_update(state, y, ybar, y_c,
        params) -> (state_next, aux)`` the update before the guard's selection (:data:`AUX`),
        and ``<name>_step_finish(aux, checks, returned) -> (delta_c, diag)`` (:data:`CHECKS`,
        :data:`RETURNED`), with ``function``'s arithmetic.
    """

    function: ca.Function
    initial: ca.Function
    state_layout: Layout
    param_layout: Layout
    v0: np.ndarray
    w0: np.ndarray
    default_params: np.ndarray
    delay_samples: int
    safe_command: float
    update: ca.Function
    finish: ca.Function

    @property
    def name(self) -> str:
        """Name of the Function (and of the generated C symbol)."""
        return self.function.name()

    def initial_state(self, y0: float = 0.0) -> np.ndarray:
        """State at rest at output y0: reference model at y0, weights (V0, W0), the safe
        command as actuator estimate."""
        parts = {name: np.zeros(n) for name, n in self.state_layout.entries}
        parts["x_rm"][0] = y0
        parts["y_hist"][:] = y0
        parts["V"] = self.v0
        parts["W"] = self.w0
        parts["delta_c_hat"][0] = self.safe_command
        if "command_prev" in parts:
            parts["command_prev"][0] = y0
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


def network_sizes(spec: DesignSpec, n_ybar: int = 0) -> tuple[int, int, int, int]:
    """``(n_v, n_mu, len(v_hist), len(y_hist))`` of the network input (25).

    ``n_mu`` counts the ``network.ybar_samples`` samples of each of the ``n_ybar``
    further measured outputs too (0 by default: (25) has none).
    """
    r, n1, m = spec.relative_degree, spec.network.n1, spec.delay_samples
    n_v = n1 - r
    n_mu = 1 + n_v + n1 + spec.network.ybar_samples * n_ybar
    return n_v, n_mu, ((n_v - 1) * m + 1 if n_v > 0 else 0), (n1 - 1) * m


def ybar_history(spec: DesignSpec, n_ybar: int) -> int:
    """Length of the ybar delay line: ``(ybar_samples - 1) * d`` samples of ``n_ybar`` each."""
    samples = spec.network.ybar_samples
    return (samples - 1) * spec.delay_samples * n_ybar if samples > 1 and n_ybar else 0


def q_samples(spec: DesignSpec) -> int:
    """Samples N of the Q-modification's window (0: off)."""
    return window_samples(spec.adaptation.q_window, spec.sample_time) or 0


def cl_spacing_samples(spec: DesignSpec) -> int:
    """Samples between the recorded points of concurrent learning (0: the Q window's)."""
    spacing = window_samples(spec.adaptation.cl_spacing, spec.sample_time)
    return spacing or q_samples(spec)


def option_segments(spec: DesignSpec, n_mu: int) -> list[tuple[str, int]]:
    """The state of the weight laws' options: the previous command and the hold timer; the
    Q window (N samples of sigma_bar and of the model error); the stack of concurrent
    learning (p points of mu and of the model error) and its counter."""
    ad, n2 = spec.adaptation, spec.network.n2
    out = []
    if ad.hold_time > 0:
        out += [("command_prev", 1), ("hold_timer", 1)]
    if q_samples(spec):
        out += [("q_sigma", q_samples(spec) * (n2 + 1)), ("q_delta", q_samples(spec))]
    if ad.cl_points:
        out += [("cl_mu", ad.cl_points * n_mu), ("cl_delta", ad.cl_points), ("cl_count", 1)]
    return out


def state_layout(spec: DesignSpec, n_ybar: int = 0) -> Layout:
    """Layout of the controller state (a ``ybar_hist`` segment and the options' state only
    when they are needed; the actuator estimate last)."""
    r, n2 = spec.relative_degree, spec.network.n2
    n_eta = r - 1 + spec.compensator.extra_states
    _, n_mu, n_vh, n_yh = network_sizes(spec, n_ybar)
    entries = [("x_rm", r), ("eta", n_eta), ("E_hat", r + n_eta), ("V", n_mu * n2),
               ("W", n2 + 1), ("v_hist", n_vh), ("y_hist", n_yh)]
    if ybar_history(spec, n_ybar):
        entries.append(("ybar_hist", ybar_history(spec, n_ybar)))
    return Layout((*entries, *option_segments(spec, n_mu), ("delta_c_hat", 1)))


def initial_weights(spec: DesignSpec, n_ybar: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``(V0, W0)``: V0 seeded random (breaks the symmetry of the hidden units), W0 = 0."""
    _, n_mu, _, _ = network_sizes(spec, n_ybar)
    rng = np.random.default_rng(spec.network.seed)
    v0 = canonical(spec.network.init_scale * rng.standard_normal((n_mu, spec.network.n2)))
    return v0, np.zeros(spec.network.n2 + 1)


def rest_state(layout: Layout, y, v0: np.ndarray, w0: np.ndarray, safe_command: float
               ) -> ca.SX:
    """The state at rest at output y (an SX expression of y), as ``initial_state(y)``."""
    parts = {name: ca.DM.zeros(n) for name, n in layout.entries}
    parts["x_rm"] = ca.vertcat(y, ca.DM.zeros(layout.slices()["x_rm"].stop - 1))
    parts["y_hist"] = ca.repmat(y, parts["y_hist"].numel(), 1)
    parts["V"], parts["W"] = ca.DM(v0), ca.DM(w0)
    parts["delta_c_hat"] = ca.DM(safe_command)
    if "command_prev" in parts:
        parts["command_prev"] = y
    return layout.join_sx(parts)


@dataclass(frozen=True)
class _Inputs:
    """The step's symbolic inputs, and the state and parameters split by their layouts."""

    state: ca.SX
    y: ca.SX
    ybar: ca.SX
    y_c: ca.SX
    params: ca.SX
    x: dict
    p: dict

    @property
    def all(self) -> list[ca.SX]:
        """``[state, y, ybar, y_c, params]``: the step Function's inputs, in order."""
        return [self.state, self.y, self.ybar, self.y_c, self.params]


#: The names of the step Function's inputs (:attr:`_Inputs.all`).
INPUT_NAMES = ["state", "y", "ybar", "y_c", "params"]


def build_step(spec: DesignSpec, lin: LinearDesign, model: ApproximateModel) -> ControllerStep:
    """The controller step of ``spec`` as an SX Function named ``<name>_step``.

    One sample of the paper's loop, in this order: reference model and its
    pseudo-control (30)/(13), tracking error and compensator (17), network input
    (25) and output (21)/(28), pseudo-control (11), approximate inversion (34),
    actuator estimate and hedge (35), linear updates with the observer (19)-(20),
    weight laws (27) (:func:`_sample`), then the guard (:func:`_guarded`). For the
    generated C the step is also split around the guard's selection of the state
    (:func:`_split`), which the C does itself.
    """
    if model.r != spec.relative_degree:
        raise DesignCheckError(f"the approximate model has relative degree {model.r}, "
                               f"the design declares {spec.relative_degree}")
    model.check()
    n_ybar = int(model.ybar.numel())
    s_layout = state_layout(spec, n_ybar)
    p_layout = Layout(tuple((n, 1) for n in runtime_parameters.names(spec)
                            + model.parameter_names))
    v0, w0 = initial_weights(spec, n_ybar)
    if v0.size + w0.size > LIMITS["weights"]:
        raise DesignCheckError(f"network: {v0.size + w0.size} weights (with the ybar samples) "
                               f"exceed the limit {LIMITS['weights']}")
    state = ca.SX.sym("state", s_layout.size)
    params = ca.SX.sym("params", p_layout.size)
    inputs = _Inputs(state, ca.SX.sym("y"), ca.SX.sym("ybar", n_ybar), ca.SX.sym("y_c"),
                     params, s_layout.split(state), p_layout.split(params))
    state_next, update = _sample(spec, lin, model, inputs, v0, w0, s_layout)
    state_out, delta_out, diag = _guarded(spec, inputs, s_layout, state_next, update, v0, w0)
    fn = ca.Function(f"{spec.name}_step", inputs.all,
                     [ca.densify(state_out), ca.densify(delta_out), ca.densify(diag)],
                     INPUT_NAMES, ["state_next", "delta_c", "diag"], FUNCTION_OPTIONS)
    update_fn, finish_fn = _split(spec, inputs, state_next, update)
    y0 = ca.SX.sym("y")
    safe = spec.actuator.safe_command
    initial = ca.Function(f"{spec.name}_initial_state", [y0],
                          [ca.densify(rest_state(s_layout, y0, v0, w0, safe))], ["y"],
                          ["state"])
    return ControllerStep(fn, initial, s_layout, p_layout, v0, w0,
                          default_params(spec, model, p_layout), spec.delay_samples, safe,
                          update_fn, finish_fn)


def _sample(spec: DesignSpec, lin: LinearDesign, model: ApproximateModel, inputs: _Inputs,
            v0: np.ndarray, w0: np.ndarray, s_layout: Layout) -> tuple[ca.SX, dict]:
    """``(state_next, update)``: one sample of the loop before the guard, (11)-(35).

    ``update`` holds the pseudo-controls, errors and command of the sample (the
    diagnostics but the status, and ``inverted``)."""
    x, p, y, ybar, y_c = inputs.x, inputs.p, inputs.y, inputs.ybar, inputs.y_c
    n_ybar = int(ybar.numel())
    n_mu, n2, ts = v0.shape[0], spec.network.n2, spec.sample_time
    p_hat = ca.vertcat(*[p[n] for n in model.parameter_names])
    v_w = ca.reshape(x["V"], n_mu, n2)
    w_w = x["W"]
    rm, comp, net = lin.reference_model, lin.compensator, spec.network

    x_rm = x["x_rm"]
    v_rm = linear_parts.reference_model_pseudo_control(rm, lin, x_rm, y_c)
    e = x_rm[0] - y
    eta = x["eta"]
    v_dc = linear_parts.compensator_output(comp, eta, e)
    mu = network.network_input(y, x["v_hist"], x["y_hist"], spec.relative_degree, net.n1,
                               spec.delay_samples, net.y_scale, net.v_scale)
    if net.ybar_samples and n_ybar:
        mu = ca.vertcat(mu, network.ybar_input(ybar, x.get("ybar_hist", ca.SX(0, 1)),
                                               net.ybar_samples, spec.delay_samples,
                                               net.ybar_scale))
    v_ad = p["nn_enabled"] * network.output(v_w, w_w, mu, net.activation_potential)
    v = v_rm + v_dc - v_ad
    g_hat = inversion.pseudo_control_map(model, lin.b0, lin.a)
    prev = x["delta_c_hat"]
    delta_c, inverted = inversion.approximate_inversion(
        model, g_hat, y, ybar, v, p_hat, prev, spec.inversion.newton_iterations,
        spec.inversion.tolerance, p["magnitude_limit"], spec.inversion.fallback)
    delta_c_hat = inversion.actuator_estimate(delta_c, prev, p["rate_limit"],
                                              p["magnitude_limit"], ts)
    hedged = delta_c_hat
    if spec.actuator.hedge == "magnitude":
        hedged = guard.clamp(delta_c, -p["magnitude_limit"], p["magnitude_limit"])
    v_h = p["hedging_enabled"] * inversion.hedge(g_hat, y, ybar, delta_c, hedged, p_hat)
    e_hat = x["E_hat"]
    limited = None
    if spec.adaptation.limited != "none" or spec.compensator.integral_freeze:
        limited = adaptation.weights_limited(delta_c, hedged, p["nn_enabled"])
    v_next, w_next, options_next = weights_next(spec, lin, x, p, mu, y_c, e, v_ad, limited,
                                                v0, w0)
    eta_next = linear_parts.compensator_update(comp, eta, e)
    if spec.compensator.integral_freeze or spec.compensator.integral_bound > 0:
        eta_next = linear_parts.integrator_update(
            eta_next, eta, limited if spec.compensator.integral_freeze else None,
            p["integral_bound"] if spec.compensator.integral_bound > 0 else None)
    state_next = s_layout.join_sx({
        "x_rm": linear_parts.reference_model_update(rm, x_rm, y_c, v_h),
        "eta": eta_next,
        "E_hat": linear_parts.observer_update(lin, e_hat, e, eta),
        "V": v_next, "W": w_next,
        "v_hist": network.shift_in(x["v_hist"], v),
        "y_hist": network.shift_in(x["y_hist"], y),
        **({"ybar_hist": network.shift_in(x["ybar_hist"], ybar)} if "ybar_hist" in x else {}),
        **options_next,
        "delta_c_hat": delta_c_hat,
    })
    update = {"v": v, "v_rm": v_rm, "v_dc": v_dc, "v_ad": v_ad, "v_h": v_h, "e": e,
              "e_hat": e_hat[0], "y_rm": x_rm[0], "delta_c_hat": delta_c_hat,
              "delta_c_unclipped": delta_c, "inverted": inverted}
    return state_next, update


def _guarded(spec: DesignSpec, inputs: _Inputs, s_layout: Layout, state_next: ca.SX,
             update: dict, v0: np.ndarray, w0: np.ndarray) -> tuple[ca.SX, ca.SX, ca.SX]:
    """``(state_out, delta_c, diag)``: the guard's selection of the state (the update,
    the held state or the rest state) and the outputs (:func:`guarded_outputs`).

    Completes ``update`` with the parameter and input checks (:data:`AUX`)."""
    x, p = inputs.x, inputs.p
    params_ok = guard.parameters_in_range(p)
    intact = guard.state_intact(x, p, params_ok)
    inputs_ok = guard.inputs_ok(inputs.y, inputs.ybar, inputs.y_c, params_ok)
    norm_ok = guard.norm_ok(state_next)
    safe = spec.actuator.safe_command
    y_rest = ca.if_else(guard.all_within(inputs.y, guard.INPUT_BOUND), inputs.y, 0.0)
    reset = rest_state(s_layout, y_rest, v0, w0, safe)
    ok = ca.logic_and(ca.logic_and(intact, inputs_ok),
                      guard.update_ok(norm_ok, update["delta_c_unclipped"]))
    held = ca.if_else(ok, state_next, inputs.state)
    state_out = ca.if_else(intact, held, reset)
    returned = s_layout.split(state_out)
    update.update({"params_ok": params_ok, "inputs_ok": inputs_ok,
                   "magnitude_limit": p["magnitude_limit"]})
    delta_out, diag = guarded_outputs(update, intact, norm_ok, [returned[n][0] for n in RETURNED],
                                      spec.actuator.magnitude_limit)
    return state_out, delta_out, diag


def _split(spec: DesignSpec, inputs: _Inputs, state_next: ca.SX, update: dict
           ) -> tuple[ca.Function, ca.Function]:
    """The split of the step for the generated C (its guard selects the state in C):
    ``NAME_step_update`` (the update without the selection of the state) and
    ``NAME_step_finish`` (the outputs once the C has checked the state)."""
    aux = ca.vertcat(*(update[n] for n in AUX))
    update_fn = ca.Function(f"{spec.name}_step_update", inputs.all,
                            [ca.densify(state_next), ca.densify(aux)], INPUT_NAMES,
                            ["state_next", "aux"], FUNCTION_OPTIONS)
    aux_in, checks, back = (ca.SX.sym(n, k) for n, k in (("aux", len(AUX)),
                                                          ("checks", len(CHECKS)),
                                                          ("returned", len(RETURNED))))
    finish_out = guarded_outputs(dict(zip(AUX, ca.vertsplit(aux_in), strict=True)), checks[0],
                                 checks[1], ca.vertsplit(back), spec.actuator.magnitude_limit)
    finish_fn = ca.Function(f"{spec.name}_step_finish", [aux_in, checks, back],
                            [ca.densify(out) for out in finish_out],
                            ["aux", "checks", "returned"], ["delta_c", "diag"],
                            FUNCTION_OPTIONS)
    return update_fn, finish_fn


def guarded_outputs(update: dict, intact, norm_ok, returned: list, design_limit: float
                    ) -> tuple[ca.SX, ca.SX]:
    """``(delta_c, diag)`` of the step from its update (:data:`AUX`), the checks of the state
    (``intact``, ``norm_ok``) and the entries :data:`RETURNED` of the state returned.

    One expression for the whole step and for its split (``finish``), so that the two
    compute the same thing."""
    u = update
    delta_c = u["delta_c_unclipped"]
    inputs_ok = u["inputs_ok"]
    update_ok = guard.update_ok(norm_ok, delta_c)
    ok = ca.logic_and(ca.logic_and(intact, inputs_ok), update_ok)
    status = guard.status_word(intact, inputs_ok, update_ok, ok, u["delta_c_hat"] != delta_c,
                               u["inverted"])
    e_hat, y_rm, command = returned
    # The command sent: the actuator estimate of the state returned (the new one, the held
    # one or the safe command), clipped to the magnitude limit whatever the state.
    limit = guard.command_limit(u["magnitude_limit"], design_limit)
    delta_out = guard.clamp(command, -limit, limit)
    diag = ca.vertcat(*(u[n] for n in DIAGNOSTICS[:-1]), status)
    diag = ca.if_else(ok, diag, ca.vertcat(ca.DM.zeros(DIAGNOSTICS.index("e_hat")), e_hat,
                                           y_rm, command, command, status))
    return delta_out, diag


def weights_next(spec: DesignSpec, lin: LinearDesign, x: dict, p: dict, mu, y_c, e, v_ad,
                 limited, v0: np.ndarray, w0: np.ndarray) -> tuple[ca.SX, ca.SX, dict]:
    """(V, W) after the weight laws (27) with the design's options, and the options' state.

    The training terms (those with xi, and the Q and CL fits) are multiplied by the gate:
    the hold pause's, and 0 while ``limited`` with anti-windup; the damping ``k (W - W0)``
    (``k |xi|`` with the e-modification, times ``1 + limited_leak`` while limited with
    ``"leak"``) is not. The Q and CL fits enter the law of W only (docs/extensions.md).
    """
    ad, net, ts = spec.adaptation, spec.network, spec.sample_time
    a = net.activation_potential
    v_w = ca.reshape(x["V"], v0.shape[0], net.n2)
    w_w = x["W"]
    xi = linear_parts.training_signal(lin, x["E_hat"])
    state, gate = {}, None
    if ad.hold_time > 0:
        timer = adaptation.hold_timer(x["hold_timer"][0], x["command_prev"][0], y_c,
                                      p["hold_time"], p["hold_ramp"], ts)
        state.update(command_prev=y_c, hold_timer=timer)
        gate = adaptation.hold_gate(timer, p["hold_time"], p["hold_ramp"])
    if ad.limited != "none":  # arithmetic, not if_else: CasADi would push a select into
        stop = 1.0 - limited  # every product of the gate (one per weight)
        gate = stop if gate is None else stop * gate
    k = adaptation.damping(p["k"], xi, ad.damping, limited if ad.limited == "leak" else None,
                           p.get("limited_leak"))
    v_dot, w_dot = network.weight_rates(v_w, w_w, mu, xi if gate is None else gate * xi,
                                        ca.DM(v0), ca.DM(w0), p["gamma_v"], p["gamma_w"], k, a)
    fits = []
    if q_samples(spec):
        n_sigma = net.n2 + 1
        sigma_bar, _ = network.hidden(v_w, mu, a)
        delta_hat = adaptation.model_error_sample(model_error_estimator(lin), e, x["eta"],
                                                  x["E_hat"], lin.cbar, v_ad)
        s, d = adaptation.window_sums(x["q_sigma"], x["q_delta"], n_sigma, ts)
        fits.append(p["gamma_q"] * adaptation.q_fit_rate(w_w, s, d))
        state.update(q_sigma=network.shift_in(x["q_sigma"], sigma_bar),
                     q_delta=network.shift_in(x["q_delta"], delta_hat))
    if ad.cl_points:
        full = adaptation.window_full(x["q_sigma"], net.n2 + 1)
        mean = ca.sum1(x["q_delta"]) / q_samples(spec)
        cl_mu, cl_delta, count = adaptation.cl_record(x["cl_mu"], x["cl_delta"],
                                                      x["cl_count"][0], mu, mean,
                                                      cl_spacing_samples(spec), full)
        fits.append(p["gamma_cl"] * adaptation.cl_rate(v_w, w_w, x["cl_mu"], x["cl_delta"], a))
        state.update(cl_mu=cl_mu, cl_delta=cl_delta, cl_count=count)
    if fits:
        fit = fits[0] if len(fits) == 1 else fits[0] + fits[1]
        w_dot = w_dot - p["gamma_w"] * (fit if gate is None else gate * fit)
    if ad.projection == "smooth":
        eps = ad.projection_tolerance
        v_dot = network.smooth_projection(v_w, v_dot, p["v_norm_bound"], eps)
        w_dot = network.smooth_projection(w_w, w_dot, p["w_norm_bound"], eps)
    v_next, w_next = network.weight_update(v_w, w_w, v_dot, w_dot, p["nn_enabled"] * ts,
                                           p["v_norm_bound"], p["w_norm_bound"])
    return v_next, w_next, state


def default_params(spec: DesignSpec, model: ApproximateModel, layout: Layout) -> np.ndarray:
    """The runtime parameters' defaults: the design file's values and the model's nominal."""
    return layout.join({**runtime_parameters.defaults(spec),
                        **dict(zip(model.parameter_names, model.parameter_nominal, strict=True))})
