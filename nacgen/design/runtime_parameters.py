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
"""

from __future__ import annotations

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
    """

    name: str
    unit: str
    rule: str
    design_key: str | None
    meaning: str
    scenario: str = "params"

    def default(self, spec) -> float:
        """Its default for the design ``spec``: the design-file key's value, or 1."""
        if self.design_key is None:
            return 1.0
        section, key = self.design_key.split(".")
        return float(getattr(getattr(spec, section), key))


#: The base runtime parameters, in the order of the step's ``params``.
RUNTIME_PARAMETERS: tuple[RuntimeParameter, ...] = (
    RuntimeParameter("nn_enabled", "", "flag", None, "the network's output on (1) or off (0)",
                     "nn"),
    RuntimeParameter("hedging_enabled", "", "flag", None, "the hedge (35) on (1) or off (0)",
                     "hedging"),
    RuntimeParameter("gamma_v", "", "gain", "adaptation.gamma_v", "learning rate of V (27)"),
    RuntimeParameter("gamma_w", "", "gain", "adaptation.gamma_w", "learning rate of W (27)"),
    RuntimeParameter("k", "", "gain", "adaptation.k",
                     "e-modification: damping towards (V0, W0) (27)"),
    RuntimeParameter("v_norm_bound", "", "limit", "adaptation.v_norm_bound",
                     "||V||_F after each update is at most this"),
    RuntimeParameter("w_norm_bound", "", "limit", "adaptation.w_norm_bound",
                     "||W||_F after each update is at most this"),
    RuntimeParameter("magnitude_limit", "input", "limit", "actuator.magnitude_limit",
                     "the hedge's estimate of the actuator's magnitude limit (35)", "actuator"),
    RuntimeParameter("rate_limit", "input/s", "limit", "actuator.rate_limit",
                     "the hedge's estimate of the actuator's rate limit (35)", "actuator"),
)

#: The base parameters' names, in order.
NAMES = tuple(p.name for p in RUNTIME_PARAMETERS)


def with_rule(rule: str) -> tuple[str, ...]:
    """The names of the parameters the guard checks by ``rule``, in the order of their
    design-file keys (the flags first, as declared): the order of the checks in every
    generated step since nacgen 0.1 (another order is another expression, other C)."""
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


def defaults(spec) -> dict[str, float]:
    """Name -> default of every base parameter for the design ``spec``."""
    return {p.name: p.default(spec) for p in RUNTIME_PARAMETERS}
