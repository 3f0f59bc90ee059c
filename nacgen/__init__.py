"""nacgen: neural-network augmented adaptive output feedback, from equations to verified C.

The stages, one subpackage each: :mod:`nacgen.plant` -> :mod:`nacgen.design`
-> :mod:`nacgen.controller` -> :mod:`nacgen.codegen` -> :mod:`nacgen.native`
-> :mod:`nacgen.simulation`; :mod:`nacgen.pipeline` strings them together and
:mod:`nacgen.cli` is the command line over it.
"""

from nacgen.errors import NacgenError

__version__ = "0.2.0"
__all__ = ["NacgenError", "__version__"]
