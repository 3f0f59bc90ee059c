"""The R-50 helicopter pitch channel (9)-(10) and its approximate model (31)-(33).

Stability derivatives are the paper's table, with the row order of
READING-NOTES.md (the extracted matrix is scrambled) and ``Z_theta = -0.2358``.
"""

from __future__ import annotations

import casadi as ca

from nacgen.plant.model import ApproximateModel, Plant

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


def pitch_channel(input_delay: float = INPUT_DELAY) -> Plant:
    """The sixth-order pitch dynamics (9) with measured outputs ``[q, theta]`` (10).

    The controlled output is ``y = theta``; ``ybar = q``.
    """
    d = DERIVATIVES
    x = ca.SX.sym("x", 6)
    u_c = ca.SX.sym("delta_c")
    u, q, th, b, w, de = (x[i] for i in range(6))
    xdot = ca.vertcat(
        d["Xu"] * u + d["Xq"] * q + d["Xth"] * th + d["Xb"] * b + d["Xw"] * w + d["Xd"] * de,
        d["Mu"] * u + d["Mq"] * q + d["Mb"] * b + d["Mw"] * w + d["Md"] * de,
        q,
        d["Bu"] * u - q + d["Bb"] * b + d["Bd"] * de,
        d["Zu"] * u + d["Zq"] * q + d["Zth"] * th + d["Zb"] * b + d["Zw"] * w + d["Zd"] * de,
        (u_c - de) / TAU,
    )
    return Plant(
        name="r50_pitch", x=x, u=u_c, xdot=xdot, y=th, ybar=q,
        state_names=STATE_NAMES, input_delay=input_delay,
    )


def pitch_model() -> ApproximateModel:
    """The designer's model (33): only q and theta, ``M_q_hat`` and ``M_delta_hat`` uncertain.

    ``y' = q``, ``y'' ~ M_q q``, ``y''' ~ M_q^2 q + (M_delta / tau) delta_c``;
    the dropped terms (u, beta, w, delta and the delay) are left to the network.
    """
    y = ca.SX.sym("y")
    q = ca.SX.sym("q")
    u = ca.SX.sym("delta_c")
    theta = ca.SX.sym("theta", 2)
    m_q, m_d = theta[0], theta[1]
    derivs = ca.vertcat(q, m_q * q, m_q * m_q * q + m_d / TAU * u)
    return ApproximateModel(
        y=y, ybar=q, u=u, theta=theta,
        theta_names=("M_q_hat", "M_delta_hat"),
        theta_nominal=(DERIVATIVES["Mq"], DERIVATIVES["Md"]),
        derivatives=derivs,
    )
