"""Moved: the numpy reference step is :mod:`nacgen.verify.numpy_step`.

Kept for scripts that import ``benchmarks.numpy_step``; removed in nacgen 0.3.
"""

import warnings

from nacgen.errors import NacgenDeprecationWarning
from nacgen.verify.numpy_step import *  # noqa: F403
from nacgen.verify.numpy_step import ReferenceStep, check_model  # noqa: F401

warnings.warn("benchmarks.numpy_step is deprecated (removed in nacgen 0.3): use "
              "nacgen.verify.numpy_step", NacgenDeprecationWarning, stacklevel=2)
