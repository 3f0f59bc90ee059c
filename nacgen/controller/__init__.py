"""The symbolic controller: network, inversion, hedge and the whole step."""

from nacgen.controller.step import DIAGNOSTICS, ControllerStep, build_step

__all__ = ["DIAGNOSTICS", "ControllerStep", "build_step"]
