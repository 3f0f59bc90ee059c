"""Scenarios: commands in the output's unit shown, typed overrides, clear errors."""

import math
from dataclasses import replace

import numpy as np
import pytest

from nacgen.errors import NacgenDeprecationWarning, NacgenError
from nacgen.plant.model import Signal
from nacgen.simulation.scenarios import Scale, SineCommand, StepCommand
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
