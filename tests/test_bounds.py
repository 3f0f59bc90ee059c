"""Every size and loop bounded up front (nacgen.limits), each refusal one line: the margin
resolution, campaign runs and chunks, worker counts, tuner budgets, the Python API's loop
counts and batch sizes (a step loop is chunked, so Ctrl-C stops it), huge Python numbers."""

from __future__ import annotations

import importlib
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from nacgen import pipeline
from nacgen.errors import NacgenError
from nacgen.margins.search import scan_then_bisect
from tests.helpers import R50, ROOT, assert_one_line_error, run_cli

# nacgen.limits is imported by the tests that read it; the others need only the CLI and API.


def test_a_resolution_finer_than_the_bisection_can_go_is_refused(tmp_path):
    for value in ("1e-300", "1e-12"):  # in a child: a search that never ends fails the test
        try:
            result = subprocess.run([sys.executable, "-m", "nacgen.cli", "margin", str(R50),
                                     "--resolution", value, "--out", str(tmp_path / "m")],
                                    cwd=ROOT, capture_output=True, text=True, timeout=300,
                                    env={**os.environ, "PYTHONPATH": str(ROOT)})
        except subprocess.TimeoutExpired:
            pytest.fail(f"margin --resolution {value} was still running after 300 s")
        assert_one_line_error(result, "--resolution")
    assert not (tmp_path / "m").exists()


def test_the_bisection_ends_at_the_precision_of_doubles():
    search = scan_then_bisect([0.0, 1.0], 1e-300)
    next(search)
    asked = search.send([False])  # 1.0 fails: bisect towards 1e-200 below 1e-300
    for _ in range(2000):  # about 1075 halvings reach the subnormals
        try:
            asked = search.send([asked[0] < 1e-200])
        except StopIteration as done:
            good, bad = done.value
            break
    else:
        pytest.fail("the bisection did not end in 2000 steps")
    assert good < bad and np.nextafter(good, bad) >= bad * (1 - 1e-15)


@pytest.mark.parametrize("args, match", [
    (("--runs", "1000000000000"), "--runs must be an integer in 1..10,000,000"),
    (("--runs", "30000", "--chunk-size", "20000"), "--chunk-size must be an integer in "
                                                   "1..10,000"),
    (("--runs", "5000", "--chunk-size", "5000"), "samples a chunk"),
    (("--runs", "9000000", "--chunk-size", "1"), "chunks, above"),
])
def test_campaign_sizes_are_refused_up_front(tmp_path, args, match):
    result = run_cli("montecarlo", R50, *args, "--out", tmp_path / "mc", "--inline")
    assert_one_line_error(result, match)
    assert not (tmp_path / "mc").exists()


def test_a_tuner_budget_beyond_the_bound_is_refused(tmp_path):
    limits = importlib.import_module("nacgen.limits")
    assert_one_line_error(run_cli("tune", R50, "--budget", limits.MAX_BUDGET + 1, "--out",
                                  tmp_path / "t.toml"), "--budget must be an integer in")


def test_loop_and_batch_counts_of_the_python_api(r50_drivers, r50):
    limits = importlib.import_module("nacgen.limits")
    step = r50.step
    state, params = step.initial_state(0.0), step.default_params
    with pytest.raises(NacgenError, match="n_steps: expected an integer in 1..1000000000"):
        r50_drivers.step_loop(2 ** 40, state, 0.0, [0.0], 0.0, params)
    n = limits.MAX_BATCH + 1
    with pytest.raises(NacgenError, match=f"controllers: expected an integer in 1..{n - 1}"):
        r50_drivers.step_batch(np.zeros((n, state.size)), np.zeros(n), np.zeros((n, 1)),
                               np.zeros(n), np.zeros((n, params.size)))
    runs, steps = 11, limits.MAX_CALL_SAMPLES // 10
    with pytest.raises(NacgenError, match="samples a call"):
        r50_drivers.sim(np.zeros((runs, 4)), np.zeros((runs, 0)), np.zeros((runs, state.size)),
                        np.zeros((runs, params.size)), np.broadcast_to(0.0, (runs, steps)),
                        [])
    # a long loop is many C calls: the same state as one call of the same steps
    long_state, long_delta = r50_drivers.step_loop(limits.LOOP_CHUNK + 7, state, 0.01, [0.0],
                                                   0.02, params)
    assert np.all(np.isfinite(long_state)) and np.isfinite(long_delta)


INTERRUPTED_LOOP = """
import signal, sys, time
# Python's own Ctrl-C, even when the test runs in the background (an asynchronous command
# of a shell without job control, or a worker, inherits SIGINT ignored)
signal.signal(signal.SIGINT, signal.default_int_handler)
from nacgen import pipeline
design = pipeline.prepare(sys.argv[1])
drivers = pipeline.drivers(design, sys.argv[2])
state = design.step.initial_state(0.0)
print("looping", flush=True)
try:
    drivers.step_loop(10 ** 9, state, 0.0, [0.0], 0.1, design.step.default_params)
except KeyboardInterrupt:
    print("interrupted", flush=True)
"""


def test_ctrl_c_stops_a_long_step_loop(fresh, r50):
    generated = fresh.generated("r50_pitch")
    pipeline.drivers(r50, generated)  # built before the child starts
    child = subprocess.Popen([sys.executable, "-c", INTERRUPTED_LOOP, str(R50), str(generated)],
                             cwd=ROOT, stdout=subprocess.PIPE, text=True,
                             env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert child.stdout.readline().strip() == "looping"
    time.sleep(1.0)
    child.send_signal(signal.SIGINT)
    try:
        out, _ = child.communicate(timeout=30)  # 10**9 steps would take half an hour
    finally:
        child.kill()
    assert out.strip() == "interrupted"


@pytest.mark.parametrize("backend", ["compiled", "symbolic"])
def test_huge_python_numbers_are_one_line(compiled, symbolic, r50, backend):
    step = {"compiled": compiled, "symbolic": symbolic}[backend]
    state, params = r50.step.initial_state(0.0), r50.step.default_params
    for args, match in (((state, 10 ** 400, [0.0], 0.0, params), "y: 1000"),
                        ((state, 0.0, [0.0], -(10 ** 400), params), "y_c: -1000"),
                        ((state, 0.0, [10 ** 400], 0.0, params), "ybar: a number beyond"),
                        (([*state[:-1], 10 ** 309], 0.0, [0.0], 0.0, params), "state: a number")):
        with pytest.raises(NacgenError, match=match):
            step.step(*args)
    assert np.isfinite(step.step(state, 1e300, [0.0], 0.0, params)[1])  # rejected, not raised


@pytest.mark.parametrize("value, advice", [("1e-9", "lengthen it"), ("1e9", "shorten it")])
def test_a_duration_beyond_a_run_says_which_way(fresh, value, advice):
    assert_one_line_error(run_cli("simulate", fresh.design_file("roll_rate"), "--duration",
                                  value), advice)
