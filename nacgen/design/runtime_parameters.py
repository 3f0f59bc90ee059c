"""The runtime parameters of the step: ONE declaration of each, from which every list derives.

A runtime parameter is an input of the generated step (``params``), changed without
regenerating the code. Each :class:`RuntimeParameter` says its unit, where its default
comes from (a design-file key), the guard's rule for its range, and how a scenario sets
it. Derived from :data:`RUNTIME_PARAMETERS`: the step's parameter layout and defaults
(:mod:`nacgen.controller.step`), the guard's checks (:mod:`nacgen.controller.guard`),
the design-file key named when a default is refused (:mod:`nacgen.controller.checks`)
and the keys that leave the generated code alone (:data:`nacgen.design.spec.RUNTIME_KEYS`).

Every runtime parameter may vary in a scenario (``params``, or the field ``scenario``
names), in ``[uncertainty.params]`` and by ``--set NAME=VALUE``. The model's estimates
(``M_q_hat``...) follow these in the layout; the plant module declares them
(:class:`~nacgen.plant.ApproximateModel`), each any finite number.

A parameter of an option of the step (docs/extensions.md) exists only in a design that
switches the option on (its ``when``): a design that uses none of the options keeps the
parameter layout, and so the generated code, it had before they existed. A ``switch``
parameter's design-file key also switches its option (0: off), so the design record keeps
only whether it is on (:func:`nacgen.design.spec.structural_dict`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

#: The guard's rules: (lowest value, lowest excluded, highest value or None); every
#: parameter is also finite and within the guard's PARAM_BOUND.
RULES = {"flag": (0.0, False, 1.0), "gain": (0.0, False, None), "limit": (0.0, True, None)}
#: What a rule reads as in messages and documentation.
RULE_TEXT = {"flag": "a flag in [0, 1]", "gain": "a gain >= 0", "limit": "a limit or bound > 0"}


@dataclass(frozen=True)
class RuntimeParameter:
    """One runtime parameter of the step.

    Attributes
    ----------
    name : str
        Its name in ``params``, the C macro ``NAME_PARAM_<NAME>``, scenarios and ``--set``.
    unit : str
    rule : {"flag", "gain", "limit"}
        The guard's range (:data:`RULES`).
    design_key : str or None
        The design-file key of its default (``adaptation.gamma_v``); None: 1 (on).
    meaning : str
    scenario : str
        The Scenario field that sets it (``nn``, ``hedging``, ``actuator``), else ``params``.
    when : callable or None
        ``when(spec)``: whether the design has this parameter (its option is on); None:
        every design has it.
    switch : bool
        Its design-file key is also the option's switch (0: off, so the parameter, a limit
        > 0, is absent).
    """

    name: str
    unit: str
    rule: str
    design_key: str | None
    meaning: str
    scenario: str = "params"
    when: Callable | None = None
    switch: bool = False

    def present(self, spec) -> bool:
        """Whether the design ``spec`` has this parameter."""
        return self.when is None or bool(self.when(spec))

    def default(self, spec) -> float:
        """Its default for the design ``spec``: the design-file key's value, or 1."""
        if self.design_key is None:
            return 1.0
        section, key = self.design_key.split(".")
        return float(getattr(getattr(spec, section), key))


#: The base runtime parameters, in the order of the step's ``params``.
RUNTIME_PARAMETERS: tuple[RuntimeParameter, ...] = (
    RuntimeParameter("nn_enabled", "", "flag", None, "the network's output: 1 on, 0 off",
                     "nn"),
    RuntimeParameter("hedging_enabled", "", "flag", None, "the hedge (35): 1 on, 0 off",
                     "hedging"),
    RuntimeParameter("gamma_v", "", "gain", "adaptation.gamma_v", "learning rate of V (27)"),
    RuntimeParameter("gamma_w", "", "gain", "adaptation.gamma_w", "learning rate of W (27)"),
    RuntimeParameter("k", "", "gain", "adaptation.k",
                     "damping towards (V0, W0) (27): a sigma-modification"),
    RuntimeParameter("v_norm_bound", "", "limit", "adaptation.v_norm_bound",
                     "||V||_F after each update is at most this"),
    RuntimeParameter("w_norm_bound", "", "limit", "adaptation.w_norm_bound",
                     "||W||_F after each update is at most this"),
    RuntimeParameter("magnitude_limit", "input", "limit", "actuator.magnitude_limit",
                     "the hedge's estimate of the actuator's magnitude limit (35)", "actuator"),
    RuntimeParameter("rate_limit", "input/s", "limit", "actuator.rate_limit",
                     "the hedge's estimate of the actuator's rate limit (35)", "actuator"),
    # the options' parameters (docs/extensions.md), each only where its option is on
    RuntimeParameter("limited_leak", "", "gain", "adaptation.limited_leak",
                     "anti-windup: the damping k times (1 + this) while limited",
                     when=lambda spec: spec.adaptation.limited == "leak"),
    RuntimeParameter("hold_time", "s", "limit", "adaptation.hold_time",
                     "adaptation pauses after the command has been held this long",
                     when=lambda spec: spec.adaptation.hold_time > 0, switch=True),
    RuntimeParameter("hold_ramp", "s", "limit", "adaptation.hold_ramp",
                     "the pause's ramp: training fades to 0 over this",
                     when=lambda spec: spec.adaptation.hold_time > 0),
    RuntimeParameter("gamma_q", "", "gain", "adaptation.gamma_q",
                     "Q-modification: the gain of the window's fit in the law of W",
                     when=lambda spec: spec.adaptation.q_window > 0),
    RuntimeParameter("gamma_cl", "", "gain", "adaptation.gamma_cl",
                     "concurrent learning: the gain of the recorded points in the law of W",
                     when=lambda spec: spec.adaptation.cl_points > 0),
    RuntimeParameter("integral_bound", "output s", "limit", "compensator.integral_bound",
                     "|integrator state| after each update is at most this",
                     when=lambda spec: spec.compensator.integral_bound > 0, switch=True),
)

#: Every declared parameter's name, in order (a design has those of :func:`names`).
NAMES = tuple(p.name for p in RUNTIME_PARAMETERS)


def present(spec) -> tuple[RuntimeParameter, ...]:
    """The parameters the design ``spec`` has, in the order of the step's ``params``."""
    return tuple(p for p in RUNTIME_PARAMETERS if p.present(spec))


def names(spec) -> tuple[str, ...]:
    """The names of the parameters the design ``spec`` has, in order."""
    return tuple(p.name for p in present(spec))


def with_rule(rule: str) -> tuple[str, ...]:
    """The names of the parameters the guard checks by ``rule``, in the order of their
    design-file keys (the flags first, as declared): the order of the checks in every
    generated step since nacgen 0.1 (another order is another expression, other C).
    Every declared parameter: the guard checks those a step has."""
    if rule not in RULES:
        raise ValueError(f"unknown rule {rule!r}: one of {tuple(RULES)}")
    chosen = [p for p in RUNTIME_PARAMETERS if p.rule == rule]
    return tuple(p.name for p in sorted(chosen, key=lambda p: p.design_key or ""))


def design_keys() -> dict[str, str]:
    """Parameter name -> the design-file key of its default (the parameters that have one)."""
    return {p.name: p.design_key for p in RUNTIME_PARAMETERS if p.design_key}


def runtime_keys() -> dict[str, tuple[str, ...]]:
    """Design-file section -> its keys that only set defaults of runtime parameters."""
    out: dict[str, tuple[str, ...]] = {}
    for key in design_keys().values():
        section, name = key.split(".")
        out[section] = (*out.get(section, ()), name)
    return out


def switches() -> tuple[RuntimeParameter, ...]:
    """The parameters whose design-file key also switches their option."""
    return tuple(p for p in RUNTIME_PARAMETERS if p.switch)


def defaults(spec) -> dict[str, float]:
    """Name -> default of every parameter the design ``spec`` has."""
    return {p.name: p.default(spec) for p in present(spec)}
