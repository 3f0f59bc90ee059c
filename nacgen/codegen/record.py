"""The design record: every matrix of a design, its eigenvalues and parameters, as JSON."""

from __future__ import annotations

import json
import math
from importlib.metadata import version

import casadi as ca
import numpy as np

from nacgen import __version__
from nacgen.controller.status import Status
from nacgen.controller.step import DIAGNOSTICS, ControllerStep
from nacgen.design.linear import LinearDesign, model_error_estimator
from nacgen.design.spec import DesignSpec, structural_dict
from nacgen.errors import GenerationError
from nacgen.plant.model import Plant, Signal


def _matrix(m) -> list:
    return np.asarray(m, dtype=float).tolist()


def _eig(m) -> list:
    """Eigenvalues as ``[re, im]`` pairs, sorted, rounded to 9 digits (stable across LAPACKs)."""
    if np.asarray(m).size == 0:
        return []
    eig = sorted(np.linalg.eigvals(m), key=lambda z: (round(z.real, 6), round(z.imag, 6)))
    return [[float(f"{z.real:.9g}"), float(f"{z.imag:.9g}") + 0.0] for z in eig]


def _signal(signal: Signal) -> dict:
    return {"name": signal.name, "unit": signal.unit, "scale": signal.scale}


def design_record(spec: DesignSpec, plant: Plant, lin: LinearDesign, step: ControllerStep,
                  output: Signal, precision: str = "double") -> dict:
    """A JSON-ready dict of a design: spec, plant facts, every matrix, the step's layouts.

    Only what the generated code depends on: the defaults of runtime parameters
    (gains, limits, the model's and the plant's nominal values) are named under
    ``runtime`` but their values are not recorded (they live in the design file and
    the plant module, read at load time), so changing one does not make the
    generated files stale. ``precision`` is recorded when it is not double (a
    record without it is of double C).
    """
    rm, comp = lin.reference_model, lin.compensator
    obs = lin.abar - lin.k @ lin.cbar
    return {
        **({"precision": precision} if precision != "double" else {}),
        "generated_by": f"nacgen {__version__}: do not edit; regenerate with 'nacgen generate'",
        "name": spec.name,
        "versions": {"casadi": ca.__version__, "control": version("control")},
        "spec": structural_dict(spec),
        "runtime": {"step_parameters": list(step.param_layout.names),
                    "plant_parameters": list(plant.parameter_names),
                    "defaults": "read from the design file and the plant module at load "
                                "time; NAME_defaults.h holds them as of this generation, for "
                                "NAME_main.c only"},
        "plant": {"name": plant.name, "n": plant.n, "input_delay": plant.input_delay,
                  "state_names": list(plant.state_names), "output": _signal(output),
                  "parameter_names": list(plant.parameter_names),
                  "input": _signal(plant.input_signal)},
        "g_d": {"num": _matrix(np.array([lin.b0], dtype=float)), "den": _matrix(lin.g_d_den)},
        "reference_model": {"alpha": _matrix(rm.alpha), "A": _matrix(rm.a), "B": _matrix(rm.b),
                            "Phi": _matrix(rm.discrete.phi), "Gamma": _matrix(rm.discrete.gamma),
                            "eig": _eig(rm.a)},
        "compensator": {"A_c": _matrix(comp.a_c), "b_c": _matrix(comp.b_c),
                        "c_c": _matrix(comp.c_c), "d_c": _matrix(comp.d_c),
                        "Phi": _matrix(comp.discrete.phi), "Gamma": _matrix(comp.discrete.gamma)},
        "Abar": _matrix(lin.abar), "Abar_eig": _eig(lin.abar), "bbar": _matrix(lin.bbar),
        "Cbar": _matrix(lin.cbar), "K": _matrix(lin.k), "Abar_minus_KCbar_eig": _eig(obs),
        "Q": _matrix(lin.q), "P": _matrix(lin.p), "P_eig": _eig(lin.p),
        "observer": {"Phi": _matrix(lin.observer.phi), "Gamma": _matrix(lin.observer.gamma)},
        "network": {"V0": _matrix(step.v0), "W0": _matrix(step.w0)},
        **({"q_modification": {"h": _matrix(model_error_estimator(lin))}}
           if spec.adaptation.q_window > 0 else {}),
        "step": {"function": step.name, "n_instructions": int(step.function.n_instructions()),
                 "state_layout": step.state_layout.to_record(),
                 "param_layout": step.param_layout.to_record(),
                 "initial_state": _matrix(step.initial_state()),
                 "diagnostics": list(DIAGNOSTICS),
                 "status_bits": {bit.name: int(bit) for bit in Status}},
    }


def _non_finite(obj, where: str = "") -> str | None:
    """The path of the first non-finite number in a JSON-ready object, if any."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return where or "(top)"
    if isinstance(obj, dict):
        items = obj.items()
    elif isinstance(obj, (list, tuple)):
        items = ((f"[{i}]", v) for i, v in enumerate(obj))
    else:
        return None
    for key, value in items:
        found = _non_finite(value, f"{where}.{key}" if not str(key).startswith("[")
                            else f"{where}{key}")
        if found:
            return found
    return None


def dumps(record: dict) -> str:
    """Deterministic, strict JSON text of a record (``generated_by`` first).

    Raises
    ------
    GenerationError
        A number of the record is NaN or infinite (it would not be valid JSON).
    """
    bad = _non_finite(record)
    if bad:
        raise GenerationError(f"the design record holds a non-finite number at {bad.lstrip('.')}: "
                              "a design value overflows (check the design file)")
    head = {"generated_by": record["generated_by"]} if "generated_by" in record else {}
    rest = {k: v for k, v in record.items() if k != "generated_by"}
    text = json.dumps(rest, indent=1, sort_keys=True, allow_nan=False)
    if head:
        first = json.dumps(head, indent=1, allow_nan=False)
        text = first[:-2] + ",\n" + text[2:]
    return text + "\n"
