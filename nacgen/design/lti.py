"""The linear parts of a design as ``control.StateSpace`` systems, continuous or discretised.

::

    from nacgen import pipeline
    from nacgen.design import lti

    lin = pipeline.prepare("design/my_plant.toml").linear
    lti.reference_model(lin)                  # (30): inputs [y_c, v_h], outputs x_rm
    lti.compensator(lin, discrete=True)       # (17) as the step advances it (ZOH at T_s)
    lti.observer(lin)                         # (19): inputs z = [e, eta], outputs E_hat
    lti.target(lin)                           # G_d (12) as a state space

The discretised systems carry the very matrices the controller step uses
(zero-order hold at the sample time, rounded as in :mod:`nacgen.design.linear`);
G_d, which the step does not advance, is discretised by ``control.c2d`` (ZOH).
A linear plant goes the other way, from a ``control.StateSpace`` into nacgen:
:meth:`nacgen.plant.model.Plant.from_state_space`.
"""

from __future__ import annotations

import control as ct
import numpy as np

from nacgen.design.linear import Discrete, LinearDesign


def _system(a, b, c, d, discrete: Discrete | None, ts: float, inputs, outputs, states
            ) -> ct.StateSpace:
    """``(a, b, c, d)``, or with the ZOH matrices of ``discrete`` (dt = ts) when given."""
    if discrete is not None:
        a, b = discrete.phi, discrete.gamma
    return ct.ss(np.asarray(a, dtype=float), np.asarray(b, dtype=float),
                 np.asarray(c, dtype=float), np.asarray(d, dtype=float),
                 ts if discrete is not None else 0, inputs=inputs, outputs=outputs,
                 states=states)


def _derivatives(name: str, r: int) -> list[str]:
    """``[name, name_d1, ..., name_d{r-1}]``: a signal and its derivatives."""
    return [name] + [f"{name}_d{i}" for i in range(1, r)]


def reference_model(lin: LinearDesign, discrete: bool = False) -> ct.StateSpace:
    """Reference model (30) with the hedge input: inputs ``[y_c, v_h]``, outputs (and
    states) ``x_rm = [y_rm, y_rm', ..., y_rm^(r-1)]``; unit DC gain from y_c."""
    rm = lin.reference_model
    names = _derivatives("y_rm", lin.r)
    return _system(rm.a, rm.b, np.eye(lin.r), np.zeros((lin.r, 2)),
                   rm.discrete if discrete else None, lin.sample_time, ["y_c", "v_h"], names,
                   names)


def _etas(lin: LinearDesign) -> list[str]:
    """Names of the compensator's states: r - 1, more with its extensions (integral
    action, measurement filter)."""
    return [f"eta{i}" for i in range(lin.compensator.a_c.shape[0])]


def compensator(lin: LinearDesign, discrete: bool = False) -> ct.StateSpace:
    """Compensator (17): input the tracking error e, output v_dc, states eta (a static
    gain for r = 1 without extensions)."""
    comp = lin.compensator
    return _system(comp.a_c, comp.b_c, comp.c_c, comp.d_c,
                   comp.discrete if discrete else None, lin.sample_time, ["e"], ["v_dc"],
                   _etas(lin))


def observer(lin: LinearDesign, discrete: bool = False) -> ct.StateSpace:
    """Error observer (19): ``E_hat' = (Abar - K Cbar) E_hat + K z`` with inputs
    ``z = [e, eta...]`` and outputs (and states) E_hat."""
    n, inputs = lin.abar.shape[0], ["e"] + _etas(lin)
    names = [f"E_hat{i}" for i in range(n)]
    return _system(lin.abar - lin.k @ lin.cbar, lin.k, np.eye(n), np.zeros((n, len(inputs))),
                   lin.observer if discrete else None, lin.sample_time, inputs, names, names)


def target(lin: LinearDesign, discrete: bool = False) -> ct.StateSpace:
    """The target G_d (12), ``b0 / (s^r + a_{r-1} s^{r-1} + ... + a_0)``, input v, output y,
    in controllable canonical (phase-variable) form; ZOH-discretised by ``control.c2d``."""
    r = lin.r
    a = np.eye(r, k=1)
    a[-1, :] = -np.asarray(lin.a, dtype=float)
    b = np.zeros((r, 1))
    b[-1, 0] = lin.b0
    sys = ct.ss(a, b, np.eye(1, r), 0, inputs=["v"], outputs=["y"],
                states=_derivatives("y", r))
    return ct.c2d(sys, lin.sample_time, method="zoh") if discrete else sys
