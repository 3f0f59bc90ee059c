"""The ``[true_plant]`` section of a design file: what the controller does not know.

::

    [true_plant]
    actuator_bandwidth = 12.0   # rad/s: an unmodelled second-order actuator in series
    actuator_damping = 0.6
    input_delay = 0.04          # s (default: the plant module's input_delay)
    input_gain = 0.9            # factor on the plant's input

Every key is a run quantity that may vary in the true plant
(:func:`nacgen.design.run_quantities.varying`), in model units. Every run of the design
inherits these values: the plant module's scenarios, the classes of operation nacgen
adds, Monte Carlo campaigns, margins and tune runs; a scenario that sets a quantity
itself overrides it there. The section is optional: without it the true plant is the
plant module's with the defaults of the declaration (no actuator, unit gain, no
disturbance). It is no part of the generated code.
"""

from __future__ import annotations

import dataclasses

from nacgen.design import run_quantities as rq
from nacgen.errors import refuse_unknown_keys


def _field(q: rq.RunQuantity):
    default = q.default if isinstance(q.default, float) else None
    return q.name, float | None, dataclasses.field(default=default)


def _from_table(cls, table, where: str = "true_plant"):
    """The section parsed and checked.

    Raises
    ------
    DesignFileError
        Not a table, an unknown key (with the closest known one), a value that is not a
        number inside its quantity's domain.
    """
    refuse_unknown_keys(table, [f.name for f in dataclasses.fields(cls)], where)
    return cls(**{k: rq.check_value(k, v, f"{where}.{k}") for k, v in table.items()})


TruePlantSpec = dataclasses.make_dataclass(
    "TruePlantSpec", [_field(q) for q in rq.own_fields("true_plant")], frozen=True,
    namespace={"from_table": classmethod(_from_table)})
TruePlantSpec.__module__ = __name__
TruePlantSpec.__doc__ = (
    "The true plant's run quantities (the optional section ``[true_plant]``); a field of "
    "None takes the design's value.\n\nFields\n------\n"
    + rq.describe(rq.own_fields("true_plant")))
