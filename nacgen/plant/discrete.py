"""The plant over one controller sample: fixed-step RK4 with held inputs."""

from __future__ import annotations

import math

import casadi as ca

from nacgen.errors import NacgenError
from nacgen.plant.model import Plant


def rk4_sample(plant: Plant, sample_time: float, substeps: int, name: str = "plant_sample"
               ) -> ca.Function:
    """``(x, u_seq) -> (x_next, y, ybar)``: one controller sample of the plant.

    ``u_seq[j]`` is the actuator input held over RK4 substep j (of ``substeps``,
    each ``sample_time / substeps`` long); y and ybar are read at ``x_next``.
    """
    f = plant.dynamics_function()
    g = plant.output_function()
    h = sample_time / substeps
    x0 = ca.SX.sym("x", plant.n)
    u_seq = ca.SX.sym("u_seq", substeps)
    x = x0
    for j in range(substeps):
        u = u_seq[j]
        k1 = f(x, u)
        k2 = f(x + h / 2 * k1, u)
        k3 = f(x + h / 2 * k2, u)
        k4 = f(x + h * k3, u)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    y, ybar = g(x)
    return ca.Function(name, [x0, u_seq], [ca.densify(x), ca.densify(y), ca.densify(ybar)],
                       ["x", "u_seq"], ["x_next", "y", "ybar"])


def output(plant: Plant, name: str = "plant_output") -> ca.Function:
    """``x -> (y, ybar)`` with dense outputs."""
    return ca.Function(name, [plant.x], [ca.densify(plant.y), ca.densify(plant.ybar)],
                       ["x"], ["y", "ybar"])


#: Largest input delay the C closed-loop driver holds, in RK4 substeps.
MAX_DELAY_SUBSTEPS = 1024


def delay_substeps(input_delay: float, sample_time: float, substeps: int,
                   what: str = "input delay") -> int:
    """The input delay in RK4 substeps: a whole number of them, at most MAX_DELAY_SUBSTEPS.

    Raises
    ------
    NacgenError
        Negative, not finite, not a multiple of the RK4 step, or longer than the
        C driver's delay line.
    """
    h = sample_time / substeps
    if not (math.isfinite(input_delay) and input_delay >= 0):
        raise NacgenError(f"{what} {input_delay} s must be finite and >= 0")
    ratio = input_delay / h
    if abs(ratio - round(ratio)) > 1e-6:
        raise NacgenError(f"{what} {input_delay} s is not a multiple of the plant step "
                          f"{h:g} s")
    subs = int(round(ratio))
    if subs > MAX_DELAY_SUBSTEPS:
        raise NacgenError(f"{what} {input_delay:g} s is {subs} RK4 substeps; the C driver "
                          f"holds at most {MAX_DELAY_SUBSTEPS}: shorten it, or raise "
                          f"sample_time / lower plant_substeps")
    return subs
