"""Scenarios: commands in the output's unit shown, typed overrides, clear errors."""

import dataclasses
import math
from dataclasses import replace

import numpy as np
import pytest

from nacgen.errors import NacgenDeprecationWarning, NacgenError
from nacgen.plant.model import Signal
from nacgen.simulation.scenarios import (
    SWEEPS,
    ChirpCommand,
    Scale,
    SineCommand,
    StepCommand,
    SumOfSinesCommand,
)
from nacgen.simulation.setup import run_setup, runtime_params


def test_commands_are_in_the_unit_shown():
    t = np.array([0.0, 1.0, 2.5])
    steps = StepCommand((0.0, 1.0), (0.0, 10.0))
    np.testing.assert_array_equal(steps.sample(t), [0.0, 10.0, 10.0])
    np.testing.assert_array_equal(steps.sample(t, Signal.degrees("a")), np.radians([0, 10, 10]))
    assert steps.sample(t, Signal("b", "m", 2.0))[-1] == 5.0
    sine = SineCommand(5.0, 1.0, 1.0)
    assert sine.sample(np.array([1.0 + math.pi / 2]), Signal.degrees("a"))[0] == \
        pytest.approx(math.radians(5.0), rel=1e-15)
    with pytest.raises(NacgenError, match="2 times but 1 values"):
        StepCommand((0.0, 1.0), (1.0,))


def test_old_command_keywords_warn():
    with pytest.warns(NacgenDeprecationWarning, match="values_deg"):
        assert StepCommand((0.0,), values_deg=(3.0,)).values == (3.0,)
    with pytest.warns(NacgenDeprecationWarning, match="amplitude_deg"):
        assert SineCommand(amplitude_deg=2.0, omega=1.0, start=0.0).amplitude == 2.0


def test_scale_overrides(r50):
    nominal = r50.scenario("nominal")
    default = r50.step.params()[r50.step.param_layout.slices()["M_q_hat"]][0]
    scaled = runtime_params(r50.step, replace(nominal, params={"M_q_hat": Scale(0.5)}))
    assert scaled[r50.step.param_layout.slices()["M_q_hat"]][0] == default * 0.5
    with pytest.warns(NacgenDeprecationWarning, match="Scale"):
        old = runtime_params(r50.step, replace(nominal, params={"M_q_hat": "x0.5"}))
    np.testing.assert_array_equal(old, scaled)


@pytest.mark.parametrize("params,match", [
    ({"M_q_hat": "x0,5"}, "neither a number nor Scale"),
    ({"M_q_hat": "half"}, "neither a number nor Scale"),
    ({"M_q_hatt": 1.0}, "not a runtime parameter"),
    ({"gamma_w": None}, "neither a number nor Scale"),
])
def test_bad_overrides_are_clear_errors(r50, params, match):
    with pytest.raises(NacgenError, match=match):
        runtime_params(r50.step, replace(r50.scenario("nominal"), params=params))
    with pytest.raises(NacgenError, match="finite number"):
        Scale(math.nan)


def test_run_setup_is_frozen_and_in_model_units(r50):
    run = run_setup(r50.spec, r50.plant, r50.step, r50.scenario("nominal"))
    assert run.steps == 2000 and run.delay_substeps == 12
    assert np.max(run.y_c) == pytest.approx(math.radians(10.0), rel=1e-15)
    with pytest.raises(AttributeError):
        run.steps = 3


def test_an_offset_sine_with_a_phase_and_the_plain_one_unchanged():
    t = np.linspace(0.0, 12.0, 1201)
    plain = SineCommand(5.0, 1.3, 2.0)
    np.testing.assert_array_equal(plain.sample(t), np.where(t < 2.0, 0.0,
                                                            5.0 * np.sin(1.3 * (t - 2.0))))
    shifted = SineCommand(5.0, 1.3, 2.0, offset=-3.0, phase=0.4)
    after = t >= 2.0
    np.testing.assert_allclose(shifted.sample(t)[after],
                               -3.0 + 5.0 * np.sin(1.3 * (t[after] - 2.0) + 0.4), atol=1e-14)
    assert np.all(shifted.sample(t)[~after] == 0.0)
    np.testing.assert_allclose(shifted.sample(t, Signal.degrees("a")),
                               np.radians(shifted.sample(t)), rtol=1e-14, atol=1e-16)


def test_a_sum_of_sines_is_the_sum_of_its_sines():
    t = np.linspace(0.0, 20.0, 2001)
    multi = SumOfSinesCommand((1.0, 0.5, 0.2), (0.5, 2.0, 7.0), 1.0, phases=(0.0, 1.0, -2.0),
                              offset=4.0)
    parts = [SineCommand(a, w, 1.0, phase=p) for a, w, p in
             zip(multi.amplitudes, multi.omegas, multi.phases, strict=True)]
    expected = np.where(t < 1.0, 0.0, 4.0 + sum(c.sample(t) for c in parts))
    np.testing.assert_allclose(multi.sample(t), expected, atol=1e-14)
    with pytest.raises(NacgenError, match="2 amplitudes, 1 omegas"):
        SumOfSinesCommand((1.0, 2.0), (1.0,), 0.0)
    with pytest.raises(NacgenError, match=r"omegas\[1\] must be a finite number"):
        SumOfSinesCommand((1.0, 2.0), (1.0, math.inf), 0.0)


@pytest.mark.parametrize("sweep", SWEEPS)
def test_a_chirp_sweeps_from_its_first_to_its_last_frequency(sweep):
    chirp = ChirpCommand(2.0, 0.5, 8.0, 1.0, 10.0, offset=1.0, sweep=sweep)
    h = 1e-6
    for tau, omega in ((0.0, 0.5), (10.0, 8.0)):
        rate = (chirp.phase(np.array(tau + h)) - chirp.phase(np.array(tau - h))) / (2 * h)
        assert rate == pytest.approx(omega, rel=1e-6)
    if sweep == "logarithmic":  # the frequency doubles in equal times
        mid = (chirp.phase(np.array(5.0 + h)) - chirp.phase(np.array(5.0 - h))) / (2 * h)
        assert mid == pytest.approx(np.sqrt(0.5 * 8.0), rel=1e-6)
    t = np.array([0.0, 0.99, 1.0, 6.0, 11.0, 30.0])
    values = chirp.sample(t)
    assert values[0] == values[1] == 0.0 and values[2] == 1.0 and values[-1] == values[-2] == 1.0
    assert values[3] == pytest.approx(1.0 + 2.0 * np.sin(chirp.phase(np.array(5.0))))


@pytest.mark.parametrize("kwargs,match", [
    ({"duration": 0.0}, "duration must be > 0"),
    ({"sweep": "cubic"}, "sweep must be one of linear, logarithmic"),
    ({"omega_start": 0.0, "sweep": "logarithmic"}, "logarithmic sweep needs omega_start"),
    ({"amplitude": "1"}, "amplitude must be a finite number"),
])
def test_a_bad_chirp_is_one_line(kwargs, match):
    with pytest.raises(NacgenError, match=match):
        ChirpCommand(**{"amplitude": 1.0, "omega_start": 0.5, "omega_end": 5.0, "start": 0.0,
                        "duration": 5.0, **kwargs})


def test_the_commands_run_from_a_plant_module_and_in_a_campaign(r50, r50_drivers, tmp_path):
    """A plant module's scenarios with the new commands run in the C closed loop, and a
    campaign over such a scenario samples runs with its command."""
    from nacgen import pipeline
    from nacgen.montecarlo.model import CampaignModel
    from tests.helpers import R50, write_design

    module = tmp_path / "commands_plant.py"
    module.write_text((R50.parent / "r50_pitch_plant.py").read_text() + '''

def with_commands():
    from nacgen.simulation.scenarios import ChirpCommand, SumOfSinesCommand
    nominal = scenarios()[0]
    return [nominal,
            Scenario("offset-sine", "2 deg about 4 deg", 12.0, SineCommand(2.0, 1.0, 1.0, 4.0)),
            Scenario("multisine", "three sines", 12.0,
                     SumOfSinesCommand((1.0, 0.5, 0.3), (0.5, 1.5, 4.0), 1.0)),
            Scenario("chirp", "0.2 to 5 rad/s", 12.0,
                     ChirpCommand(2.0, 0.2, 5.0, 1.0, 10.0, sweep="logarithmic"))]
''')
    design = pipeline.prepare(write_design(
        tmp_path, {"scenarios": f'"{module.as_posix()}:with_commands"', "scenario": '"chirp"'}))
    names = ["offset-sine", "multisine", "chirp"]
    runs = pipeline.run(design, pipeline.c_runner(design, r50_drivers),
                        [design.scenario(n) for n in names])
    for name, (history, summary) in zip(names, runs, strict=True):
        assert summary["healthy"], name
        assert summary["rms_ideal_error"] < 0.5 * summary["rms_command_error"] + 0.5, name
        assert np.ptp(history.y_c) > 0 and np.ptp(history.y) > 0.5 * np.ptp(history.y_c), name
    draw = CampaignModel(design).sample(seed=1, index=2)
    assert draw.scenario.command == design.scenario("chirp").command
    other = CampaignModel(dataclasses.replace(design, scenarios={
        **design.scenarios, "chirp": replace(design.scenario("chirp"),
                                             command=SineCommand(2.0, 1.0, 1.0))}))
    assert other.digest() != CampaignModel(design).digest()
