"""FMUs of a design: the controller step, and the true plant, as FMI 2.0 / 3.0 co-simulation.

:func:`~nacgen.fmi.build.build` makes one (``pipeline.fmu`` and ``nacgen fmu`` over it):
:mod:`nacgen.fmi.variables` derives the model variables from the design's layouts,
:mod:`nacgen.fmi.description` writes ``modelDescription.xml``, ``templates/`` hold the
C wrapper (a core with the state machine, the FMI 2 and 3 interfaces over it, a model per
kind), ``headers/`` the standard's C headers (BSD 2-Clause, ``headers/LICENSE.txt``).
"""

from nacgen.fmi.build import FMI_VERSIONS, KINDS, Fmu, build, write

__all__ = ["FMI_VERSIONS", "KINDS", "Fmu", "build", "write"]
