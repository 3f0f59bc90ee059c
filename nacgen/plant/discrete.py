"""The plant over one controller sample: fixed-step RK4 with held inputs.

Three Functions, generated into ``NAME_plant.c`` and used by both closed loops:

* :func:`rk4_sample` - one controller sample of ``substeps`` RK4 steps with the
  inputs held per substep (the fast path);
* :func:`rk4_step` - one RK4 step of any length h (a fractional input delay
  splits a substep in two at the instant the delayed input changes);
* :func:`rk4_actuated_step` - the same with an unmodelled second-order actuator in
  series with the plant's input (bandwidth omega, damping zeta).

Unrolled, :func:`rk4_sample` performs exactly the operations of ``substeps``
calls of :func:`rk4_step`, so both paths give the same numbers to the last bit.
The plant's physical parameters ``p`` are an input of every Function.
"""

from __future__ import annotations

import math

import casadi as ca

from nacgen import limits
from nacgen.errors import NacgenError
from nacgen.plant.model import Plant

#: Largest input delay the C closed-loop driver holds, in RK4 substeps.
MAX_DELAY_SUBSTEPS = limits.MAX_DELAY_SUBSTEPS


def _rk4(f, x, u, h, p):
    """One classic RK4 step of ``xdot = f(x, u, p)`` with u held."""
    k1 = f(x, u, p)
    k2 = f(x + h / 2 * k1, u, p)
    k3 = f(x + h / 2 * k2, u, p)
    k4 = f(x + h * k3, u, p)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def rk4_sample(plant: Plant, sample_time: float, substeps: int, name: str = "plant_sample"
               ) -> ca.Function:
    """``(x, u_seq, p) -> (x_next, y, ybar)``: one controller sample of the plant.

    ``u_seq[j]`` is the actuator input held over RK4 substep j (of ``substeps``,
    each ``sample_time / substeps`` long); y and ybar are read at ``x_next``.
    """
    f, g = plant.dynamics_function(), plant.output_function()
    h = sample_time / substeps
    x0, p = ca.SX.sym("x", plant.n), ca.SX.sym("p", plant.n_parameters)
    u_seq = ca.SX.sym("u_seq", substeps)
    x = x0
    for j in range(substeps):
        x = _rk4(f, x, u_seq[j], h, p)
    y, ybar = g(x, p)
    return ca.Function(name, [x0, u_seq, p], [ca.densify(x), ca.densify(y), ca.densify(ybar)],
                       ["x", "u_seq", "p"], ["x_next", "y", "ybar"])


def rk4_step(plant: Plant, name: str = "plant_step") -> ca.Function:
    """``(x, u, h, p) -> x_next``: one RK4 step of length h with u held."""
    x, p = ca.SX.sym("x", plant.n), ca.SX.sym("p", plant.n_parameters)
    u, h = ca.SX.sym("u"), ca.SX.sym("h")
    x_next = _rk4(plant.dynamics_function(), x, u, h, p)
    return ca.Function(name, [x, u, h, p], [ca.densify(x_next)], ["x", "u", "h", "p"],
                       ["x_next"])


def rk4_actuated_step(plant: Plant, name: str = "plant_actuated_step") -> ca.Function:
    """``(x, a, u, h, p, act) -> (x_next, a_next)``: the plant behind a second-order actuator.

    ``a = [position, rate]`` of the actuator ``position'' = omega^2 (u - position) -
    2 zeta omega position'`` (unit DC gain), whose position drives the plant;
    ``act = [omega, zeta]``. One RK4 step of the joint system.
    """
    n, n_p = plant.n, plant.n_parameters
    x, a = ca.SX.sym("x", n), ca.SX.sym("a", 2)
    p, act = ca.SX.sym("p", n_p), ca.SX.sym("act", 2)
    u, h = ca.SX.sym("u"), ca.SX.sym("h")
    f = plant.dynamics_function()
    z, u_in, pa = ca.SX.sym("z", n + 2), ca.SX.sym("u_in"), ca.SX.sym("pa", n_p + 2)
    omega, zeta = pa[n_p], pa[n_p + 1]
    zdot = ca.vertcat(f(z[:n], z[n], pa[:n_p]), z[n + 1],
                      omega * omega * (u_in - z[n]) - 2 * zeta * omega * z[n + 1])
    joint = ca.Function("joint", [z, u_in, pa], [zdot])
    z_next = _rk4(joint, ca.vertcat(x, a), u, h, ca.vertcat(p, act))
    return ca.Function(name, [x, a, u, h, p, act],
                       [ca.densify(z_next[:n]), ca.densify(z_next[n:])],
                       ["x", "a", "u", "h", "p", "act"], ["x_next", "a_next"])


def output(plant: Plant, name: str = "plant_output") -> ca.Function:
    """``(x, p) -> (y, ybar)`` with dense outputs."""
    return ca.Function(name, [plant.x, plant.p], [ca.densify(plant.y), ca.densify(plant.ybar)],
                       ["x", "p"], ["y", "ybar"])


def delay_substeps(input_delay: float, sample_time: float, substeps: int,
                   what: str = "input delay") -> int:
    """The input delay in RK4 substeps: a whole number of them, at most MAX_DELAY_SUBSTEPS.

    Raises
    ------
    NacgenError
        Negative, not finite, not a multiple of the RK4 step, or longer than the
        C driver's delay line.
    """
    subs, fraction = split_delay(input_delay, sample_time, substeps, what)
    if fraction > 1e-6:
        raise NacgenError(f"{what} {input_delay} s is not a multiple of the plant step "
                          f"{sample_time / substeps:g} s")
    return subs


def split_delay(input_delay: float, sample_time: float, substeps: int,
                what: str = "input delay") -> tuple[int, float]:
    """The input delay as whole RK4 substeps plus a fraction of one, in [0, 1).

    A fraction within 1e-9 of a whole substep counts as whole.

    Raises
    ------
    NacgenError
        Negative, not finite, or longer than the C driver's delay line.
    """
    if not (math.isfinite(input_delay) and input_delay >= 0):
        raise NacgenError(f"{what} {input_delay} s must be finite and >= 0")
    ratio = input_delay / (sample_time / substeps)
    whole = round(ratio)
    if abs(ratio - whole) <= 1e-9:
        subs, fraction = int(whole), 0.0
    else:
        subs, fraction = int(math.floor(ratio)), ratio - math.floor(ratio)
    if subs + (fraction > 0) > MAX_DELAY_SUBSTEPS:
        raise NacgenError(f"{what} {input_delay:g} s is {ratio:.6g} RK4 substeps; the C driver "
                          f"holds at most {MAX_DELAY_SUBSTEPS}: shorten it, or raise "
                          f"sample_time / lower plant_substeps")
    return subs, fraction
