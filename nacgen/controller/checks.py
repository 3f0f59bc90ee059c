"""Checks of a built step before any code is generated: a design the guard would reject at
every sample, or whose sizes exceed what the C drivers hold, or that its precision cannot
carry, is refused with one line."""

from __future__ import annotations

import numpy as np

from nacgen.controller.guard import parameter_violation
from nacgen.controller.inversion import is_affine
from nacgen.controller.status import UNHEALTHY, Status
from nacgen.controller.step import STATUS_INDEX, ControllerStep
from nacgen.design import runtime_parameters
from nacgen.design.spec import DesignSpec
from nacgen.errors import DesignCheckError
from nacgen.plant.model import ApproximateModel

#: Where each base runtime parameter's default comes from in the design file.
DESIGN_KEYS = runtime_parameters.design_keys()


def check_defaults(step: ControllerStep) -> None:
    """Every runtime parameter's default is one the guard accepts.

    Raises
    ------
    DesignCheckError
        Naming the design-file key (or the model's estimate) and the rule.
    """
    for name, value in zip(step.param_layout.names, step.default_params, strict=True):
        why = parameter_violation(name, float(value))
        if why:
            where = DESIGN_KEYS.get(name, f"the model's nominal {name}")
            raise DesignCheckError(f"{where} = {value:g} is {why}: the step's guard would "
                                   f"reject every sample")


def check_first_sample(step: ControllerStep, y0: float, n_ybar: int) -> None:
    """One sample from rest at the plant's initial output is accepted with finite outputs.

    Catches what no single key shows: constants of the step that overflow, an
    initial state the integrity check refuses, a model that is NaN at rest.

    Raises
    ------
    DesignCheckError
        The status of that sample, or the first non-finite output.
    """
    out = step.function(step.initial_state(y0), y0, np.zeros(n_ybar), y0, step.default_params)
    state, delta_c, diag = (np.array(o, dtype=float).ravel() for o in out)
    status = int(diag[STATUS_INDEX]) if np.isfinite(diag[STATUS_INDEX]) else -1
    bad = [bit.key for bit in Status if status >= 0 and status & bit & UNHEALTHY]
    if status < 0 or bad or not (np.all(np.isfinite(state)) and np.isfinite(delta_c[0])
                                 and np.all(np.isfinite(diag))):
        why = ", ".join(bad) if bad else "non-finite outputs"
        raise DesignCheckError(f"the step rejects its first sample from rest ({why}): a design "
                               "value is out of range (check target.b0, the gains and limits)")


#: Smallest Newton tolerance of a float generation: 8 float epsilons. A float residual
#: of the inversion is of the order of the float epsilon, so a tighter test fails at
#: nearly every sample and the step holds its command (measured on the committed
#: non-affine r = 2 design with the file's 1e-9: 119 of 300 random samples fell back; 1e-6: none).
FLOAT_NEWTON_TOLERANCE = 8 * float(np.finfo(np.float32).eps)


def check_precision(spec: DesignSpec, model: ApproximateModel, precision: str) -> None:
    """The design can be generated in ``precision``.

    Raises
    ------
    DesignCheckError
        (float) The inversion is by Newton iterations and ``inversion.tolerance`` is below
        :data:`FLOAT_NEWTON_TOLERANCE`.
    """
    tolerance = spec.inversion.tolerance
    if precision == "float" and not is_affine(model) and tolerance < FLOAT_NEWTON_TOLERANCE:
        raise DesignCheckError(f"inversion.tolerance = {tolerance:g} is below what a float "
                               f"Newton residual reaches ({FLOAT_NEWTON_TOLERANCE:.2g}): raise "
                               f"it for a float generation")
