"""Deprecated alias of :mod:`nacgen.montecarlo.command_signals` (removed in nacgen 0.3).

The random command signals of a campaign; renamed so that it is not confused with
:mod:`nacgen.montecarlo.command`, the ``nacgen montecarlo`` command.
"""

from nacgen.compat import moved_module
from nacgen.montecarlo.command_signals import random_profile

__all__ = ["random_profile"]

moved_module(__name__)
