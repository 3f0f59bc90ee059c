"""Output disturbances (sinusoidal, first-order filtered) and the measured against the true
output: simulated alike in the C driver and the Python loop, both outputs reported."""

import dataclasses
import math

import numpy as np
import pytest

from nacgen import pipeline
from nacgen.margins import margins
from nacgen.simulation.setup import output_disturbance, run_setup
from tests.helpers import write_design

#: A slow sinusoidal output disturbance of 0.5 deg (R-50's theta in rad), from 2 s.
SLOW = {"output_disturbance_amplitude": math.radians(0.5), "output_disturbance_frequency": 0.4,
        "output_disturbance_phase": 0.3, "output_disturbance_start": 2.0}


def test_the_disturbance_is_the_sine_from_its_start_through_its_filter(r50):
    nominal = r50.scenario("nominal", duration=6.0)
    run = run_setup(r50.spec, r50.plant, r50.step, dataclasses.replace(nominal, **SLOW))
    d = output_disturbance(run)
    since = run.t - 2.0
    np.testing.assert_allclose(d, np.where(since < 0, 0.0, math.radians(0.5) * np.sin(
        0.4 * since + 0.3)), rtol=0, atol=1e-16)
    step = dataclasses.replace(nominal, output_disturbance_amplitude=0.01,
                               output_disturbance_phase=math.pi / 2,
                               output_disturbance_time_constant=0.5)  # a filtered step at 0
    filtered = output_disturbance(run_setup(r50.spec, r50.plant, r50.step, step))
    np.testing.assert_allclose(filtered, 0.01 * -np.expm1(-run.t / 0.5), rtol=1e-12, atol=1e-17)
    assert not np.any(output_disturbance(run_setup(r50.spec, r50.plant, r50.step, nominal)))


@pytest.mark.parametrize("extra", [{}, {"output_disturbance_time_constant": 0.3,
                                        "output_disturbance_frequency": 3.0}])
def test_c_and_python_simulate_it_alike(r50, compiled, r50_drivers, extra):
    run = dataclasses.replace(r50.scenario("nominal", duration=8.0), **{**SLOW, **extra})
    (h_c, m_c), = pipeline.run(r50, pipeline.c_runner(r50, r50_drivers), [run])
    h_p, m_p = pipeline.simulate(r50, run, compiled)
    np.testing.assert_allclose(h_c.y, h_p.y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(h_c.y_true, h_p.y_true, rtol=0, atol=1e-12)
    np.testing.assert_allclose(h_c.delta_c, h_p.delta_c, rtol=0, atol=1e-12)
    setup = run_setup(r50.spec, r50.plant, r50.step, run)
    np.testing.assert_allclose(h_p.y - h_p.y_true, output_disturbance(setup), atol=1e-15)
    assert m_c["rms_true_ideal_error"] == pytest.approx(m_p["rms_true_ideal_error"], rel=1e-9)
    (plain,) = pipeline.c_runner(r50, r50_drivers).run([r50.scenario("nominal", duration=8.0)])
    assert np.max(np.abs(h_c.y_true - plain.y)) > 1e-4  # the controller reacted


def test_the_measured_and_the_true_error_are_both_reported(r50):
    """The controller makes the measured output track, so the true output carries the slow
    disturbance's opposite: its ideal error is about the disturbance's rms; without a
    disturbance both errors are the same numbers. The paper's law: the committed hold
    pause stops the network on this constant command (design/README.md)."""
    ad = dataclasses.replace(r50.spec.adaptation, limited="none", hold_time=0.0)
    design = pipeline.prepare_spec(dataclasses.replace(r50.spec, adaptation=ad), r50.source)
    hold = dataclasses.replace(r50.scenario("nominal"), duration=40.0,
                               command=r50.scenario("nominal").command.__class__((0.0,), (0.0,)))
    disturbed = dataclasses.replace(hold, **{**SLOW, "output_disturbance_start": 0.0})
    (_, plain), (history, summary) = pipeline.run(
        design, pipeline.c_runner(design, pipeline.fresh_drivers(design)), [hold, disturbed])
    rms = math.degrees(math.radians(0.5) / math.sqrt(2))
    assert summary["rms_true_ideal_error"] == pytest.approx(rms, rel=0.2)
    assert summary["rms_ideal_error"] < 0.3 * summary["rms_true_ideal_error"]
    assert plain["rms_true_ideal_error"] == plain["rms_ideal_error"]
    assert history.y_true is not None and not np.array_equal(history.y, history.y_true)


def test_it_leaves_the_linear_margins_alone(r50, fresh, tmp_path):
    """In [true_plant], a sinusoidal output disturbance is a signal outside the loop: the
    margins (search and linear loop) are the plant's without it, and the linear loop is
    stable (an oscillator built into the plant module made it 'linear_stable: false')."""
    section = "".join(f"{k} = {v}\n" for k, v in SLOW.items())
    design = pipeline.prepare(write_design(tmp_path, extra=f"\n[true_plant]\n{section}"))
    runner = pipeline.c_runner(design, fresh.drivers(r50))
    with_d = margins(design, nn=False, hold=20.0, runner=runner)
    without = margins(r50, nn=False, hold=20.0, runner=runner)
    assert with_d.linear.stable and with_d.delay == without.delay
    assert with_d.gain_high == without.gain_high
    assert with_d.linear.delay_margin_s == without.linear.delay_margin_s
    (scored,) = runner.run([design.scenario("nominal", duration=4.0)])
    assert scored.y_true is not None  # the design's own runs do see it


def test_an_output_bias_offsets_the_true_output(prepared_designs, fresh):
    """y measured = y_true + bias: the controller makes the measured output what the
    unbiased loop's output is, so the true output settles the bias below it (roll rate,
    which holds its steps); C and Python alike."""
    roll = prepared_designs["roll_rate"]
    bias = math.radians(2.0)
    plain = roll.scenario("nominal")
    run = dataclasses.replace(plain, output_bias=bias)
    (h_c, m_c), (h_0, _) = pipeline.run(roll, pipeline.c_runner(roll, fresh.drivers(roll)),
                                        [run, plain])
    h_p, _ = pipeline.simulate(roll, run, fresh.compiled(roll))
    np.testing.assert_allclose(h_c.y, h_p.y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(h_c.y - h_c.y_true, bias, rtol=1e-12)
    settled = (h_c.t % 3.0 > 1.5) & (h_c.t > 1.0)  # the second half of each 3 s step
    np.testing.assert_allclose(np.mean(h_c.y[settled] - h_0.y[settled]), 0.0, atol=0.02 * bias)
    np.testing.assert_allclose(np.mean(h_c.y_true[settled] - h_0.y[settled]), -bias,
                               atol=0.02 * bias)
    assert m_c["rms_true_ideal_error"] > m_c["rms_ideal_error"]
