"""The linear loop with the network off, and its margins (python-control).

With ``nn_enabled = 0`` and no actuator limit active, the controller step of a
design whose model is affine in u is linear in ``(state, y, ybar, y_c)``: its
Jacobians at rest *are* the discrete controller (:func:`controller_ss`). The
true plant is linearised at the origin, its input delay (any real number of
seconds) discretised exactly for the zero-order-hold input
(:func:`delayed_zoh`), and the loop is broken at the plant input::

    L(z) = -K_y(z) P(z)          (y_c = 0),

so that a factor g on the plant's input closes it as ``1 + g L(z) = 0``.

* Gain margins: 1/|L| at the crossings of the negative real axis, each accepted
  only where the closed-loop eigenvalues really cross the unit circle.
* Delay margin: an extra delay tau multiplies L by ``exp(-j w tau)``, so it is
  ``min mod(PM, 360 deg) / w_c`` over the gain crossovers (PM in python-control's
  convention), and, independently, the smallest extra delay at which the exact
  fractional-delay loop has an eigenvalue on the unit circle (the sampled-data
  truth: a fractional delay is not a pure phase shift on a sampled loop).

The crossovers are found on the state-space frequency response and refined by
root finding; :func:`control.stability_margins` runs on an FRD of the same
response as a cross-check. It is not given the state-space loop itself: it
would convert it to a transfer function (degree-11 polynomials with poles
clustered near z = 1 for the committed r = 3 design), whose crossovers come out spurious or shifted.

For a nonlinear plant or a model not affine in u the result is the margin of
the linearisation at the origin (``exact`` False).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import control as ct
import numpy as np
import scipy.optimize

from nacgen.plant.discrete import MAX_DELAY_SUBSTEPS, split_delay
from nacgen.simulation.setup import RunSetup

#: Frequencies of the sweep that locates the crossovers (log-spaced up to Nyquist).
SWEEP_POINTS = 20000
#: Frequencies of the FRD handed to python-control (its spline evaluation is slow).
FRD_POINTS = 2000
#: Lowest frequency of the sweep, rad/s.
SWEEP_LOW = 1e-4
#: Relative step either side of a gain-margin candidate at which stability is checked.
GAIN_CHECK = 1e-6
#: Steps of the eigenvalue scan of the delay margin, and its bisection tolerance (s).
DELAY_SCAN_STEPS = 400
DELAY_TOLERANCE = 1e-7
#: Order of the Taylor series of :func:`expm`.
TAYLOR_ORDER = 18


# --------------------------------------------------------------------------- controller


def step_jacobians(prepared, run: RunSetup) -> tuple[np.ndarray, ...]:
    """Jacobians ``(A, B, C, D)`` of the step at the run's initial state, inputs zero.

    ``state_next ~ A state + B u``, ``delta_c ~ C state + D u`` with
    ``u = [y, ybar..., y_c]``, the network off (whatever the run's flag).
    """
    fn, n_ybar = prepared.step.function, prepared.plant.n_ybar
    x = ca.SX.sym("x", fn.numel_in(0))
    u = ca.SX.sym("u", 2 + n_ybar)
    params = prepared.step.param_layout.slices()["nn_enabled"]
    p = np.array(run.params, dtype=float)
    p[params] = 0.0
    x_next, delta_c, _ = fn(x, u[0], u[1:1 + n_ybar], u[1 + n_ybar], ca.DM(p))
    jac = ca.Function("step_jacobians", [x, u],
                      [ca.jacobian(x_next, x), ca.jacobian(x_next, u),
                       ca.jacobian(delta_c, x), ca.jacobian(delta_c, u)])
    y0 = run.state0[prepared.step.state_layout.slices()["x_rm"]][0]
    u0 = np.concatenate([[y0], np.zeros(n_ybar), [0.0]])
    return tuple(np.array(ca.densify(m)) for m in jac(run.state0, u0))


def _closure(a: np.ndarray, seeds: np.ndarray) -> set[int]:
    """The states reachable from ``seeds`` along ``a[j, i] != 0`` (i feeds j, reversed)."""
    keep = set(seeds.tolist())
    frontier = list(keep)
    while frontier:
        j = frontier.pop()
        for i in np.flatnonzero(a[j, :] != 0).tolist():
            if i not in keep:
                keep.add(i)
                frontier.append(i)
    return keep


def structural_reduction(sys: ct.StateSpace) -> ct.StateSpace:
    """``sys`` on the states that both move with its inputs and reach its outputs.

    A selection of rows and columns by the nonzero pattern, no numerical rank
    decision: the input-output map is exactly unchanged.
    """
    a, b, c = np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C)
    observed = _closure(a, np.flatnonzero(np.any(c != 0, axis=0)))
    reached = _closure(a.T, np.flatnonzero(np.any(b != 0, axis=1)))
    keep = np.array(sorted(observed & reached), dtype=int)
    return ct.ss(a[np.ix_(keep, keep)], b[keep], c[:, keep], sys.D, sys.dt,
                 inputs=sys.input_labels, outputs=sys.output_labels)


def measurement_names(prepared) -> list[str]:
    """``["y", "ybar0", ...]``: the measured outputs, the controller's feedback inputs."""
    return ["y"] + [f"ybar{i}" for i in range(prepared.plant.n_ybar)]


def controller_ss(prepared, run: RunSetup) -> ct.StateSpace:
    """The discrete controller with the network off, as a ``control.StateSpace``.

    dt = T_s, inputs ``[y, ybar..., y_c]``, output ``delta_c``, on the states that
    move with the inputs and reach delta_c (the committed r = 3 design: 144 -> 5, the
    reference model and the compensator). A NaN Jacobian entry may only sit on a dropped state
    (e.g. d||W||/dW at W = 0 in the norm projection): it is zeroed, and the kept
    block must be finite.

    Raises
    ------
    ValueError
        A kept entry is not finite.
    """
    a, b, c, d = step_jacobians(prepared, run)
    full = ct.ss(np.where(np.isfinite(a), a, 0.0), b, c, d, prepared.spec.sample_time,
                 inputs=measurement_names(prepared) + ["y_c"], outputs=["delta_c"])
    reduced = structural_reduction(full)
    if not all(np.all(np.isfinite(m)) for m in (reduced.A, reduced.B, reduced.C, reduced.D)) \
            or not np.all(np.isfinite(b)):
        raise ValueError("non-finite controller Jacobian on a kept state")
    return reduced


def feedback_part(controller: ct.StateSpace, n_meas: int) -> ct.StateSpace:
    """``K_y``: the controller from the measured outputs to delta_c (y_c = 0), reduced."""
    sub = ct.ss(controller.A, controller.B[:, :n_meas], controller.C, controller.D[:, :n_meas],
                controller.dt, inputs=controller.input_labels[:n_meas],
                outputs=controller.output_labels)
    return structural_reduction(sub)


# --------------------------------------------------------------------------- plant


def plant_matrices(plant, params: np.ndarray, bandwidth: float = 0.0, damping: float = 0.0
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuous ``(A, B, C)`` of the true plant at the origin, outputs ``[y, ybar...]``.

    ``params`` are its physical parameters; a bandwidth > 0 puts the unmodelled
    second-order actuator of the run (unit DC gain) in series with its input.
    """
    out = ca.vertcat(plant.y, plant.ybar)
    jac = ca.Function("plant_jacobians", [plant.x, plant.u, plant.p],
                      [ca.jacobian(plant.xdot, plant.x), ca.jacobian(plant.xdot, plant.u),
                       ca.jacobian(out, plant.x)])
    a, b, c = (np.array(ca.densify(m)) for m in jac(np.zeros(plant.n), 0.0, params))
    if bandwidth <= 0:
        return a, b, c
    n = plant.n
    big_a = np.zeros((n + 2, n + 2))
    big_a[:n, :n], big_a[:n, n:n + 1] = a, b
    big_a[n, n + 1] = 1.0
    big_a[n + 1, n:] = [-bandwidth ** 2, -2 * damping * bandwidth]
    big_b = np.zeros((n + 2, 1))
    big_b[n + 1, 0] = bandwidth ** 2
    return big_a, big_b, np.hstack([c, np.zeros((c.shape[0], 2))])


def expm(m: np.ndarray) -> np.ndarray:
    """``e^m`` by scaling and squaring a Taylor series of order :data:`TAYLOR_ORDER`.

    The scaled matrix has 1-norm <= 1/2, so the truncation error is below 1e-22
    relative. Matrix products only: ``scipy.linalg.expm`` solves through scipy's
    OpenBLAS, which spends milliseconds per small matrix in its threads on some
    machines (8 ms for 7 x 7 on a loaded 2-core one), and the delay scan needs
    hundreds of exponentials.
    """
    norm = float(np.linalg.norm(m, 1))
    squarings = max(0, int(math.ceil(math.log2(norm / 0.5)))) if norm > 0.5 else 0
    scaled = m / 2.0 ** squarings
    term = out = np.eye(m.shape[0])
    for k in range(1, TAYLOR_ORDER + 1):
        term = term @ scaled / k
        out = out + term
    for _ in range(squarings):
        out = out @ out
    return out


def zoh_integrals(a: np.ndarray, b: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """``(e^{A t}, int_0^t e^{A s} ds B)`` from one block matrix exponential."""
    n, m = b.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = a, b
    e = expm(block * t)
    return e[:n, :n], e[:n, n:]


def delayed_zoh(a: np.ndarray, b: np.ndarray, c: np.ndarray, ts: float, delay: float
                ) -> ct.StateSpace:
    """Exact discretisation of ``x' = A x + B u(t - delay)``, ``y = C x``, u held over T.

    With ``delay = (l + f) T`` and ``m = f T``, over ``[kT, (k+1)T)`` the plant sees
    ``u[k-l-1]`` for the first m seconds and ``u[k-l]`` after them, so::

        x[k+1] = Phi x[k] + Gamma1 u[k-l-1] + Gamma0 u[k-l]
        Phi = e^{AT},  Gamma0 = int_0^{T-m} e^{As} ds B,
        Gamma1 = e^{A(T-m)} int_0^m e^{As} ds B

    (the modified z-transform). The state is ``[x; u[k-l-1], ..., u[k-1]]``: l + 1
    held inputs, l when f = 0 (then Gamma1 = 0). A fraction within 1e-9 samples of
    a whole one counts as whole (:func:`nacgen.plant.discrete.split_delay`).
    """
    n = a.shape[0]
    whole, frac = split_delay(delay, ts, 1, "input delay")
    m = frac * ts
    phi, _ = zoh_integrals(a, b, ts)
    phi_rest, gamma0 = zoh_integrals(a, b, ts - m)
    _, g_first = zoh_integrals(a, b, m)
    gamma1 = phi_rest @ g_first
    n_buf = whole + (1 if frac > 0 else 0)
    big_a = np.zeros((n + n_buf, n + n_buf))
    big_b = np.zeros((n + n_buf, 1))
    big_a[:n, :n] = phi
    if n_buf == 0:
        big_b[:n] = gamma0
    else:
        # the held inputs, oldest first; the newest is u[k-1]
        big_a[n:n + n_buf - 1, n + 1:] = np.eye(n_buf - 1)
        big_b[-1, 0] = 1.0
        for lag, gain in ((whole, gamma0), (whole + 1, gamma1 if frac > 0 else None)):
            if gain is None:
                continue
            if lag == 0:
                big_b[:n] += gain
            else:
                big_a[:n, n + n_buf - lag:n + n_buf - lag + 1] += gain
    big_c = np.hstack([c, np.zeros((c.shape[0], n_buf))])
    return ct.ss(big_a, big_b, big_c, np.zeros((c.shape[0], 1)), ts)


def plant_ss(prepared, run: RunSetup, extra_delay: float = 0.0,
             matrices: tuple[np.ndarray, ...] | None = None) -> ct.StateSpace:
    """The true plant of ``run``, linearised, with its input delay plus ``extra_delay``.

    Discrete (dt = T_s), exact for the zero-order-hold input; input delta_c (times
    the run's input gain), outputs ``[y, ybar...]``. ``matrices`` may pass the
    continuous ``(A, B, C)`` of :func:`plant_matrices` when they are at hand.
    """
    a, b, c = matrices or plant_matrices(prepared.plant, run.plant_params,
                                         run.actuator_bandwidth, run.actuator_damping)
    sys = delayed_zoh(a, b * run.input_gain, c, prepared.spec.sample_time,
                      run_delay(prepared, run) + extra_delay)
    return ct.ss(sys.A, sys.B, sys.C, sys.D, sys.dt, inputs=["delta_c"],
                 outputs=measurement_names(prepared))


def run_delay(prepared, run: RunSetup) -> float:
    """The run's input delay in seconds (whole RK4 substeps plus the fraction)."""
    return (run.delay_substeps + run.delay_fraction) * (prepared.spec.sample_time
                                                       / prepared.spec.plant_substeps)


# --------------------------------------------------------------------------- the loop


def closed_loop_matrix(k_y: ct.StateSpace, plant: ct.StateSpace, gain: float = 1.0
                       ) -> np.ndarray:
    """State matrix of ``delta = gain K_y y``, ``y = P delta`` (P strictly proper)."""
    ap, bp, cp = (np.asarray(m) for m in (plant.A, plant.B, plant.C))
    ak, bk, ck, dk = (np.asarray(m) for m in (k_y.A, k_y.B, k_y.C, k_y.D))
    return np.block([[ap + gain * bp @ dk @ cp, gain * bp @ ck], [bk @ cp, ak]])


def spectral_radius(m: np.ndarray) -> float:
    """Largest eigenvalue magnitude of ``m``."""
    return float(np.max(np.abs(np.linalg.eigvals(m)))) if m.size else 0.0


def is_stable(k_y: ct.StateSpace, plant: ct.StateSpace, gain: float = 1.0) -> bool:
    """Every closed-loop eigenvalue strictly inside the unit circle."""
    return spectral_radius(closed_loop_matrix(k_y, plant, gain)) < 1.0


def frequency_response(sys: ct.StateSpace, w: np.ndarray) -> np.ndarray:
    """``L(e^{j w T})`` of a discrete SISO system from its matrices, vectorised."""
    a, b, c, d = (np.asarray(m) for m in (sys.A, sys.B, sys.C, sys.D))
    w = np.atleast_1d(np.asarray(w, dtype=float))
    if a.shape[0] == 0:
        return np.full(w.shape, complex(d[0, 0]))
    z = np.exp(1j * w * sys.dt)
    m = z[:, None, None] * np.eye(a.shape[0]) - a
    rhs = np.broadcast_to(b.astype(complex), (w.size,) + b.shape)
    try:
        x = np.linalg.solve(m, rhs)
    except np.linalg.LinAlgError:  # a pole on the unit circle (an integrator at z = 1)
        return np.array([_response_at(mi, b, c, d) for mi in m])
    return (c @ x)[:, 0, 0] + d[0, 0]


def _response_at(m: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> complex:
    """``C m^-1 B + D`` at one frequency; infinite at a pole."""
    try:
        return complex((c @ np.linalg.solve(m, b.astype(complex)))[0, 0] + d[0, 0])
    except np.linalg.LinAlgError:
        return complex(math.inf)


def sweep(dt: float, points: int = SWEEP_POINTS) -> np.ndarray:
    """Log-spaced frequencies from :data:`SWEEP_LOW` to just below Nyquist ``pi / dt``."""
    return np.logspace(np.log10(SWEEP_LOW), np.log10(np.pi / dt * (1 - 1e-9)), points)


def _roots(fun: Callable[[float], float], w: np.ndarray, values: np.ndarray) -> np.ndarray:
    """The roots of ``fun`` at the sign changes of ``values`` on ``w``, refined (brentq)."""
    idx = np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0)
    return np.array([scipy.optimize.brentq(fun, w[i], w[i + 1], xtol=1e-12) for i in idx])


@dataclass(frozen=True)
class Crossings:
    """Crossovers of a loop: gain crossovers ``wgc`` with their phase margins (deg, in
    python-control's convention ``mod(angle L, 360) - 180``), and the crossings of the
    negative real axis ``wpc`` with their gain margins ``gm = 1/|L|``."""

    wgc: np.ndarray
    pm_deg: np.ndarray
    wpc: np.ndarray
    gm: np.ndarray


def crossings(loop: ct.StateSpace) -> Crossings:
    """The exact crossovers of ``loop``: sign changes of ``|L| - 1`` and ``Im L`` on the
    sweep, refined by brentq; w = 0 and w = pi/T (L real there) count as crossings of
    the negative real axis when L < 0 there."""
    w = sweep(loop.dt)
    resp = frequency_response(loop, w)
    wgc = _roots(lambda x: abs(frequency_response(loop, x)[0]) - 1.0, w, np.abs(resp) - 1.0)
    wpc = _roots(lambda x: frequency_response(loop, x)[0].imag, w, resp.imag)
    wpc = np.concatenate([[0.0], wpc, [np.pi / loop.dt]])
    l_pc = frequency_response(loop, wpc)
    negative = l_pc.real < 0
    pm = np.remainder(np.angle(frequency_response(loop, wgc), deg=True), 360.0) - 180.0
    return Crossings(wgc, pm, wpc[negative], 1.0 / np.abs(l_pc[negative]))


def python_control_margins(loop: ct.StateSpace) -> dict:
    """:func:`control.stability_margins` (every crossing) on an FRD of the exact response."""
    w = sweep(loop.dt, FRD_POINTS)
    frd = ct.frd(frequency_response(loop, w), w, smooth=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, _, wpc, wgc, _ = ct.stability_margins(frd, returnall=True)
    return {"gain_margins": np.atleast_1d(gm).tolist(),
            "phase_crossings_rad_s": np.atleast_1d(wpc).tolist(),
            "phase_margins_deg": np.atleast_1d(pm).tolist(),
            "gain_crossovers_rad_s": np.atleast_1d(wgc).tolist()}


def verified_gain_margins(gm: np.ndarray, k_y: ct.StateSpace, plant: ct.StateSpace
                          ) -> tuple[float | None, float | None]:
    """The nearest candidates below and above 1 at which stability is really lost.

    A candidate g counts when the loop is stable at ``g (1 -+ GAIN_CHECK)`` on the
    side of 1 and unstable just beyond; None where there is none.
    """
    low, high = None, None
    for g in np.sort(gm[np.isfinite(gm) & (gm > 0)]):
        inside, outside = (g * (1 - GAIN_CHECK), g * (1 + GAIN_CHECK)) if g > 1 else \
            (g * (1 + GAIN_CHECK), g * (1 - GAIN_CHECK))
        if is_stable(k_y, plant, inside) and not is_stable(k_y, plant, outside):
            if g > 1 and (high is None or g < high):
                high = float(g)
            if g < 1 and (low is None or g > low):
                low = float(g)
    return low, high


def phase_delay_margin(cross: Crossings) -> tuple[float | None, float, float]:
    """``min mod(PM, 360) / w_c`` over the crossovers: ``(margin s, w_c, PM deg)``.

    A negative PM (the Nyquist plot passes -1 on the far side) needs 360 + PM of lag,
    not 0. None when |L| never crosses 1.
    """
    ok = cross.wgc > 0
    if not np.any(ok):
        return None, math.nan, math.nan
    dm = np.radians(np.remainder(cross.pm_deg[ok], 360.0)) / cross.wgc[ok]
    i = int(np.argmin(dm))
    return float(dm[i]), float(cross.wgc[ok][i]), float(cross.pm_deg[ok][i])


def eigen_delay_margin(prepared, run: RunSetup, k_y: ct.StateSpace, upper: float
                       ) -> float | None:
    """The smallest extra delay in ``[0, upper]`` at which the exact fractional-delay loop
    has an eigenvalue on the unit circle: a scan of :data:`DELAY_SCAN_STEPS` steps, then
    bisection to :data:`DELAY_TOLERANCE` (None when stable throughout)."""
    matrices = plant_matrices(prepared.plant, run.plant_params, run.actuator_bandwidth,
                              run.actuator_damping)

    def stable(extra: float) -> bool:
        return is_stable(k_y, plant_ss(prepared, run, extra, matrices))

    grid = np.linspace(0.0, upper, DELAY_SCAN_STEPS + 1)
    for good, bad in zip(grid[:-1], grid[1:], strict=True):
        if not stable(bad):
            while bad - good > DELAY_TOLERANCE:
                mid = 0.5 * (good + bad)
                good, bad = (mid, bad) if stable(mid) else (good, mid)
            return float(good)
    return None


@dataclass(frozen=True)
class LinearMargins:
    """Margins of the linear loop broken at the plant input (network off).

    Attributes
    ----------
    delay_margin_s : float or None
        ``mod(PM, 360) / w_c`` at the binding crossover (extra delay, s).
    delay_margin_eig_s : float or None
        The smallest extra delay with an eigenvalue on the unit circle, exact
        for the sampled loop (None: none up to twice the phase-based margin + 0.1 s).
    gain_margin_low, gain_margin_high : float or None
        Factors on the plant's input below and above 1 where the loop loses
        stability (None: there is none).
    phase_margin_deg, crossover_rad_s : float
        Of the binding crossover.
    crossings : Crossings
        Every crossover.
    python_control : dict
        :func:`control.stability_margins` on the FRD (the cross-check).
    spectral_radius : float
        Of the closed loop at the run's delay and gain; at 1 or above the loop is
        unstable there and the margins mean nothing (``stable`` False).
    controller_order, plant_order : int
        Orders of K_y and of the discrete plant with its delay states.
    exact : bool
        The plant is linear and the model affine in u: the loop is the nonlinear
        loop's, not a linearisation.
    controller, plant : control.StateSpace
        The full controller (inputs ``[y, ybar..., y_c]``) and the discrete plant.
    """

    delay_margin_s: float | None
    delay_margin_eig_s: float | None
    gain_margin_low: float | None
    gain_margin_high: float | None
    phase_margin_deg: float
    crossover_rad_s: float
    crossings: Crossings
    python_control: dict
    spectral_radius: float
    controller_order: int
    plant_order: int
    exact: bool
    controller: ct.StateSpace
    plant: ct.StateSpace

    @property
    def stable(self) -> bool:
        """The linear loop is stable at the run's own delay and gain."""
        return self.spectral_radius < 1.0


def is_exact(prepared) -> bool:
    """The plant is linear in (x, u) and the model's y^(r) affine in u."""
    plant, model = prepared.plant, prepared.model
    z = ca.vertcat(plant.x, plant.u)
    linear = not ca.depends_on(ca.jacobian(plant.xdot, z), z) and not ca.depends_on(
        ca.jacobian(ca.vertcat(plant.y, plant.ybar), plant.x), plant.x)
    affine = not ca.depends_on(ca.jacobian(model.derivatives[-1], model.u), model.u)
    return bool(linear and affine)


def critical_crossover(prepared, run: RunSetup) -> float | None:
    """The gain crossover of the linear loop of ``run`` (network off) with the smallest
    delay margin, rad/s (:func:`phase_delay_margin`); None when |L| never crosses 1 or the
    loop cannot be linearised."""
    try:
        k_y = feedback_part(controller_ss(prepared, run), 1 + prepared.plant.n_ybar)
    except ValueError:
        return None
    _, wc, _ = phase_delay_margin(crossings(-ct.series(plant_ss(prepared, run), k_y)))
    return float(wc) if math.isfinite(wc) else None


def linear_margins(prepared, run: RunSetup) -> LinearMargins:
    """Gain, phase and delay margins of the linear loop of ``run`` (network off)."""
    controller = controller_ss(prepared, run)
    k_y = feedback_part(controller, 1 + prepared.plant.n_ybar)
    plant = plant_ss(prepared, run)
    loop = -ct.series(plant, k_y)
    cross = crossings(loop)
    low, high = verified_gain_margins(cross.gm, k_y, plant)
    dm, wc, pm = phase_delay_margin(cross)
    longest = (MAX_DELAY_SUBSTEPS - 1) * prepared.spec.sample_time / prepared.spec.plant_substeps
    upper = min(2.0 * (dm if dm is not None else 1.0) + 0.1, longest - run_delay(prepared, run))
    return LinearMargins(
        delay_margin_s=dm, delay_margin_eig_s=eigen_delay_margin(prepared, run, k_y, upper),
        gain_margin_low=low, gain_margin_high=high, phase_margin_deg=pm, crossover_rad_s=wc,
        crossings=cross, python_control=python_control_margins(loop),
        spectral_radius=spectral_radius(closed_loop_matrix(k_y, plant)),
        controller_order=int(k_y.nstates), plant_order=int(plant.nstates),
        exact=is_exact(prepared), controller=controller, plant=plant)
