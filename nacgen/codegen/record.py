"""The design record: every matrix of a design, its eigenvalues and parameters, as JSON."""

from __future__ import annotations

import dataclasses
import json

import casadi as ca
import control as ct
import numpy as np

from nacgen.controller.step import DIAGNOSTICS


def _matrix(m) -> list:
    return np.asarray(m, dtype=float).tolist()


def _eig(m) -> list:
    """Eigenvalues as ``[re, im]`` pairs, sorted, rounded to 9 digits (stable across LAPACKs)."""
    if np.asarray(m).size == 0:
        return []
    eig = sorted(np.linalg.eigvals(m), key=lambda z: (round(z.real, 6), round(z.imag, 6)))
    return [[float(f"{z.real:.9g}"), float(f"{z.imag:.9g}") + 0.0] for z in eig]


def _spec_dict(spec) -> dict:
    def plain(obj):
        if isinstance(obj, complex):
            return [obj.real, obj.imag]
        if isinstance(obj, (list, tuple)):
            return [plain(o) for o in obj]
        if isinstance(obj, dict):
            return {k: plain(v) for k, v in obj.items()}
        return obj
    return plain(dataclasses.asdict(spec))


def design_record(prepared) -> dict:
    """A JSON-ready dict of the design behind ``prepared`` (a PreparedDesign)."""
    lin, step = prepared.linear, prepared.step
    rm, comp = lin.reference_model, lin.compensator
    obs = lin.abar - lin.k @ lin.cbar
    return {
        "name": prepared.spec.name,
        "versions": {"casadi": ca.__version__, "control": ct.__version__},
        "spec": _spec_dict(prepared.spec),
        "plant": {"name": prepared.plant.name, "n": prepared.plant.n,
                  "input_delay": prepared.plant.input_delay,
                  "state_names": list(prepared.plant.state_names)},
        "g_d": {"num": _matrix(np.ravel(lin.g_d.num[0][0])),
                "den": _matrix(np.ravel(lin.g_d.den[0][0]))},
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
        "step": {"function": step.name, "n_instructions": int(step.function.n_instructions()),
                 "state_layout": step.state_layout.to_record(),
                 "param_layout": step.param_layout.to_record(),
                 "default_params": _matrix(step.default_params),
                 "initial_state": _matrix(step.initial_state()),
                 "diagnostics": list(DIAGNOSTICS)},
    }


def dumps(record: dict) -> str:
    """Deterministic JSON text of a record."""
    return json.dumps(record, indent=1, sort_keys=True) + "\n"
