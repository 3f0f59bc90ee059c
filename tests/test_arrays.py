"""Every entry point that hands memory to C checks its arrays: shape, dtype, layout, None.

A short, long, integer, float32, strided, read-only (for outputs) or None array is
refused with a NacgenError naming the argument; nothing reaches the C (the sanitized
child of test_hardening.py makes the same calls under AddressSanitizer).
"""

import re

import numpy as np
import pytest

from nacgen.errors import NacgenError
from nacgen.native.drivers import RunSettings
from tests.helpers import ROOT

#: The committed R-50 sizes (state, runtime parameters, diagnostics), from its header.
_HEADER = (ROOT / "generated" / "r50_pitch" / "r50_pitch_controller.h").read_text()
NX, NP, NDIAG = (int(re.search(rf"#define R50_PITCH_{m} (\d+)", _HEADER).group(1))
                 for m in ("NX", "NP", "NDIAG"))


def bad_vectors(n: int) -> list[tuple[str, object]]:
    """(what, value) pairs that are not a float64 vector of length n."""
    good = np.zeros(n)
    strided = np.zeros(2 * n)[::2]
    return [("short", np.zeros(max(n - 1, 0))), ("long", np.zeros(n + 1)),
            ("float32", good.astype(np.float32)), ("int", np.zeros(n, dtype=np.int64)),
            ("None", None), ("matrix", np.zeros((n, 1))), ("strided", strided),
            ("text", "0" * n)]


def _call_bad(fn, name: str, value, expect: str = "") -> None:
    with pytest.raises(NacgenError, match=f"^{name}: {expect}") as info:
        fn(value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("what,value", bad_vectors(NX))
def test_step_refuses_a_bad_state(r50, compiled, what, value):
    if what == "strided":  # step() copies its inputs: a strided view is fine there
        compiled.step(value, 0.0, [0.0], 0.0, r50.step.params())
        return
    _call_bad(lambda v: compiled.step(v, 0.0, [0.0], 0.0, r50.step.params()), "state", value)


@pytest.mark.parametrize("what,value", bad_vectors(NP))
def test_step_and_set_params_refuse_bad_params(r50, compiled, what, value):
    state = r50.step.initial_state()
    if what == "strided":  # copied in: a strided view of the defaults is the defaults
        view = np.zeros(2 * NP)
        view[::2] = r50.step.params()
        expected = compiled.step(state, 0.0, [0.0], 0.1, r50.step.params())
        got = compiled.step(state, 0.0, [0.0], 0.1, view[::2])
        assert all(np.array_equal(a, b) for a, b in zip(got, expected, strict=True))
        compiled.set_params(view[::2])
        return
    _call_bad(lambda v: compiled.step(state, 0.0, [0.0], 0.0, v), "params", value)
    _call_bad(compiled.set_params, "params", value)


@pytest.mark.parametrize("value", [None, "0.1", [0.1], np.zeros(2), True])
def test_scalars_are_numbers(r50, compiled, value):
    state, params = r50.step.initial_state(), r50.step.params()
    _call_bad(lambda v: compiled.step(state, v, [0.0], 0.0, params), "y", value)
    _call_bad(lambda v: compiled.step(state, 0.0, [0.0], v, params), "y_c", value)
    compiled.reset(state)
    _call_bad(lambda v: compiled.advance(v, [0.0], 0.0), "y", value)


def test_step_refuses_a_bad_ybar_and_does_not_broadcast(r50, compiled):
    state, params = r50.step.initial_state(), r50.step.params()
    for value in (None, [0.0, 0.0], [], np.float32([0.0])):
        _call_bad(lambda v: compiled.step(state, 0.0, v, 0.0, params), "ybar", value)
    _call_bad(lambda v: compiled.reset(v), "state", 0.5)  # a scalar is not broadcast


def test_step_loop_checks_everything(r50, r50_drivers):
    state, params = r50.step.initial_state(), r50.step.params()
    for what, value in bad_vectors(NX):
        if what != "strided":
            _call_bad(lambda v: r50_drivers.step_loop(3, v, 0.0, [0.0], 0.0, params), "state",
                      value)
    _call_bad(lambda v: r50_drivers.step_loop(v, state, 0.0, [0.0], 0.0, params), "n_steps", 0)
    _call_bad(lambda v: r50_drivers.step_loop(3, state, 0.0, v, 0.0, params), "ybar", None)
    _call_bad(lambda v: r50_drivers.step_loop(3, state, 0.0, [0.0], 0.0, v), "params",
              params[:5])


def test_step_batch_checks_inputs_and_output_buffers(r50, r50_drivers):
    n = 4
    states = np.tile(r50.step.initial_state(), (n, 1))
    params = np.tile(r50.step.params(), (n, 1))
    y, ybar, y_c = np.zeros(n), np.zeros((n, 1)), np.zeros(n)
    _call_bad(lambda v: r50_drivers.step_batch(v, y, ybar, y_c, params), "state", states[:, :50])
    _call_bad(lambda v: r50_drivers.step_batch(states, v, ybar, y_c, params), "y", np.zeros(3))
    _call_bad(lambda v: r50_drivers.step_batch(states, y, v, y_c, params), "ybar", np.zeros(n))
    _call_bad(lambda v: r50_drivers.step_batch(states, y, ybar, y_c, v), "params",
              np.asfortranarray(params), "expected a C-contiguous")
    read_only = np.zeros(n)
    read_only.flags.writeable = False
    out = (np.zeros((n, NX)), read_only, np.zeros((n, NDIAG)))
    _call_bad(lambda v: r50_drivers.step_batch(states, y, ybar, y_c, params, out=v), "delta_c",
              out, "the array is read-only")
    _call_bad(lambda v: r50_drivers.step_batch(states, y, ybar, y_c, params, out=v),
              "state_next", (np.zeros((n, NX - 1)), np.zeros(n), np.zeros((n, NDIAG))))


def test_sim_checks_every_array_and_the_settings(r50, r50_drivers):
    settings = [RunSettings(magnitude_limit=0.35, rate_limit=3.0, sample_time=0.01,
                            delay_substeps=12)]
    x0, s0, p0 = np.zeros((1, 6)), r50.step.initial_state()[None], r50.step.params()[None]
    pp = r50.plant.nominal_parameters[None]
    y_c = np.zeros((1, 20))
    sim = r50_drivers.sim
    _call_bad(lambda v: sim(v, pp, s0, p0, y_c, settings), "plant_x0", np.zeros((1, 5)))
    _call_bad(lambda v: sim(x0, v, s0, p0, y_c, settings), "plant_params", np.zeros((1, 2)))
    _call_bad(lambda v: sim(x0, pp, v, p0, y_c, settings), "state0", None)
    _call_bad(lambda v: sim(x0, pp, s0, v, y_c, settings), "params", p0.astype(np.float32))
    _call_bad(lambda v: sim(x0, pp, s0, p0, v, settings), "y_c", np.zeros(20))
    _call_bad(lambda v: sim(x0, pp, s0, p0, y_c, settings, noise=v), "noise",
              np.zeros((1, 20, 1)))
    _call_bad(lambda v: sim(x0, pp, s0, p0, y_c, v), "settings", settings * 2)
    out = sim(x0, pp, s0, p0, y_c, settings)  # and the good call works
    assert out.y.shape == (1, 20) and np.all(np.isfinite(out.diag))
