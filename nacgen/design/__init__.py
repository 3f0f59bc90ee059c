"""Design: the design file (spec) and the linear parts of the controller."""

from nacgen.design.linear import LinearDesign, linear_design
from nacgen.design.spec import DesignSpec, load_design

__all__ = ["DesignSpec", "LinearDesign", "linear_design", "load_design"]
