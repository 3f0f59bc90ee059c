"""Runs a study script from its old path in ``design/`` (nacgen 0.2; removed in 0.3).

The studies (scripts and their outputs) moved to ``design/studies/`` so that ``design/``
holds the design files only. The thin file left at each old path runs this module,
given the old path as ``OLD_PATH``; it warns (DeprecationWarning) and runs the script of
the same name here, with the same arguments.
"""

from __future__ import annotations

import runpy
import sys
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent


def run_moved(old: str) -> None:
    """Warn that the script ``old`` moved, then run its new copy as ``__main__``."""
    new = HERE / Path(old).name
    warnings.warn(f"design/{new.name} moved to design/studies/{new.name} (the old path is "
                  "deprecated, removed in nacgen 0.3): run that", DeprecationWarning,
                  stacklevel=2)
    sys.argv[0] = str(new)
    runpy.run_path(str(new), run_name="__main__")


if __name__ == "__main__":
    OLD = globals().get("OLD_PATH")  # given by the thin file at the old path
    if OLD is None or Path(OLD).name == Path(__file__).name:
        raise SystemExit("moved.py runs a study from its old path: run the study itself")
    run_moved(OLD)
