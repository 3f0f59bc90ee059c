"""The per-step oracle (nacgen/verify/oracle.py, numpy, written from the documented equations)
against the symbolic and the compiled step, for every committed design and the variants
that reach the other branches (helpers.VARIANTS): r = 1, 2, 3; exact inversion and Newton
with its "best" and "hold" fallbacks; ybar samples in mu; integral action, measurement
filter, smooth projection and magnitude-only hedge; the options of the weight laws
(anti-windup, the hold pause, e-, Q-modification, concurrent learning) and of integral
action (conditional integration, the bound).

The inputs are random states and parameters, states whose actuator estimate sits at and
beyond the magnitude limit, unsaturated samples, zero control power, fractional flags,
large demands, the options' samples (held commands, timers at the ramp's ends, full Q
windows, CL points due), and a few rejected and reset samples. A failure names the output (state
segment, diagnostic or delta_c) and the kind of input where the step and the oracle part.
"""

from __future__ import annotations

import numpy as np
import pytest

from nacgen.pipeline import PreparedDesign
from nacgen.verify import oracle
from nacgen.verify.oracle import OracleStep
from tests.helpers import DESIGNS, VARIANTS, fresh_compiled, random_inputs, variant

#: Every design the oracle is compared on: the committed ones and the variants.
ALL = (*sorted(DESIGNS), *VARIANTS)
#: Relative and absolute tolerance of the comparison.
RTOL, ATOL = 1e-12, 1e-14
#: Random samples per design (other kinds add about as many again).
N_RANDOM = 200
#: Samples whose actuator estimate is next to the command (neither limit clips it).
N_UNSATURATED = 24
#: Samples that reach the options' branches (in designs that have options).
N_OPTIONS = 60


@pytest.fixture(scope="module", params=ALL)
def case(request):
    """A design, its oracle and its inputs: ``(name, prepared, oracle, cases)``."""
    design = variant(request.param)
    ref = OracleStep(design)
    return request.param, design, ref, Cases.of(design, ref)


class Cases:
    """Inputs of the step, one column per sample, and the kind of each sample."""

    def __init__(self, states: np.ndarray, y: np.ndarray, ybar: np.ndarray, y_c: np.ndarray,
                 params: np.ndarray, kinds: list[str]):
        self.states, self.y, self.ybar, self.y_c, self.params = states, y, ybar, y_c, params
        self.kinds = kinds

    @property
    def n(self) -> int:
        """Number of samples."""
        return self.y.size

    def column(self, i: int) -> tuple:
        """The inputs of sample i: ``(state, y, ybar, y_c, params)``."""
        return (self.states[:, i], self.y[i], self.ybar[:, i], self.y_c[i],
                self.params[:, i])

    def add(self, kind: str, state: np.ndarray, y: float, ybar: np.ndarray, y_c: float,
            params: np.ndarray) -> None:
        """Append one sample."""
        self.states = np.column_stack([self.states, state])
        self.y, self.y_c = np.append(self.y, y), np.append(self.y_c, y_c)
        self.ybar = np.column_stack([self.ybar, np.reshape(ybar, (-1, 1))])
        self.params = np.column_stack([self.params, params])
        self.kinds.append(kind)

    @classmethod
    def of(cls, design: PreparedDesign, ref: OracleStep, seed: int = 3) -> Cases:
        """The inputs of every kind for ``design``."""
        step = design.step
        states, y, ybar, y_c, params = random_inputs(step, N_RANDOM, seed)
        cases = cls(states, y, ybar, y_c, params, ["random"] * N_RANDOM)
        rng = np.random.default_rng(seed)
        sl, pl = ref.sl, ref.p
        for i in range(N_RANDOM // 2):
            base = list(cases.column(i))
            kind, state, params = _perturbed(i, base[0].copy(), base[4].copy(), ref, rng)
            base[0], base[4] = state, params
            if kind == "large demand":
                base[3] = rng.choice([-1.0, 1.0]) * rng.uniform(3.0, 30.0)
            cases.add(kind, *base)
        for i in range(N_UNSATURATED):  # the estimate next to the command, inside the limit
            base = [np.copy(v) for v in cases.column(i)]
            root = _root(ref, base)
            base[4][pl["magnitude_limit"]] = max(base[4][pl["magnitude_limit"]], 2 * abs(root))
            base[0][sl["delta_c_hat"]] = root + 1e-3 * base[4][pl["rate_limit"]] \
                * design.spec.sample_time * rng.uniform(-1, 1)
            cases.add("unsaturated", *base)
        if any(name in sl for name in OPTION_STATE) or any(name in pl for name in
                                                           OPTION_RANGES):
            for i in range(N_OPTIONS):
                base = [np.copy(v) for v in cases.column(i)]
                cases.add(_with_options(i, base, ref, rng), *base)
        for kind, mutate in _HELD.items():
            base = list(cases.column(0))
            cases.add(kind, *mutate(base, ref))
        return cases


#: The options' state segments (docs/extensions.md) and the ranges their parameters are
#: drawn from in the options' samples.
OPTION_STATE = ("command_prev", "hold_timer", "q_sigma", "q_delta", "cl_mu", "cl_delta",
                "cl_count")
OPTION_RANGES = {"limited_leak": (0.0, 20.0), "hold_time": (0.05, 3.0),
                 "hold_ramp": (0.01, 2.0), "gamma_q": (0.0, 50.0), "gamma_cl": (0.0, 50.0),
                 "integral_bound": (0.01, 1.0)}


def _with_options(i: int, base: list, ref: OracleStep, rng: np.random.Generator) -> str:
    """A sample that reaches the options' branches (changed in place), and its kind: the
    options' parameters drawn; a held command with the timer anywhere from 0 to beyond the
    ramp's end (or a changed command); the Q window full (or not) with the CL counter due."""
    state, params = base[0], base[4]
    sl, pl = ref.sl, ref.p
    for name, (lo, hi) in OPTION_RANGES.items():
        if name in pl:
            params[pl[name]] = rng.uniform(lo, hi)
    kind = "options"
    if "command_prev" in sl:
        top = params[pl["hold_time"]] + params[pl["hold_ramp"]]
        held = i % 4 != 0
        state[sl["command_prev"]] = base[3] if held else base[3] + 0.01
        state[sl["hold_timer"]] = [0.0, top - 0.5 * ref.spec.sample_time, top,
                                   rng.uniform(0.0, 1.2 * top)][i % 4]
        kind += ", held command" if held else ", changed command"
    if "q_sigma" in sl:
        full = i % 2 == 0
        state[sl["q_sigma"]][::ref.n2 + 1] = 1.0 if full else 0.0
        kind += ", full Q window" if full else ", Q window filling"
    if "cl_count" in sl:
        state[sl["cl_count"]] = ref.cl_spacing - 1 if i % 3 else 0.0
        state[sl["cl_mu"]][::ref.n_mu] = rng.integers(0, 2, ref.spec.adaptation.cl_points)
    return kind


def _root(ref: OracleStep, base: list) -> float:
    """The command that delivers the sample's pseudo-control (Newton run to convergence)."""
    _, _, diag = ref.step(*base)
    if ref.affine:  # the inversion's command, before the limits
        return diag[oracle.DIAGNOSTICS.index("delta_c_unclipped")]
    state, y, ybar, _, params = base
    u = state[ref.sl["delta_c_hat"]][0]
    for _ in range(10):
        u, _ = ref.newton(y, ybar, diag[0], params[ref.theta], u)
    return u


def _perturbed(i: int, state: np.ndarray, params: np.ndarray, ref: OracleStep,
               rng: np.random.Generator) -> tuple[str, np.ndarray, np.ndarray]:
    """A random sample turned into one of the edge kinds (by ``i``)."""
    sl, pl = ref.sl, ref.p
    limit = params[pl["magnitude_limit"]]
    kinds = ["at the limit", "at the integrity bound", "beyond the integrity bound",
             "no control power", "weak control power", "fractional flags", "large demand"]
    kind = kinds[i % len(kinds)]
    sign = 1.0 if i % 2 else -1.0
    if kind == "at the limit":
        state[sl["delta_c_hat"]] = sign * limit
    elif kind == "at the integrity bound":
        state[sl["delta_c_hat"]] = sign * oracle.SLACK * limit
    elif kind == "beyond the integrity bound":
        state[sl["delta_c_hat"]] = sign * np.nextafter(oracle.SLACK * limit, np.inf)
    elif kind == "no control power":  # each estimate of the model zero in turn
        names = [ref.parameter_names[i] for i in ref.theta]
        params[pl[names[(i // len(kinds)) % len(names)]]] = 0.0
    elif kind == "weak control power":  # the estimates scaled down: Newton converges slowly
        names = [ref.parameter_names[i] for i in ref.theta]
        for name in names:
            params[pl[name]] *= 10.0 ** -rng.uniform(0.0, 7.0)
    elif kind == "fractional flags":
        for flag in ("nn_enabled", "hedging_enabled"):
            params[pl[flag]] = rng.uniform(0.0, 1.0)
    return kind, state, params


def _nan_measurement(base: list, ref: OracleStep) -> list:
    base[1] = np.nan
    return base


def _diverging_update(base: list, ref: OracleStep) -> list:
    state, params = base[0].copy(), base[4].copy()
    state[ref.sl["E_hat"]] = 1e10
    for name in ("gamma_v", "gamma_w", "v_norm_bound", "w_norm_bound"):
        params[ref.p[name]] = 1e12
    params[ref.p["nn_enabled"]] = 1.0
    for name in ("magnitude_limit", "rate_limit"):  # not limited: anti-windup would stop it
        params[ref.p[name]] = 1e6
    return [state, base[1], base[2], base[3], params]


def _corrupt_weight(base: list, ref: OracleStep) -> list:
    state = base[0].copy()
    state[ref.sl["W"].start] = np.nan
    return [state, *base[1:]]


#: Samples the guard holds or resets: kind -> change of a random sample.
_HELD = {"rejected input": _nan_measurement, "rejected update": _diverging_update,
         "corrupt state": _corrupt_weight}


def _names(ref: OracleStep) -> list[list[str]]:
    """The name of every output entry: state segments, delta_c, diagnostics."""
    state = [name for name, n in ref.segments for _ in range(n)]
    return [state, ["delta_c"], list(oracle.DIAGNOSTICS)]


#: Outputs in the order the sample forms them: the first that differs is nearest the cause.
ORDER = ("v_rm", "e", "v_dc", "v_ad", "v", "delta_c", "delta_c_hat", "v_h", "x_rm", "eta",
         "E_hat", "V", "W", "v_hist", "y_hist", "ybar_hist", "status")


def mismatches(ref: OracleStep, cases: Cases, expected: list, actual: list, what: str
               ) -> list[str]:
    """One line per named output that differs beyond the tolerance, the earliest first."""
    lines = []
    for output, names, exp, act in zip(("state_next", "delta_c", "diag"), _names(ref),
                                       expected, actual, strict=True):
        exp, act = np.atleast_2d(exp), np.atleast_2d(act)
        both_nan = np.isnan(exp) & np.isnan(act)
        bad = ~both_nan & ~(np.abs(act - exp) <= RTOL * np.abs(exp) + ATOL)
        for name in dict.fromkeys(names):
            rows = [k for k, n in enumerate(names) if n == name]
            samples = np.flatnonzero(bad[rows].any(axis=0))
            if samples.size:
                i = samples[0]
                k = rows[int(np.argmax(bad[rows, i]))]
                kinds = sorted({cases.kinds[j] for j in samples})
                lines.append((name, f"{what}: {output}[{name}] differs in {samples.size} of "
                              f"{cases.n} samples ({', '.join(kinds)}); e.g. sample {i} "
                              f"({cases.kinds[i]}): step {float(act[k, i])!r}, oracle "
                              f"{float(exp[k, i])!r}"))
    rank = {name: i for i, name in enumerate(ORDER)}
    return [line for _, line in sorted(lines, key=lambda x: rank.get(x[0], len(ORDER)))]


def oracle_outputs(ref: OracleStep, cases: Cases) -> list[np.ndarray]:
    """The oracle's ``(state_next, delta_c, diag)`` of every sample, one column each."""
    outs = [ref.step(*cases.column(i)) for i in range(cases.n)]
    return [np.column_stack([o[j] for o in outs]) for j in range(3)]


@pytest.fixture(scope="module")
def expected(case):
    """The oracle's outputs of the module's current design."""
    _, _, ref, cases = case
    return oracle_outputs(ref, cases)


def test_layouts_are_the_documented_ones(case):
    """State and parameter layouts, V0, W0 and the rest state, as documented."""
    name, design, ref, _ = case
    step = design.step
    assert step.state_layout.entries == ref.segments, f"{name}: state layout"
    assert step.param_layout.names == ref.parameter_names, f"{name}: parameter layout"
    np.testing.assert_array_equal(step.v0, ref.v0, err_msg=f"{name}: V0")
    np.testing.assert_array_equal(step.w0, ref.w0, err_msg=f"{name}: W0")
    for y0 in (0.0, 0.3):
        np.testing.assert_array_equal(step.initial_state(y0), ref.initial_state(y0),
                                      err_msg=f"{name}: the state at rest")


def test_symbolic_step_matches_the_oracle(case, expected):
    name, design, ref, cases = case
    fn = design.step.function.map(cases.n)
    actual = [np.array(o) for o in fn(cases.states, cases.y[None, :], cases.ybar,
                                      cases.y_c[None, :], cases.params)]
    problems = mismatches(ref, cases, expected, actual, f"{name} (symbolic)")
    assert not problems, "\n".join(problems)


def test_compiled_step_matches_the_oracle(case, expected):
    """The C of a fresh generation of the design, sample by sample."""
    name, _, ref, cases = case
    backend = fresh_compiled(name)
    outs = [backend.step(*cases.column(i)) for i in range(cases.n)]
    actual = [np.column_stack([o[j] for o in outs]) for j in range(3)]
    problems = mismatches(ref, cases, expected, actual, f"{name} (compiled)")
    assert not problems, "\n".join(problems)


def test_the_inputs_reach_every_branch(case, expected):
    """The comparison ran accepted, limited, held and reset samples, and for Newton
    designs converged and fallen-back ones."""
    name, _, ref, _ = case
    status = expected[2][-1].astype(int)
    seen = {bit: bool(np.any(status & bit)) for bit in (
        oracle.INPUT_REJECTED, oracle.UPDATE_REJECTED, oracle.ACTUATOR_LIMITED,
        oracle.INVERSION_FALLBACK, oracle.STATE_RESET)}
    assert all(seen.values()), f"{name}: status bits never set: {seen}"
    assert np.any(status == 0), f"{name}: no sample accepted unlimited"
    if not ref.affine:
        accepted = (status & (oracle.INPUT_REJECTED | oracle.UPDATE_REJECTED
                              | oracle.STATE_RESET)) == 0
        fell_back = (status & oracle.INVERSION_FALLBACK) != 0
        assert np.sum(accepted & ~fell_back) >= N_UNSATURATED // 2, \
            f"{name}: too few converged samples"


def test_the_inputs_reach_every_option_branch(case, expected):
    """In a design with options: limited and unlimited samples with the network on; hold
    gates at 1, 0 and between; CL points recorded and not; the integrator at its bound."""
    name, design, ref, cases = case
    spec, sl, pl = design.spec, ref.sl, ref.p
    status = expected[2][-1].astype(int)
    accepted = (status & (oracle.INPUT_REJECTED | oracle.UPDATE_REJECTED
                          | oracle.STATE_RESET)) == 0
    nn_on = cases.params[pl["nn_enabled"]] > 0
    if spec.adaptation.limited != "none" or spec.compensator.integral_freeze:
        limited = accepted & nn_on & ((status & oracle.ACTUATOR_LIMITED) != 0)
        assert limited.sum() >= 5 and (accepted & nn_on & ~limited).sum() >= 5, name
    if "hold_timer" in sl:
        top = cases.params[pl["hold_time"]] + cases.params[pl["hold_ramp"]]
        gate = np.clip((top - expected[0][sl["hold_timer"]][0]) / cases.params[pl["hold_ramp"]],
                       0.0, 1.0)[accepted]
        assert np.any(gate == 1.0) and np.any(gate == 0.0), name
        assert np.any((gate > 0.0) & (gate < 1.0)), name
    if "cl_mu" in sl:
        recorded = np.any(expected[0][sl["cl_mu"]] != cases.states[sl["cl_mu"]], axis=0)
        assert recorded[accepted].sum() >= 5 and (~recorded[accepted]).sum() >= 5, name
    if "integral_bound" in pl:
        at_bound = np.abs(expected[0][sl["eta"].start]) == cases.params[pl["integral_bound"]]
        assert at_bound[accepted].sum() >= 5, name
