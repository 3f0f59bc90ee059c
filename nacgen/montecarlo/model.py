"""A design's uncertainty model, ready to sample: run i of seed S -> its values and Scenario.

Run ``i`` of a campaign of seed ``S`` draws from ``SeedSequence(S, spawn_key=(i,))``
(the i-th child of ``SeedSequence(S).spawn(N)`` for every N > i), in a fixed
order: the quantities of ``[uncertainty]`` in the file's order (one uniform
number each), the random command if any, then the seed of the run's noise. A
run's values therefore depend on (S, i) alone: not on the worker count, the
chunking, the scheduler or a resumption.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, replace

import numpy as np

from nacgen.design import run_quantities
from nacgen.design.uncertainty import Quantity, UncertaintySpec
from nacgen.errors import DesignFileError, NacgenError, closest
from nacgen.montecarlo.command_signals import random_profile
from nacgen.plant.discrete import split_delay
from nacgen.simulation.scenarios import Noise, Scale, Scenario
from nacgen.simulation.setup import MAX_RUN_STEPS


def run_seed_sequence(seed: int, index: int) -> np.random.SeedSequence:
    """The seed sequence of run ``index``: ``SeedSequence(seed, spawn_key=(index,))``."""
    return np.random.SeedSequence(seed, spawn_key=(index,))


def run_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of run ``index`` (PCG64 seeded by :func:`run_seed_sequence`)."""
    return np.random.default_rng(run_seed_sequence(seed, index))


@dataclass(frozen=True)
class RunDraw:
    """One sampled run: its index, sampled values (by column) and the scenario to run."""

    index: int
    values: dict[str, float]
    scenario: Scenario


def _uncertainty(prepared) -> UncertaintySpec:
    unc = prepared.spec.uncertainty
    if unc is None:
        raise DesignFileError(f"{prepared.source}: no [uncertainty] section: a Monte Carlo "
                              "campaign needs one (see design/README.md)")
    return unc


def check_model(prepared) -> None:
    """Check ``[uncertainty]`` against the design: scenario, names, delays, run length.

    Raises
    ------
    DesignFileError
        One line naming the quantity at fault (with a "did you mean").
    """
    unc = _uncertainty(prepared)
    where = f"{prepared.source}: uncertainty"
    if unc.scenario not in prepared.scenarios:
        raise DesignFileError(f"{where}.scenario: unknown scenario {unc.scenario!r}"
                              f"{closest(unc.scenario, prepared.scenarios)}; known: "
                              f"{', '.join(prepared.scenarios)}")
    known = {"plant": prepared.plant.parameter_names,
             "params": prepared.step.param_layout.names}
    owner = {"plant": f"plant {prepared.plant.name!r} has", "params": "the step has"}
    for q in unc.quantities:
        if q.group in known and q.name not in known[q.group]:
            names = known[q.group]
            raise DesignFileError(f"{where}.{q.group}.{q.name}: {owner[q.group]} no parameter "
                                  f"{q.name!r}{closest(q.name, names)}; known: "
                                  f"{', '.join(names) or 'none'}")
    base = prepared.scenario(unc.scenario, duration=unc.duration)
    ts = prepared.spec.sample_time
    steps = int(round(base.duration / ts))
    if not 1 <= steps <= MAX_RUN_STEPS:
        raise DesignFileError(f"{where}.duration: {base.duration:g} s is {steps} samples; a "
                              f"run holds 1..{MAX_RUN_STEPS}")
    for q in unc.quantities:
        if q.column == "input_delay":
            for end in q.distribution.support:
                try:
                    split_delay(end, ts, prepared.spec.plant_substeps, f"{where}.input_delay:")
                except NacgenError as exc:
                    raise DesignFileError(str(exc)) from None
    if base.actuator is not None:
        clash = [q.column for q in unc.quantities if q.column in
                 ("params.magnitude_limit", "params.rate_limit")]
        if clash:
            raise DesignFileError(f"{where}.{clash[0]}: scenario {base.name!r} sets the actuator "
                                  "limits, which replace this estimate: sample magnitude_limit "
                                  "or rate_limit (true limits and estimate) instead")


def _override(q: Quantity, value: float):
    return Scale(value) if q.factor else value


class CampaignModel:
    """The uncertainty model of a prepared design: samples runs as Scenarios.

    Parameters
    ----------
    prepared : PreparedDesign
        A design with an ``[uncertainty]`` section (checked by :func:`check_model`).
    """

    def __init__(self, prepared):
        check_model(prepared)
        self.prepared = prepared
        self.spec = _uncertainty(prepared)
        self.base = prepared.scenario(self.spec.scenario, duration=self.spec.duration)

    @property
    def columns(self) -> tuple[str, ...]:
        """The sampled columns, in draw order."""
        return self.spec.columns

    @property
    def steps(self) -> int:
        """Controller samples of every run (the base scenario's duration)."""
        return int(round(self.base.duration / self.prepared.spec.sample_time))

    def digest(self) -> str:
        """SHA-256 of what decides the sampled runs: the base scenario, the uncertainty and
        the true plant the runs inherit.

        Workers check it against their own load of the design, so a campaign
        never mixes two versions of a design or of its scenario library.
        """
        text = repr((self.base, self.spec, self.prepared.spec.sample_time,
                     self.prepared.spec.plant_substeps, self.prepared.spec.true_plant))
        return hashlib.sha256(text.encode()).hexdigest()

    def sample(self, seed: int, index: int) -> RunDraw:
        """Run ``index`` of seed ``seed``: its values and its Scenario."""
        rng = run_rng(seed, index)
        values = {q.column: q.distribution.draw(rng) for q in self.spec.quantities}
        command = self.base.command if self.spec.command is None else \
            random_profile(rng, self.spec.command, self.base.duration)
        noise_seed = int(rng.integers(2 ** 63))  # drawn always: the stream's use is fixed
        return RunDraw(index, values, self.scenario(index, values, command, noise_seed))

    def scenario(self, index: int, values: dict[str, float], command, noise_seed: int
                 ) -> Scenario:
        """The base scenario with the sampled ``values``, ``command`` and noise seed."""
        base, run = self.base, {}
        params, plant_params = dict(base.params), dict(base.plant_params)
        for q in self.spec.quantities:
            value = values[q.column]
            if q.group == "plant":
                plant_params[q.name] = _override(q, value)
            elif q.group == "params":
                params[q.name] = _override(q, value)
            else:
                run[q.name] = value
        limits = base.actuator or (self.prepared.spec.actuator.magnitude_limit,
                                   self.prepared.spec.actuator.rate_limit)
        actuator = base.actuator
        if any(k in run for k in run_quantities.grouped("actuator")):
            actuator = tuple(run.get(k, v) for k, v in
                             zip(run_quantities.grouped("actuator"), limits, strict=True))
        noise = base.noise
        if noise is not None or any(k in run for k in run_quantities.grouped("noise")):
            noise = Noise(run.get("noise_y", noise.y_std if noise else 0.0),
                          run.get("noise_ybar", noise.ybar_std if noise else 0.0), noise_seed)
        settings = {q.name: run[q.name] for q in run_quantities.own_fields("scenario")
                    if q.name in run}
        return replace(base, name=f"{base.name}#{index}",
                       description=f"Monte Carlo run {index} of {base.name!r}", command=command,
                       params=params, plant_params=plant_params, actuator=actuator, noise=noise,
                       **settings)

    def describe(self) -> list[str]:
        """Lines for a summary: the base scenario, the command, each quantity."""
        command = self.spec.command.describe() if self.spec.command else "the scenario's"
        return [f"base scenario {self.base.name!r}, {self.base.duration:g} s per run",
                f"command: {command}", *(q.describe() for q in self.spec.quantities)]

