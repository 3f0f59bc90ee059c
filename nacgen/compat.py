"""Names of nacgen 0.1 that moved, kept working for one release with a deprecation warning.

Everything a user of 0.1 wrote (design files, plant modules, scripts reading the
JSON output) keeps working in 0.2; each old name warns once where it is used and
will be removed in 0.3. This module is the only place that knows the old names.

* :func:`moved_reference`: ``module:function`` references of design files whose
  target moved out of the package into the repository's ``design/`` folder
  (the table is data: ``design/moved_references.toml``; an installed nacgen has that
  folder's design files under ``<prefix>/share/nacgen/design``, :func:`designs_folder`);
* :func:`model_keywords`: the keyword names of :class:`~nacgen.plant.ApproximateModel`;
* :func:`scale_string`: ``"x0.5"`` runtime-parameter factors (now :class:`Scale`);
* :func:`command_keyword`: ``values_deg=`` / ``amplitude_deg=`` of the commands;
* :func:`deprecated_metric_aliases`: the ``*_deg`` keys of the metrics;
* :data:`SCENARIO_POSITIONAL`: the positional order of a Scenario's fields;
* :data:`MOVED_MODULES`, :func:`moved_module`: modules of nacgen that were renamed (the
  old module stays as a thin alias that warns).
"""

from __future__ import annotations

import math
import re
import site
import sys
import sysconfig
import tomllib
import warnings
from pathlib import Path

from nacgen.errors import NacgenDeprecationWarning, NacgenError

#: Renamed modules of nacgen: old name -> new name. The old module re-exports the new
#: one's public names and warns when imported (:func:`moved_module`); the API reference
#: leaves it out.
MOVED_MODULES = {
    "nacgen.montecarlo.commands": "nacgen.montecarlo.command_signals",  # beside command.py
}


def moved_module(old: str) -> None:
    """Warn that module ``old`` (a key of :data:`MOVED_MODULES`) is now the new name."""
    warnings.warn(f"{old} is deprecated (removed in nacgen 0.3): import "
                  f"{MOVED_MODULES[old]}", NacgenDeprecationWarning, stacklevel=3)

#: Where the moved modules are in a checkout of nacgen, with the table of moves.
REPOSITORY_DESIGNS = Path(__file__).resolve().parents[1] / "design"
#: The table of moves, in the designs folder.
MOVED_TABLE_NAME = "moved_references.toml"
#: Where ``pip install`` puts the design folder (pyproject's data-files), under a prefix.
INSTALLED_DESIGNS = Path("share") / "nacgen" / "design"


def designs_folder() -> Path:
    """The committed designs: the checkout's ``design/``, else the installed copy.

    A checkout (or an editable install) has ``design/`` beside the package; a wheel
    installs its design files and plant modules under ``<prefix>/share/nacgen/design``
    (the prefix the package is installed under, that of the environment, or the user
    base of ``pip install --user``).
    """
    if (REPOSITORY_DESIGNS / MOVED_TABLE_NAME).is_file():
        return REPOSITORY_DESIGNS
    package = Path(__file__).resolve().parent
    # <prefix>/lib/pythonX.Y/site-packages/nacgen (POSIX), <prefix>/Lib/site-packages/nacgen
    prefixes = [*package.parents[2:4], sysconfig.get_path("data"), sys.prefix,
                site.getuserbase()]
    for prefix in prefixes:
        candidate = Path(prefix) / INSTALLED_DESIGNS
        if (candidate / MOVED_TABLE_NAME).is_file():
            return candidate
    return REPOSITORY_DESIGNS

_OLD_MODEL_KEYWORDS = {"theta": "parameters", "theta_names": "parameter_names",
                       "theta_nominal": "parameter_nominal"}
_SCALE = re.compile(r"x([0-9.eE+-]+)")


def _warn(old: str, new: str) -> None:
    warnings.warn(f"{old} is deprecated (removed in nacgen 0.3): use {new}",
                  NacgenDeprecationWarning,
                  stacklevel=4)


def _moves() -> dict[str, str]:
    try:
        table = (designs_folder() / MOVED_TABLE_NAME).read_text(encoding="utf-8")
        return dict(tomllib.loads(table)["references"])
    except (OSError, tomllib.TOMLDecodeError, KeyError):
        return {}


def moved_reference(reference: str) -> tuple[Path, str] | None:
    """``(file, attribute)`` where a moved 0.1 reference now lives, or None if it did not move.

    Raises
    ------
    NacgenError
        The reference moved but its file is not in this installation's designs
        folder (:func:`designs_folder`): the message says where it went.
    """
    target = _moves().get(reference)
    if target is None:
        return None
    file, _, attr = target.partition(":")
    path = designs_folder() / file
    if not path.is_file():
        raise NacgenError(f"reference {reference!r} moved to design/{target} in nacgen 0.2; "
                          f"copy that file beside your design file and write '{target}'")
    _warn(f"the design-file reference {reference!r}", f"'{target}' ({path}: copy it "
          "beside your design file)")
    return path, attr


def model_keywords(values: dict, old: dict) -> dict:
    """The ApproximateModel arguments, with 0.1's keyword names mapped to the new ones.

    Raises
    ------
    TypeError
        An unknown keyword, a value given twice, or a missing argument.
    """
    for name, value in old.items():
        if name not in _OLD_MODEL_KEYWORDS:
            raise TypeError(f"ApproximateModel() got an unexpected keyword argument {name!r}")
        new = _OLD_MODEL_KEYWORDS[name]
        if values[new] is not None:
            raise TypeError(f"ApproximateModel() got both {name!r} and {new!r}")
        _warn(f"ApproximateModel({name}=...)", f"{new}=...")
        values[new] = value
    missing = [n for n, v in values.items() if v is None]
    if missing:
        raise TypeError(f"ApproximateModel() missing argument(s): {', '.join(missing)}")
    return values


def scale_string(value: str, where: str) -> float:
    """The factor of a 0.1 ``"x0.5"`` string (now ``Scale(0.5)``).

    Raises
    ------
    NacgenError
        The string is not ``x`` followed by a finite number.
    """
    match = _SCALE.fullmatch(value.strip())
    factor = None
    if match:
        try:
            factor = float(match.group(1))
        except ValueError:
            factor = None
    if factor is None or not math.isfinite(factor):
        raise NacgenError(f"{where}: {value!r} is neither a number nor Scale(factor) "
                          f"(0.1's 'x<factor>' strings are deprecated)")
    _warn(f"{where} = {value!r}", f"Scale({factor:g})")
    return factor


def command_keyword(kwargs: dict, old: str, new: str, cls: str) -> dict:
    """``kwargs`` with 0.1's ``old`` keyword of a command renamed to ``new``."""
    if old in kwargs:
        if new in kwargs:
            raise TypeError(f"{cls}() got both {old!r} and {new!r}")
        _warn(f"{cls}({old}=...)", f"{new}=... (in the output's unit shown)")
        kwargs[new] = kwargs.pop(old)
    return kwargs


#: The positional order of :class:`~nacgen.simulation.scenarios.Scenario`'s fields in
#: nacgen 0.2 (run quantities declared later are keywords).
SCENARIO_POSITIONAL = (
    "name", "description", "duration", "command", "nn", "hedging", "params", "input_delay",
    "actuator", "noise", "input_disturbance", "expect_healthy", "plant_params", "input_gain",
    "actuator_bandwidth", "actuator_damping", "initial_state", "window")

#: Metric key of 0.1 -> its unit-neutral name (0.1 reported these in degrees).
DEPRECATED_METRICS = {"rms_error_deg": "rms_error", "max_error_deg": "max_error",
                      "rms_command_error_deg": "rms_command_error"}


def deprecated_metric_aliases(model_units: dict[str, float], output) -> dict[str, float]:
    """The ``*_deg`` keys of 0.1 for one release: ``math.degrees`` of the value in model units.

    ``model_units`` maps the new key to its value in the model's unit, as 0.1
    took it (for a plant computing in radians, the old key equals the new one
    shown in degrees). Only for an ``output`` computed in radians and shown in degrees
    (:meth:`~nacgen.plant.model.Signal.degrees`, also 0.1's convention for a plant that
    declares none), the only plants 0.1's keys described; none for any other unit, where
    "degrees" of a metre or of a plain number would be meaningless.
    """
    if not output.in_degrees:
        return {}
    return {old: math.degrees(model_units[new]) for old, new in DEPRECATED_METRICS.items()
            if new in model_units}
