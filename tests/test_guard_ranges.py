"""Every check of the guard pinned, for every committed design and a variant with every
option on (helpers.GUARD_VARIANTS: the options' parameters and state): each runtime
parameter and each input just inside and just outside each bound of its documented range,
at NaN and at +-inf; the incoming state's integrity bounds likewise.

The cases are generated from the step's own parameter layout and inputs (``y``, each entry
of ``ybar``, ``y_c``), with the documented ranges of nacgen/verify/oracle.py (``RANGES``): a new
runtime parameter without a documented range fails here, and one whose check is missing
from nacgen/controller/guard.py fails its "just outside" cases. Every case also compares
the symbolic and the compiled step with the oracle.
"""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from nacgen import pipeline
from nacgen.pipeline import PreparedDesign
from nacgen.verify import oracle
from nacgen.verify.oracle import OracleError, OracleStep, Range
from tests.helpers import DESIGNS, GUARD_VARIANTS, fresh_compiled, variant

#: The designs pinned: the committed ones and the variants with every option.
PINNED = (*sorted(DESIGNS), *GUARD_VARIANTS)

#: The documented range of each input (README: |y|, |ybar|, |y_c| <= 1e6).
INPUT = Range(-oracle.INPUT_BOUND, True, oracle.INPUT_BOUND, True, "an input within +-1e6")


def boundary_values(rng: Range) -> list[tuple[str, float, bool]]:
    """``(label, value, accepted)`` just inside and just outside each end of ``rng``,
    -0.0 at an end of 0, and NaN, +-inf."""
    out = []
    for end, closed, outward in ((rng.lo, rng.lo_closed, -math.inf),
                                 (rng.hi, rng.hi_closed, math.inf)):
        beyond = float(np.nextafter(end, outward))
        within = float(np.nextafter(end, -outward))
        if closed:
            out += [(f"at {end:g}", end, True), (f"just beyond {end:g}", beyond, False)]
        else:
            out += [(f"just within {end:g}", within, True), (f"at {end:g}", end, False)]
        if end == 0:
            out.append(("at -0.0", -0.0, closed))
    return out + [("NaN", math.nan, False), ("+inf", math.inf, False),
                  ("-inf", -math.inf, False)]


def guarded(cases_of, name: str, arity: int) -> list:
    """``cases_of(name)``; when the design cannot even be prepared, one case of ``arity``
    parameters whose test raises that error (a collection error would stop every test)."""
    try:
        return cases_of(name)
    except Exception:  # noqa: BLE001 - re-raised by the test, with the design's message
        return [pytest.param(name, *[None] * (arity - 1), id=f"{name}-cannot-prepare")]


def parameter_cases(name: str) -> list:
    """``pytest.param(design, parameter, label, value, accepted)`` for every runtime
    parameter of the design ``name`` (one failing case for a parameter without a
    documented range)."""
    design = variant(name)
    estimates = tuple(design.model.parameter_names)
    cases = []
    for parameter in design.step.param_layout.names:
        try:
            rng = oracle.parameter_range(parameter, estimates)
        except OracleError:
            cases.append(pytest.param(name, parameter, "no range", math.nan, False,
                                      id=f"{name}-{parameter}-no documented range"))
            continue
        cases += [pytest.param(name, parameter, label, value, accepted,
                               id=f"{name}-{parameter}-{label}")
                  for label, value, accepted in boundary_values(rng)]
    return cases


def input_cases(name: str) -> list:
    """``pytest.param(design, input, index, label, value, accepted)`` for y, each entry of
    ybar and y_c of the design ``name``."""
    design = variant(name)
    where = [("y", 0), *(("ybar", i) for i in range(design.step.function.numel_in(2))),
             ("y_c", 0)]
    return [pytest.param(name, what, i, label, value, accepted,
                         id=f"{name}-{what}{f'[{i}]' if what == 'ybar' else ''}-{label}")
            for what, i in where for label, value, accepted in boundary_values(INPUT)]


def _bits(x: np.ndarray) -> list[int]:
    return [struct.unpack("<Q", struct.pack("<d", v))[0] for v in np.ravel(x)]


@pytest.fixture(scope="module")
def backends(fresh):
    """Per pinned design (by name, built on first use): its prepared design, oracle,
    symbolic and compiled step."""
    built = {}

    def entry(name: str) -> tuple:
        if name not in built:
            design = variant(name)
            compiled = fresh.compiled(design) if name in DESIGNS else fresh_compiled(name)
            built[name] = (design, OracleStep(design), pipeline.backend(design, "symbolic"),
                           compiled)
        return built[name]
    return entry


def nominal(design: PreparedDesign) -> tuple:
    """An ordinary sample: the state at rest at y = 0.01 with some weight and an actuator
    estimate inside the limit, and moderate measurements and command."""
    step = design.step
    state = step.initial_state(0.01)
    sl = step.state_layout.slices()
    state[sl["W"]] = 0.05
    state[sl["delta_c_hat"]] = 0.3 * design.spec.actuator.magnitude_limit
    n_ybar = step.function.numel_in(2)
    return state, 0.01, np.full(n_ybar, 0.02), 0.1, step.params()


def run_all(entry: tuple, state: np.ndarray, y: float, ybar: np.ndarray, y_c: float,
            params: np.ndarray) -> dict:
    """The outputs of the symbolic and the compiled step, by backend name."""
    _, _, symbolic, compiled = entry
    return {"symbolic": symbolic.step(state, y, ybar, y_c, params),
            "compiled": compiled.step(state, y, ybar, y_c, params)}


def assert_as_the_oracle(entry: tuple, outs: dict, state: np.ndarray, y: float,
                         ybar: np.ndarray, y_c: float, params: np.ndarray) -> None:
    """Every output as the oracle's (NaN where NaN) to 1e-12 relative to each entry and to
    the inputs' size (an input at 1e6 makes the reference model's update cancel terms of
    that size)."""
    design, ref, _, _ = entry
    expected = ref.step(state, y, ybar, y_c, params)
    sizes = np.abs(np.concatenate(([1.0, y, y_c], ybar)))
    atol = 1e-14 * float(np.max(sizes[np.isfinite(sizes)]))
    names = ([n for n, size in ref.segments for _ in range(size)], ["delta_c"],
             list(oracle.DIAGNOSTICS))
    for backend, out in outs.items():
        for got, want, what, entries in zip(out, expected, ("state_next", "delta_c", "diag"),
                                            names, strict=True):
            got, want = np.atleast_1d(got), np.atleast_1d(want)
            bad = ~(np.isnan(got) & np.isnan(want)) & ~(np.abs(got - want)
                                                         <= 1e-12 * np.abs(want) + atol)
            differ = sorted({entries[i] for i in np.flatnonzero(bad)})
            assert not differ, (f"{design.spec.name} {backend}: {what}[{', '.join(differ)}] "
                                "differs from the oracle")


def assert_accepted_or_held(outs: dict, state: np.ndarray, accepted: bool, what: str) -> None:
    """An accepted input: no INPUT_REJECTED bit. A rejected one: the bit, the state held
    bit for bit, delta_c held at the actuator estimate, the update's diagnostics 0."""
    for backend, (state_next, delta_c, diag) in outs.items():
        status = int(diag[-1])
        rejected = bool(status & oracle.INPUT_REJECTED)
        verdict = "accepted" if accepted else "rejected"
        assert rejected != accepted, f"{what} should be {verdict} ({backend}: status {status})"
        if not accepted:
            assert _bits(state_next) == _bits(state), f"{what}: state not held ({backend})"
            held = state[-1]  # the actuator estimate: the last segment (test_oracle.py)
            assert delta_c == held, f"{what}: delta_c not held ({backend})"
            assert not np.any(diag[:6]), f"{what}: the update's diagnostics not 0 ({backend})"


@pytest.mark.parametrize("name", PINNED)
def test_every_runtime_parameter_has_a_documented_range(name):
    design = variant(name)
    estimates = tuple(design.model.parameter_names)
    for parameter in design.step.param_layout.names:
        oracle.parameter_range(parameter, estimates)  # raises OracleError, naming it


@pytest.mark.parametrize("name,parameter,label,value,accepted",
                         [c for n in PINNED for c in guarded(parameter_cases, n, 5)])
def test_runtime_parameter_range(backends, name, parameter, label, value, accepted):
    entry = backends(name)
    design = entry[0]
    rule = oracle.parameter_range(parameter, tuple(design.model.parameter_names)).rule
    state, y, ybar, y_c, params = nominal(design)
    params[design.step.param_layout.slices()[parameter]] = value
    outs = run_all(entry, state, y, ybar, y_c, params)
    assert_accepted_or_held(outs, state, accepted,
                            f"{name}: {parameter} = {value!r} ({label}; {rule})")
    assert_as_the_oracle(entry, outs, state, y, ybar, y_c, params)


@pytest.mark.parametrize("name,where,index,label,value,accepted",
                         [c for n in PINNED for c in guarded(input_cases, n, 6)])
def test_input_range(backends, name, where, index, label, value, accepted):
    entry = backends(name)
    state, y, ybar, y_c, params = nominal(entry[0])
    ybar = ybar.copy()
    if where == "y":
        y = value
    elif where == "y_c":
        y_c = value
    else:
        ybar[index] = value
    outs = run_all(entry, state, y, ybar, y_c, params)
    assert_accepted_or_held(outs, state, accepted, f"{name}: {where}[{index}] = {value!r} "
                            f"({label}; {INPUT.rule})")
    assert_as_the_oracle(entry, outs, state, y, ybar, y_c, params)


#: The options' state segments in the linear group of the integrity check (1-norm <= 1e12).
OPTION_LINEAR = ("hold_timer", "q_delta", "cl_count")


def state_cases(name: str) -> list:
    """``pytest.param(design, label, change, intact)``: the incoming state at and beyond
    its documented integrity bounds, and NaN in each segment."""
    design = variant(name)
    slack, limit = oracle.SLACK, design.spec.actuator.magnitude_limit
    bounds = {"W": design.spec.adaptation.w_norm_bound, "V": design.spec.adaptation.v_norm_bound}
    cases = []
    for sign in (1.0, -1.0):
        for label, value, intact in ((f"at {sign * slack:g} x the limit", slack * limit, True),
                                     ("just beyond", np.nextafter(slack * limit, np.inf), False)):
            cases.append(pytest.param(name, f"delta_c_hat {label}",
                                      {"delta_c_hat": [sign * value]}, intact,
                                      id=f"{name}-delta_c_hat-{sign:+g}-{label}"))
    for segment, bound in bounds.items():  # one entry: ||.|| is |entry| exactly
        for label, value, intact in (("at 2 x its bound", slack * bound, True),
                                     ("just beyond", np.nextafter(slack * bound, np.inf), False)):
            cases.append(pytest.param(name, f"||{segment}|| {label}", {segment: value}, intact,
                                      id=f"{name}-{segment}-{label}"))
    sizes = dict(design.step.state_layout.entries)
    for segment in ("x_rm", *(s for s in OPTION_LINEAR if sizes.get(s))):
        for label, value, intact in (("at 1e12", oracle.STATE_BOUND, True),
                                     ("just beyond", np.nextafter(oracle.STATE_BOUND, np.inf),
                                      False)):
            cases.append(pytest.param(name, f"|{segment}| {label}", {segment: value}, intact,
                                      id=f"{name}-{segment}-{label}"))
    for label, value, intact in (("at 1e6", oracle.INPUT_BOUND, True),  # each entry (README)
                                 ("just beyond", np.nextafter(oracle.INPUT_BOUND, np.inf),
                                  False)):
        cases.append(pytest.param(name, f"one y history entry {label}", {"y_hist": value},
                                  intact, id=f"{name}-y_hist-{label}"))
    for segment, n in design.step.state_layout.entries:
        if n:
            cases.append(pytest.param(name, f"NaN in {segment}", {segment: math.nan}, False,
                                      id=f"{name}-{segment}-NaN"))
    return cases


@pytest.mark.parametrize("name,label,change,intact",
                         [c for n in PINNED for c in guarded(state_cases, n, 4)])
def test_state_integrity_bound(backends, name, label, change, intact):
    """A state within its integrity bounds is used; beyond them it is reset from y with
    the safe command (status 16)."""
    entry = backends(name)
    design = entry[0]
    state, y, ybar, y_c, params = nominal(design)
    sl = design.step.state_layout.slices()
    for segment, value in change.items():
        if segment in ("x_rm", "W", "V", *OPTION_LINEAR):  # one entry carries the norm
            state[sl[segment]] = 0.0
            state[sl["delta_c_hat"]] = 0.0
        if segment in OPTION_LINEAR:  # of the linear group, with the reference model's
            state[sl["x_rm"]] = 0.0
        state[sl[segment].start] = np.ravel(value)[0]
    outs = run_all(entry, state, y, ybar, y_c, params)
    for backend, (state_next, delta_c, diag) in outs.items():
        reset = bool(int(diag[-1]) & oracle.STATE_RESET)
        assert reset != intact, f"{name}: {label} should {'' if intact else 'not '}be used " \
                                f"({backend}: status {int(diag[-1])})"
        if reset:
            np.testing.assert_array_equal(state_next, design.step.initial_state(y))
            assert delta_c == design.spec.actuator.safe_command
    assert_as_the_oracle(entry, outs, state, y, ybar, y_c, params)
