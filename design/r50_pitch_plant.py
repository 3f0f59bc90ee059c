"""R-50 helicopter pitch channel (9)-(10), the designer's model (31)-(33) and the scenarios.

Stability derivatives are the paper's table, with the row order of
docs/reading-notes.md (the extracted matrix is scrambled) and ``Z_theta = -0.2358``.
State ``x = [u, q, theta, beta, w, delta]``; input ``delta_c`` (longitudinal
cyclic, rad) delayed by 0.03 s; measured outputs ``[q, theta]`` (10), with the
controlled output ``y = theta`` (rad, shown in degrees) and ``ybar = q``.
"""

from __future__ import annotations

import math
from dataclasses import replace

import casadi as ca

from nacgen.plant.model import ApproximateModel, Plant, Signal
from nacgen.simulation.scenarios import (
    Noise,
    Scale,
    Scenario,
    SineCommand,
    StepCommand,
    repeat,
)

#: Stability and control derivatives of (9), the paper's table.
DERIVATIVES: dict[str, float] = {
    "Xu": -0.0553, "Xq": 1.413, "Xth": -32.1731, "Xb": -19.9033, "Xw": 0.0039, "Xd": 11.2579,
    "Mu": 0.2373, "Mq": -6.9424, "Mb": 68.2896, "Mw": 0.002, "Md": -38.6265,
    "Bu": 0.0101, "Bb": -2.1633, "Bd": -4.2184,
    "Zu": 0.0027, "Zq": -0.0236, "Zth": -0.2358, "Zb": -0.1233, "Zw": -0.5727, "Zd": 0.0698,
}
#: Actuator time constant tau, s.
TAU = 0.04
#: Input delay T_D, s.
INPUT_DELAY = 0.03
STATE_NAMES = ("u", "q", "theta", "beta", "w", "delta")


#: The true plant's parameters a campaign varies (the designer's estimates M_q_hat and
#: M_delta_hat of the model are separate): pitch damping, control derivative, actuator lag.
PARAMETERS = ("M_q", "M_delta", "tau")


def plant(input_delay: float = INPUT_DELAY) -> Plant:
    """The sixth-order pitch dynamics (9) with measured outputs ``[q, theta]`` (10).

    M_q, M_delta and tau are physical parameters (runtime inputs of the generated
    plant), the rest of the table fixed.
    """
    d = DERIVATIVES
    x = ca.SX.sym("x", 6)
    u_c = ca.SX.sym("delta_c")
    p = ca.SX.sym("p", len(PARAMETERS))
    m_q, m_d, tau = p[0], p[1], p[2]
    u, q, th, b, w, de = (x[i] for i in range(6))
    xdot = ca.vertcat(
        d["Xu"] * u + d["Xq"] * q + d["Xth"] * th + d["Xb"] * b + d["Xw"] * w + d["Xd"] * de,
        d["Mu"] * u + m_q * q + d["Mb"] * b + d["Mw"] * w + m_d * de,
        q,
        d["Bu"] * u - q + d["Bb"] * b + d["Bd"] * de,
        d["Zu"] * u + d["Zq"] * q + d["Zth"] * th + d["Zb"] * b + d["Zw"] * w + d["Zd"] * de,
        (u_c - de) / tau,
    )
    return Plant(name="r50_pitch", x=x, u=u_c, xdot=xdot, y=th, ybar=q,
                 state_names=STATE_NAMES, input_delay=input_delay,
                 output=Signal.degrees("theta"), input=Signal("delta_c", "rad"),
                 parameters=p, parameter_names=PARAMETERS,
                 parameter_nominal=(d["Mq"], d["Md"], TAU))


def model() -> ApproximateModel:
    """The designer's model (33): only q and theta, ``M_q_hat`` and ``M_delta_hat`` uncertain.

    ``y' = q``, ``y'' ~ M_q q``, ``y''' ~ M_q^2 q + (M_delta / tau) delta_c``;
    the dropped terms (u, beta, w, delta and the delay) are left to the network.
    """
    y = ca.SX.sym("y")
    q = ca.SX.sym("q")
    u = ca.SX.sym("delta_c")
    estimates = ca.SX.sym("estimates", 2)
    m_q, m_d = estimates[0], estimates[1]
    derivs = ca.vertcat(q, m_q * q, m_q * m_q * q + m_d / TAU * u)
    return ApproximateModel(y, q, u, estimates, ("M_q_hat", "M_delta_hat"),
                            (DERIVATIVES["Mq"], DERIVATIVES["Md"]), derivs)


def model_numpy(y: float, ybar, estimates) -> tuple[list[float], float]:
    """:func:`model` in plain Python, for the benchmark's numpy step (``nacgen bench``):
    ``(base, gain)`` with the derivatives ``base + [0, 0, gain] delta_c``."""
    q = ybar[0]
    m_q, m_d = estimates[0], estimates[1]
    return [q, m_q * q, m_q * m_q * q], m_d / TAU


#: +-10 deg pitch steps of the core issue.
STEPS = StepCommand((0.0, 1.0, 6.0, 11.0, 16.0), (0.0, 10.0, 0.0, -10.0, 0.0))
#: Actuator limits of the ``limits`` scenarios: 0.05 rad and 0.5 rad/s.
TIGHT_ACTUATOR = (0.05, 0.5)


def scenarios() -> list[Scenario]:
    """The R-50 validation library (nominal, uncertainty corners, delay, limits, ...)."""
    nominal = Scenario("nominal", "+-10 deg steps at 1, 6, 11, 16 s; exact M_hat; "
                       "no saturation reached", 20.0, STEPS)
    out = [nominal]
    for q in (0.5, 1.5):
        for d in (0.5, 1.5):
            out.append(replace(nominal, name=f"uncertain-q{q:g}-d{d:g}",
                               description=f"M_q_hat = {q:g} M_q, M_delta_hat = {d:g} M_delta",
                               params={"M_q_hat": Scale(q), "M_delta_hat": Scale(d)}))
    out.append(replace(nominal, name="delay-0.06", input_delay=0.06,
                       description="input delay 0.06 s instead of the designed-for 0.03 s"))
    for hedged in (True, False):
        out.append(replace(nominal, name=f"limits-{'hedged' if hedged else 'unhedged'}",
                           hedging=hedged, actuator=TIGHT_ACTUATOR, expect_healthy=hedged,
                           description=f"|delta_c| <= {TIGHT_ACTUATOR[0]} rad, rate <= "
                           f"{TIGHT_ACTUATOR[1]} rad/s; hedging {'on' if hedged else 'off'}"))
    out.append(Scenario("doublet", "+5 deg for 2 s then -5 deg for 2 s, from 1 s", 12.0,
                        StepCommand((0.0, 1.0, 3.0, 5.0), (0.0, 5.0, -5.0, 0.0))))
    out.append(Scenario("sine", "5 deg sine at 1 rad/s from 1 s", 20.0,
                        SineCommand(5.0, 1.0, 1.0)))
    out.append(replace(nominal, name="noise", noise=Noise(math.radians(0.1), math.radians(0.5), 3),
                       description="nominal with white noise: 0.1 deg on theta, "
                       "0.5 deg/s on q (seed 3)"))
    out.append(replace(nominal, name="nominal-long-600s", duration=600.0,
                       command=repeat(STEPS, 20.0, 30),
                       description="the nominal steps repeated for 600 s"))
    out.append(replace(nominal, name="limits-disturbed", duration=60.0, actuator=TIGHT_ACTUATOR,
                       input_disturbance=0.02,
                       noise=Noise(math.radians(0.1), math.radians(0.5), 5),
                       description=f"tight limits {TIGHT_ACTUATOR}, a persistent 0.02 rad input "
                       "disturbance and noise, 60 s"))
    return out
