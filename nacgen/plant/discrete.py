"""The plant over one controller sample: fixed-step RK4 with held inputs."""

from __future__ import annotations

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


def delay_substeps(input_delay: float, sample_time: float, substeps: int) -> int:
    """The input delay in RK4 substeps; it must be a whole number of them."""
    h = sample_time / substeps
    ratio = input_delay / h
    if input_delay < 0 or abs(ratio - round(ratio)) > 1e-6:
        raise NacgenError(f"input delay {input_delay} s is not a multiple of the plant step "
                          f"{h:g} s")
    return int(round(ratio))
