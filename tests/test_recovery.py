"""R-50 after saturation (issue 18): a command beyond the plant's reach held 60 s, then 0 for
120 s. The committed design lets go: the actuator leaves its limit within 10 s of the
return and the last 30 s track y_ideal within 0.3 deg; the design without the hold pause
latches up, and the verdict says so."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from nacgen import pipeline
from nacgen.controller.status import Status
from nacgen.simulation.health import ideal_response
from nacgen.simulation.scenarios import StepCommand

RETURN = 61.0  # s: the command goes back to 0
DURATION = 181.0


def latch_run(design, amplitude_deg: float):
    nominal = design.scenario("nominal")
    return replace(nominal, name=f"latch-{amplitude_deg:g}", duration=DURATION, window=30.0,
                   command=StepCommand((0.0, 1.0, RETURN), (0.0, amplitude_deg, 0.0)))


def after_return(design, history) -> tuple[float, float]:
    """(s from the return to the last limited sample, rms(y_ideal - y) of the last 30 s, deg)."""
    status = history.diagnostic("status").astype(int)
    limited = (status & int(Status.ACTUATOR_LIMITED)) > 0
    after = history.t >= RETURN
    last = np.flatnonzero(limited & after)
    leave = float(history.t[last[-1]] - RETURN) if last.size else 0.0
    y_ideal = ideal_response(design.linear.reference_model, history.y_c, float(history.y[0]))
    tail = history.t >= DURATION - 30.0
    rms = float(np.sqrt(np.mean((y_ideal[tail] - history.y[tail]) ** 2)))
    return leave, float(np.degrees(rms))


@pytest.mark.parametrize("amplitude", [3.0, 6.0])
def test_the_committed_r50_lets_go_after_saturating(r50, r50_drivers, amplitude):
    (history, summary), = pipeline.simulate_many(r50, [latch_run(r50, amplitude)], r50_drivers)
    dc_limit = r50.reach.dc_limit(r50.spec.actuator.magnitude_limit)
    assert np.radians(amplitude) > dc_limit  # beyond reach (2.67 deg): the paper's law saturates
    leave, rms = after_return(r50, history)
    assert leave <= 10.0
    assert rms <= 0.3
    assert summary["healthy"], summary["reasons"]


def test_the_paper_law_latches_up_and_the_verdict_says_so(r50):
    """The same design with the hold pause off (the paper's weight law as it stands)."""
    ad = replace(r50.spec.adaptation, hold_time=0.0)
    plain = pipeline.prepare_spec(replace(r50.spec, adaptation=ad), r50.source)
    drivers = pipeline.fresh_drivers(plain)
    (history, summary), = pipeline.simulate_many(plain, [latch_run(plain, 6.0)], drivers)
    leave, rms = after_return(plain, history)
    assert leave > 100.0 and rms > 1.0  # pinned at the limit to the end, theta off zero
    assert not summary["healthy"]
    assert any(r.startswith("latch-up") for r in summary["reasons"]), summary["reasons"]
