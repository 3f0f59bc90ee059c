"""Design: the design file (spec) and the linear parts of the controller."""

from nacgen import lazy

#: The public names and their modules (imported on first use: the command line reads
#: ``nacgen.design.spec``'s choices without the linear design's numerics).
_EXPORTS = {"DesignSpec": "spec", "load_design": "spec", "LinearDesign": "linear",
            "linear_design": "linear"}
__all__ = sorted(_EXPORTS)
__getattr__ = lazy.exports(__name__, _EXPORTS)
