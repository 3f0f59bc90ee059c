"""The verdict sees it coming: latch-up, a lost reference, drifting weights and a network that
makes a scenario worse are reasons of ``healthy`` (nacgen/simulation/health.py), each firing
on a hand-made run and not on a good one."""

from dataclasses import replace

import numpy as np
import pytest

from nacgen import validation
from nacgen.controller.step import DIAGNOSTICS
from nacgen.simulation.health import (
    AT_LIMIT,
    DRIFT_FLOOR,
    LATCH_SETTLINGS,
    REACH,
    Reach,
    assess,
    latch_up,
    weight_drift,
)
from nacgen.simulation.history import History

TS = 0.01
LIMIT = 0.35
#: A plant holding 0.1 per unit input at steady state: DC limit 0.035 within LIMIT.
REACH_OF = Reach({LIMIT: 0.1 * LIMIT}, 2.0)


def history(n: int, y_c=None, applied=None, w=None, v=None, y=None) -> History:
    """A hand-made run of n samples: zeros unless given."""
    zeros = np.zeros(n)

    def pick(x):
        return zeros.copy() if x is None else np.asarray(x, dtype=float)
    return History(np.arange(n) * TS, pick(y), pick(y_c), pick(applied), pick(applied),
                   np.zeros((n, len(DIAGNOSTICS))), pick(w), zeros + 1.0 if v is None
                   else np.asarray(v, float), 0.0, 0.0, 0.0, 10.0, 10.0, LIMIT)


def latch_time() -> float:
    return LATCH_SETTLINGS * REACH_OF.settling_time


def test_a_latched_actuator_with_the_command_within_reach_is_unhealthy():
    n = int(3 * latch_time() / TS)
    applied = np.zeros(n)
    applied[n // 4:] = -LIMIT  # pinned for 2.25x the latch time, the command 0 (within reach)
    reason = latch_up(history(n, applied=applied), REACH_OF)
    assert reason is not None and reason.startswith("latch-up: actuator at its limit for")
    healthy, reasons = assess(history(n, applied=applied), True, 0.0, None, REACH_OF)
    assert not healthy and reasons == [reason]


@pytest.mark.parametrize("case", ["short", "beyond reach", "below the limit"])
def test_saturation_that_is_no_latch_up_passes(case):
    n = int(3 * latch_time() / TS)
    applied, y_c = np.zeros(n), np.zeros(n)
    if case == "short":  # pinned just shorter than the latch time
        applied[:int(latch_time() / TS) - 1] = LIMIT
    elif case == "beyond reach":  # pinned throughout, but the command is beyond the DC limit
        applied[:], y_c[:] = LIMIT, 1.01 * REACH * REACH_OF.dc_limit(LIMIT)
    else:  # below the band at the limit throughout
        applied[:] = LIMIT * (1 - 1.01 * AT_LIMIT)
    assert latch_up(history(n, y_c=y_c, applied=applied), REACH_OF) is None


def test_an_input_held_a_hair_inside_the_limit_is_latched():
    """An anti-windup that stops the input just short of the limit (R-50 with limited =
    "freeze" and no hold pause) is as latched as one at it."""
    n = int(3 * latch_time() / TS)
    applied = np.zeros(n)
    applied[n // 4:] = -LIMIT * (1 - 0.5 * AT_LIMIT) * (1 + 0.01 * np.sin(np.arange(n - n // 4)))
    assert latch_up(history(n, applied=applied), REACH_OF) is not None


def test_the_reach_scales_to_another_magnitude_limit():
    assert REACH_OF.dc_limit(LIMIT) == pytest.approx(0.035)
    assert REACH_OF.dc_limit(LIMIT / 7) == pytest.approx(0.005)


def test_a_lost_reference_is_a_reason():
    n = 400
    y_c = np.ones(n)
    e_ideal = np.zeros(n)
    e_ideal[200] = 2.5  # beyond twice the command's peak
    healthy, reasons = assess(history(n, y_c=y_c), True, 0.0, e_ideal, None)
    assert not healthy and reasons[0].startswith("reference lost: max |y_ideal - y| 2.5x")
    e_ideal[200] = 1.9
    assert assess(history(n, y_c=y_c), True, 0.0, e_ideal, None) == (True, [])


def ramp_weights(n: int, start: float, end: float) -> np.ndarray:
    """||W|| rising steadily from ``start`` to ``end`` of the bound (10)."""
    return 10.0 * np.linspace(start, end, n)


def test_weights_drifting_steadily_are_unhealthy_in_a_short_run():
    n = 2000  # 20 s: a drift shows without the 200 s that late_early_ratio needs
    reason = weight_drift(history(n, y_c=np.ones(n), w=ramp_weights(n, 0.0, 0.4)))
    assert reason is not None and reason.startswith("weights drifting")


@pytest.mark.parametrize("case", ["converged", "small", "larger command", "V at V0"])
def test_weights_that_do_not_drift_pass(case):
    n = 2000
    y_c, w = np.ones(n), 10.0 * np.minimum(np.linspace(0, 1, n), 0.25)  # up, then it stays
    v = None
    if case == "small":  # growing, but within the floor of the bound
        w = ramp_weights(n, 0.0, 0.9 * DRIFT_FLOOR)
    elif case == "larger command":  # the weights grow with a command that grew
        w, y_c = ramp_weights(n, 0.0, 0.4), np.linspace(0.0, 1.0, n) ** 2 + 0.01
    elif case == "V at V0":  # ||V|| constant at its initial norm: no excursion
        v = np.full(n, 9.0)
    assert weight_drift(history(n, y_c=y_c, w=w, v=v)) is None


def test_validate_flags_a_network_that_makes_a_scenario_worse(r50):
    scenarios = {"nominal": r50.scenario("nominal"), "hold": r50.scenarios["hold-tracked-50%"]}
    rows = [{"scenario": "nominal", "nn": True, "rms_ideal_error": 1.0, "healthy": True,
             "reasons": []},
            {"scenario": "nominal", "nn": False, "rms_ideal_error": 0.9, "healthy": True,
             "reasons": []},
            {"scenario": "hold", "nn": True, "rms_ideal_error": 9.0,
             "rms_ideal_error_window": 0.5, "healthy": True, "reasons": []},
            {"scenario": "hold", "nn": False, "rms_ideal_error": 1.0,
             "rms_ideal_error_window": 0.46, "healthy": True, "reasons": []}]
    validation.judge_network(scenarios, rows)
    on, off, hold_on, hold_off = rows
    assert on["network_worse"] and not on["healthy"]  # 1.0 against 0.9: 11 % worse
    assert on["reasons"] == ["network worse than without it: 1 against 0.9 (more than 10 % "
                             "above)"]
    assert not hold_on["network_worse"] and hold_on["healthy"]  # the window: 8.7 % worse
    assert not off["network_worse"] and not hold_off["network_worse"]


def test_the_new_reasons_pass_the_committed_designs_good_runs(r50, r50_drivers):
    """Nominal, a noise level and the model corners of R-50 stay healthy under the verdict."""
    from nacgen import pipeline
    names = ["nominal", "noise-2", "uncertain-q0.5-d1.5", "doublet"]
    runs = pipeline.simulate_many(r50, [r50.scenarios[n] for n in names], r50_drivers)
    assert [s["reasons"] for _, s in runs] == [[]] * len(names)


def test_recover_classes_return_within_reach_after_saturating(r50):
    recover = r50.scenarios["recover-0"]
    t = np.arange(int(recover.duration / TS)) * TS
    y_c = recover.command.sample(t, r50.output)
    dc = r50.reach.dc_limit(r50.spec.actuator.magnitude_limit)
    assert np.max(y_c) > 1.5 * dc  # beyond reach ...
    assert y_c[-1] == 0.0 and recover.window > 0  # ... then back, scored after the return
    held = r50.scenarios["recover-50%"].command.sample(t, r50.output)[-1]
    assert 0 < held < dc
    sine = r50.scenarios["sine-crossover"]
    assert sine.command.omega == pytest.approx(2.7846, abs=1e-3)  # the NN-off loop's crossover


def test_operation_classes_can_be_left_out(r50):
    from nacgen import pipeline
    spec = replace(r50.spec, operation=replace(r50.spec.operation,
                                               exclude=("hold-infeasible", "recover-*")))
    names = set(pipeline.prepare_spec(spec, r50.source).scenarios)
    assert "hold-infeasible" not in names and not any(n.startswith("recover") for n in names)
    assert "hold-tracked-50%" in names


def test_a_difference_within_a_hundredth_of_the_command_is_not_a_worse_network(r50):
    """Both settled: 0.007 against 0.001 after a 5.35 peak is tracking either way; the same
    ratio on errors above the floor is a worse network."""
    scenarios = {"recover": r50.scenario("nominal")}
    for on_error, off_error, worse in ((0.007, 0.001, False), (0.7, 0.1, True)):
        rows = [{"scenario": "recover", "nn": nn, "rms_ideal_error": e, "max_abs_y_c": 5.35,
                 "healthy": True, "reasons": []}
                for nn, e in ((True, on_error), (False, off_error))]
        validation.judge_network(scenarios, rows)
        assert rows[0]["network_worse"] is worse and rows[0]["healthy"] is not worse


def test_a_known_unhealthy_class_is_judged_as_ever_and_expected_unhealthy(r50):
    from nacgen import pipeline
    from nacgen.errors import DesignFileError
    op = replace(r50.spec.operation, known_unhealthy=("sine-*",))
    known = pipeline.prepare_spec(replace(r50.spec, operation=op), r50.source)
    assert [n for n, s in known.scenarios.items() if not s.expect_healthy] == \
        [n for n, s in r50.scenarios.items() if not s.expect_healthy or n.startswith("sine-")]
    assert "known unhealthy" in known.scenarios["sine-crossover"].description
    typo = replace(r50.spec.operation, known_unhealthy=("sine-crosover",))
    with pytest.raises(DesignFileError, match="'sine-crosover' match no class"):
        pipeline.prepare_spec(replace(r50.spec, operation=typo), r50.source)
