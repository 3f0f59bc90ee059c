"""The objective of ``nacgen tune``: the worst case over the design's library, with penalties.

One evaluation runs every scenario of the library (the classes of operation included) with
the network on and off, and the nominal scenario at the delay floor, in the generated C.
With ``e_s`` the ideal error of scenario s (over its scoring window when it has one; for a
scenario with its own actuator limits the error against the hedged reference,
:func:`error_of`) in the unit shown:

* ``tracking = max_s e_s / n_s`` over the scenarios not excluded (``[tune] exclude``) that
  expect to be healthy, with the network on, ``n_s`` the scenario's target
  (``[tune] targets``, by name pattern) or else the starting design's error: the worst
  error relative to what is asked (1 when every target is met, or nothing got worse);
* ``unhealthy``: 1 per run that expects health and is not healthy (network on);
* ``wrong_side``: the share of each hold spent on the wrong side of zero, summed;
* ``rate_limited``: the share of samples beyond 5 % with the actuator limited, summed over
  the noise scenarios with the design's own actuator;
* ``network_worse``: ``max(0, e_on / e_off - 1)`` summed over the scored scenarios (the
  network must never be worse than without; a difference within a hundredth of the
  command's peak counts 0: :func:`~nacgen.simulation.metrics.network_excess`);
* ``network_benefit``: ``max(0, network_factor e_on / e_off - 1)`` on the nominal scenario
  (``[tune] network_factor``: how many times better the network must make it);
* ``drift``: ``max(0, late_early_ratio - 1.2)`` summed over the long runs;
* ``delay_floor``: 1 when the nominal run with ``delay_floor`` s of input delay is unhealthy
  or its ideal error is more than 3 times the nominal's.

``objective = tracking + sum of the penalties``; a design that cannot be built scores
:data:`FAILED` with the reason.
"""

from __future__ import annotations

import fnmatch
from dataclasses import dataclass, field, replace

from nacgen.simulation.metrics import network_excess, scored_error
from nacgen.simulation.scenarios import Scenario

#: The score of a candidate that cannot be built (its poles cannot be placed, ...).
FAILED = 1e6
#: Allowed share of samples with the actuator limited in a noise scenario.
RATE_SHARE = 0.05
#: Allowed late-over-early error ratio of a long run.
DRIFT_RATIO = 1.2
#: The delay-floor run may have at most this many times the nominal ideal error.
DELAY_FACTOR = 3.0
#: A ratio term of one scenario counts at most this much (a near-zero error without the
#: network must not swamp every other term).
RATIO_CAP = 10.0
#: Name of the delay-floor run.
DELAY_RUN = "nominal-at-delay-floor"
#: nacgen 0.2's name of :func:`~nacgen.simulation.metrics.scored_error`.
error_of = scored_error


@dataclass(frozen=True)
class Evaluation:
    """One candidate's score: ``objective``, its ``terms`` and the rows behind them."""

    objective: float
    terms: dict = field(default_factory=dict)
    rows: tuple = ()
    error: str | None = None
    errors: dict = field(default_factory=dict)  # scenario -> the error scored (network on)


def matches(name: str, patterns) -> bool:
    """Whether scenario ``name`` matches one of ``patterns`` (shell-style, ``*`` a prefix)."""
    return any(fnmatch.fnmatchcase(name, p) for p in patterns)


def plan(scenarios: dict[str, Scenario], delay_floor: float) -> list[Scenario]:
    """The runs of one evaluation: each scenario with the network on and off, then the
    nominal at the delay floor (when there is one)."""
    runs = []
    for s in scenarios.values():
        runs += [replace(s, nn=True), replace(s, nn=False)]
    if delay_floor > 0:
        runs.append(replace(scenarios["nominal"], name=DELAY_RUN, input_delay=delay_floor))
    return runs


def normalisers(scenarios: dict[str, Scenario], errors: dict[str, float], targets: dict
                ) -> dict[str, float]:
    """Each scenario's scale of error: its ``[tune] targets`` entry (the first pattern that
    matches), else ``errors`` (the starting design's error: "no worse than the start")."""
    out = {}
    for name in scenarios:
        match = next((v for p, v in targets.items() if matches(name, (p,))), None)
        out[name] = float(match) if match is not None else errors.get(name, 1.0)
    return out


def score(scenarios: dict[str, Scenario], rows: list[dict], tune, norms: dict | None
          ) -> Evaluation:
    """The objective of the module docstring from the rows of :func:`plan`'s runs.

    ``tune`` is the design's :class:`~nacgen.design.spec.TuneSpec`; ``norms`` the scale of
    each scenario's error (:func:`normalisers`; None for the starting design, scaled by
    its targets and its own errors).
    """
    on = {r["scenario"]: r for r in rows if r["nn"] and r["scenario"] != DELAY_RUN}
    off = {r["scenario"]: r for r in rows if not r["nn"]}
    terms = dict.fromkeys(("tracking", "unhealthy", "wrong_side", "rate_limited",
                           "network_worse", "network_benefit", "drift", "delay_floor"), 0.0)
    errors = {name: scored_error(on[name], s) for name, s in scenarios.items()}
    norms = norms if norms is not None else normalisers(scenarios, errors, tune.targets)
    worst = None
    for name, s in scenarios.items():
        row = on[name]
        if s.expect_healthy and not row["healthy"]:
            terms["unhealthy"] += 1.0
        if s.window:
            terms["wrong_side"] += row["wrong_side_s"] / s.duration
        if s.noise is not None and s.actuator is None:
            terms["rate_limited"] += max(0.0, row["count_actuator_limited"] / row["steps"]
                                         - RATE_SHARE)
        if row["late_early_ratio"] is not None:
            terms["drift"] += max(0.0, row["late_early_ratio"] - DRIFT_RATIO)
        if matches(name, tune.exclude) or not s.expect_healthy:
            continue
        relative = errors[name] / max(norms[name], 1e-12)
        if worst is None or relative > terms["tracking"]:
            terms["tracking"], worst = relative, name
        terms["network_worse"] += min(RATIO_CAP, network_excess(row, off[name], s))
    off_nominal = scored_error(off["nominal"], scenarios["nominal"])
    if off_nominal > 0:
        terms["network_benefit"] = min(RATIO_CAP, max(
            0.0, tune.network_factor * errors["nominal"] / off_nominal - 1.0))
    if tune.delay_floor > 0:
        delayed = next(r for r in rows if r["scenario"] == DELAY_RUN)
        bad = (not delayed["healthy"]
               or delayed["rms_ideal_error"] > DELAY_FACTOR * on["nominal"]["rms_ideal_error"])
        terms["delay_floor"] = 1.0 if bad else 0.0
    total = sum(terms.values())
    return Evaluation(total, {**terms, "worst": worst}, tuple(rows), errors=errors)
