"""Linear parts of the controller, designed with python-control (Fig. 1-2).

The reference model (30) with its hedge input, the target G_d (12)/(32), the
stabilising compensator (17) of order r-1, the error dynamics Abar (18), the
Lyapunov matrix P of (27) and the observer gain K of (19). Each part is also
discretised for the sample time (zero-order hold on its inputs).

Every matrix handed on is rounded to 12 significant digits, so that the
generated C does not change with the last bits of a LAPACK build; the checks
run on the rounded matrices.

python-control is imported by the functions that use it: with scipy.signal and
matplotlib it costs seconds of start-up, which a command whose linear design comes
from the preparation cache (:mod:`nacgen.prepared`) does not pay.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from nacgen.design.spec import DesignSpec
from nacgen.errors import DesignCheckError

#: Largest accepted Lyapunov backward error, see :func:`lyapunov_residual`.
LYAPUNOV_TOLERANCE = 1e-10
#: Significant digits kept of every design matrix.
DIGITS = 12


def canonical(m) -> np.ndarray:
    """``m`` as a float array rounded to :data:`DIGITS` significant digits."""
    arr = np.atleast_1d(np.asarray(m, dtype=float))
    return np.array([float(f"{v:.{DIGITS}g}") for v in arr.ravel()]).reshape(arr.shape)


def poly_from_poles(poles) -> np.ndarray:
    """Real monic polynomial coefficients, highest power first, from its roots."""
    return np.real(np.poly(np.asarray(poles, dtype=complex)))


def place(a: np.ndarray, b: np.ndarray, poles, what: str) -> np.ndarray:
    """``control.place``: the gain F with ``eig(a - b F) = poles``, as a 2-D array.

    Raises
    ------
    DesignCheckError
        python-control refuses the poles (a pole repeated more often than b has
        columns, a placement too ill-conditioned to succeed) or gives a
        non-finite gain; the message names the design-file key.
    """
    import control as ct

    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            gain = np.atleast_2d(ct.place(a, b, poles))
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise DesignCheckError(f"{what}: pole placement failed ({str(exc).splitlines()[0]}); "
                               "use distinct poles of moderate speed") from None
    if caught:
        raise DesignCheckError(f"{what}: pole placement did not converge "
                               f"({str(caught[0].message).splitlines()[0]}); use distinct "
                               "poles of moderate speed")
    if not np.all(np.isfinite(gain)):
        raise DesignCheckError(f"{what}: pole placement gave a non-finite gain: use slower "
                               "poles")
    return gain


def require_finite(name: str, m: np.ndarray) -> None:
    """Raise when a design matrix holds NaN or inf (a design value that overflows)."""
    if not np.all(np.isfinite(m)):
        raise DesignCheckError(f"{name} has non-finite entries: a design value overflows "
                               "(check target.b0 and the poles)")


def chain(r: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The r-integrator chain ``(A, b, c)`` of (18')."""
    return np.eye(r, k=1), np.eye(r)[:, [r - 1]], np.eye(r)[[0], :]


@dataclass(frozen=True)
class Discrete:
    """``x+ = Phi x + Gamma u``: a part discretised with a zero-order hold."""

    phi: np.ndarray
    gamma: np.ndarray


def discretise(a: np.ndarray, b: np.ndarray, ts: float) -> Discrete:
    """Zero-order-hold discretisation of ``xdot = a x + b u`` (python-control ``c2d``)."""
    import control as ct

    if a.shape[0] == 0:
        return Discrete(np.zeros((0, 0)), np.zeros((0, b.shape[1])))
    sys = ct.c2d(ct.ss(a, b, np.eye(a.shape[0]), 0), ts, method="zoh")
    return Discrete(canonical(sys.A), canonical(sys.B))


@dataclass(frozen=True)
class ReferenceModel:
    """Reference model (30) in phase variables ``x_rm = [y_rm, ..., y_rm^(r-1)]``.

    ``y_rm^(r) = -alpha . x_rm + alpha_0 y_c - b0 v_h``: unit DC gain, the hedge
    v_h entering the highest-derivative channel (docs/reading-notes.md, (35)).
    """

    alpha: np.ndarray  # alpha_0 .. alpha_{r-1}
    a: np.ndarray  # continuous A (r x r)
    b: np.ndarray  # continuous B (r x 2), inputs [y_c, v_h]
    discrete: Discrete

    @property
    def settling_time(self) -> float:
        """The 2 % settling time, s: ``4 / min |Re p|`` over the poles of (30)."""
        return float(4.0 / np.min(-np.linalg.eigvals(self.a).real))


@dataclass(frozen=True)
class Compensator:
    """Compensator (17): ``eta' = A_c eta + b_c e``, ``v_dc = c_c eta + d_c e``."""

    a_c: np.ndarray
    b_c: np.ndarray
    c_c: np.ndarray
    d_c: np.ndarray
    discrete: Discrete


@dataclass(frozen=True)
class LinearDesign:
    """All linear parts of one design, with their continuous and discrete forms."""

    r: int
    b0: float
    a: np.ndarray  # a_0 .. a_{r-1} of G_d
    reference_model: ReferenceModel
    compensator: Compensator
    abar: np.ndarray  # (18)
    bbar: np.ndarray  # [b b0; 0]
    cbar: np.ndarray  # blockdiag(c, I) of (19)
    k: np.ndarray  # observer gain (19)
    q: np.ndarray
    p: np.ndarray  # Abar^T P + P Abar = -Q
    observer: Discrete  # E_hat+ = Phi E_hat + Gamma z, z = [e; eta]  (20)
    sample_time: float

    @property
    def g_d_den(self) -> np.ndarray:
        """The denominator of G_d, highest power first: ``[1, a_(r-1), ..., a_0]`` (12)."""
        return np.concatenate([[1.0], self.a[::-1]])

    @property
    def g_d(self):
        """G_d (12)/(32), ``b0 / (s^r + a_(r-1) s^(r-1) + ... + a_0)``, as a
        ``control.TransferFunction``."""
        import control as ct

        return ct.tf([self.b0], self.g_d_den)


def reference_model(spec: DesignSpec) -> ReferenceModel:
    """Reference model (30) with the hedge input, in phase-variable form."""
    r, b0, ts = spec.relative_degree, spec.target.b0, spec.sample_time
    den = poly_from_poles(spec.reference_model.poles)  # 1, c_{r-1}, ..., c_0
    alpha = den[::-1][:r]
    a_ch, b_ch, _ = chain(r)
    a = a_ch - b_ch @ alpha[None, :]
    b = np.hstack([b_ch * alpha[0], -b0 * b_ch])
    return ReferenceModel(canonical(alpha), canonical(a), canonical(b), discretise(a, b, ts))


def compensator(spec: DesignSpec, a_g: np.ndarray) -> Compensator:
    """Compensator (17) by pole placement: order r-1, plus its extensions' states.

    State feedback ``v_dc = F [e, ..., e^(r-1)]`` placed on the error chain
    ``e^(r) = -a . e - b0 v_dc`` (16), with the r-1 unmeasured derivatives
    from a reduced-order observer driven by e; the observer state is eta.
    The closed loop Abar (18) then has the union of both pole sets.

    With ``compensator.integral`` (an extension, ``docs/extensions.md``) the chain is
    augmented by ``xi' = e`` and the feedback ``F_xi xi + F [e, ...]`` is placed with
    r + 1 poles; eta is then ``[xi; w]`` (w the reduced observer's state), so a
    constant error is driven to zero by the linear part alone.

    With ``compensator.filter_time_constant = tau_f > 0`` the compensator so designed
    is driven by the filtered error ``e_f' = (e - e_f) / tau_f`` instead of e
    (:func:`with_filter`): the filter's lag is in Abar (18), and so in P and K.
    """
    r, b0 = spec.relative_degree, spec.target.b0
    integral = spec.compensator.integral
    a_ch, b_ch, c = chain(r)
    a_e = a_ch - b_ch @ a_g[None, :]
    b_e = -b0 * b_ch
    if integral:  # states [xi, e, e', ...]; the minus sign of b_e is in the feedback F
        a_aug = np.block([[np.zeros((1, 1)), c], [np.zeros((r, 1)), a_e]])
        b_aug = np.vstack([[[0.0]], b0 * b_ch])
        f_all = place(a_aug, b_aug, spec.compensator.feedback_poles,
                      "compensator.feedback_poles")
        f_xi, f = f_all[:, :1], f_all[:, 1:]
    else:
        f = place(a_e, b0 * b_ch, spec.compensator.feedback_poles, "compensator.feedback_poles")
        f_xi = np.zeros((1, 0))
    if r == 1:
        n_xi = f_xi.shape[1]
        a_c, b_c = np.zeros((n_xi, n_xi)), np.ones((n_xi, 1))
        return _finish(spec, a_c, b_c, f_xi, f)
    a11, a12, a21, a22 = a_e[:1, :1], a_e[:1, 1:], a_e[1:, :1], a_e[1:, 1:]
    b1, b2 = b_e[:1], b_e[1:]
    ell = place(a22.T, a12.T, spec.compensator.observer_poles, "compensator.observer_poles").T
    f1, f2 = f[:, :1], f[:, 1:]
    d_c = f1 + f2 @ ell
    a_w = a22 - ell @ a12 + (b2 - ell @ b1) @ f2
    b_w = (a22 - ell @ a12) @ ell + a21 - ell @ a11 + (b2 - ell @ b1) @ d_c
    if integral:  # eta = [xi; w]: xi' = e, w' = a_w w + (b2 - L b1) F_xi xi + b_w e
        a_c = np.block([[np.zeros((1, 1)), np.zeros((1, r - 1))],
                        [(b2 - ell @ b1) @ f_xi, a_w]])
        b_c = np.vstack([[[1.0]], b_w])
        c_c = np.hstack([f_xi, f2])
    else:
        a_c, b_c, c_c = a_w, b_w, f2
    return _finish(spec, a_c, b_c, c_c, d_c)


def with_filter(a_c, b_c, c_c, d_c, tau_f: float):
    """The compensator ``(a_c, b_c, c_c, d_c)`` in series after ``1 / (tau_f s + 1)``.

    States ``[eta; e_f]``: ``e_f' = (e - e_f) / tau_f``, ``eta' = a_c eta + b_c e_f``,
    ``v_dc = c_c eta + d_c e_f`` (no direct feedthrough of the measured error).
    """
    n = a_c.shape[0]
    a = np.block([[a_c, b_c], [np.zeros((1, n)), np.full((1, 1), -1.0 / tau_f)]])
    b = np.vstack([np.zeros((n, 1)), np.full((1, 1), 1.0 / tau_f)])
    return a, b, np.hstack([c_c, d_c]), np.zeros((1, 1))


def _finish(spec: DesignSpec, a_c, b_c, c_c, d_c) -> Compensator:
    """The compensator with its measurement filter (if any), rounded and discretised."""
    tau_f = spec.compensator.filter_time_constant
    if tau_f > 0:
        a_c, b_c, c_c, d_c = with_filter(a_c, b_c, c_c, d_c, tau_f)
    a_c, b_c, c_c, d_c = (canonical(m) for m in (a_c, b_c, c_c, d_c))
    return Compensator(a_c, b_c, c_c, d_c, discretise(a_c, b_c, spec.sample_time))


def error_dynamics(r: int, b0: float, a_g: np.ndarray, comp: Compensator):
    """``(Abar, bbar)`` of (18), for a compensator of any order."""
    a_ch, b_ch, c = chain(r)
    top = np.hstack([a_ch - b_ch @ (b0 * comp.d_c @ c + a_g[None, :]), -b0 * b_ch @ comp.c_c])
    bottom = np.hstack([comp.b_c @ c, comp.a_c])
    abar = np.vstack([top, bottom])
    bbar = np.vstack([b_ch * b0, np.zeros((comp.a_c.shape[0], 1))])
    return canonical(abar), canonical(bbar)


def lyapunov_residual(abar: np.ndarray, p: np.ndarray, q: np.ndarray) -> float:
    """Backward error ``||Abar^T P + P Abar + Q|| / (2 ||Abar|| ||P|| + ||Q||)`` (Frobenius)."""
    norm = np.linalg.norm
    return float(norm(abar.T @ p + p @ abar + q) / (2 * norm(abar) * norm(p) + norm(q)))


def _require_hurwitz(m: np.ndarray, what: str) -> None:
    eig = np.linalg.eigvals(m)
    worst = float(np.max(eig.real))
    if worst >= 0:
        raise DesignCheckError(f"{what} is not Hurwitz (largest real part of an eigenvalue "
                               f"{worst:.4g}): the placement did not achieve the poles asked "
                               "for; use slower, distinct poles")


def _require_lhp(poles, what: str) -> None:
    bad = [p for p in poles if p.real >= 0]
    if bad:
        raise DesignCheckError(f"{what}: pole {bad[0]:.4g} is not in the open left half plane")


#: Smallest accepted ``||H0||`` of :func:`model_error_estimator` relative to ``||bbar||``.
ESTIMATOR_TOLERANCE = 1e-12


def model_error_estimator(lin: LinearDesign) -> np.ndarray:
    """The row ``h`` with ``h . nu`` an estimate of ``v_ad - Delta`` from the observer's
    innovation ``nu = z - Cbar E_hat`` (the Q-modification, docs/extensions.md).

    The observer's error ``eps = E - E_hat`` obeys ``eps' = (Abar - K Cbar) eps + bbar
    (v_ad - Delta)`` by (18)-(19), and ``nu = Cbar eps``: at DC, ``nu = H0 (v_ad - Delta)``
    with ``H0 = -Cbar (Abar - K Cbar)^-1 bbar``; ``h = H0^T / (H0^T H0)`` is its least-squares
    left inverse (``h H0 = 1``), rounded as every design matrix.

    Raises
    ------
    DesignCheckError
        ``H0`` is (numerically) zero: the innovation does not see the model error.
    """
    h0 = -lin.cbar @ np.linalg.solve(lin.abar - lin.k @ lin.cbar, lin.bbar)
    size = float(np.linalg.norm(h0))
    if not size > ESTIMATOR_TOLERANCE * float(np.linalg.norm(lin.bbar)):
        raise DesignCheckError("adaptation.q_window: the observer's innovation does not see "
                               "the model error (its DC gain H0 is 0): the Q-modification "
                               "cannot estimate it")
    return canonical(h0.T / (size * size))


def linear_design(spec: DesignSpec) -> LinearDesign:
    """Design every linear part of ``spec`` and check it (see :func:`_linear_design`).

    Floating-point overflow inside the numerics is not printed: the checks
    refuse a non-finite result with one line.
    """
    with np.errstate(all="ignore"):
        return _linear_design(spec)


def _linear_design(spec: DesignSpec) -> LinearDesign:
    """Design every linear part of ``spec`` and check it.

    Raises
    ------
    DesignCheckError
        A pole outside the open left half plane, Abar or Abar - K Cbar not
        Hurwitz, P not positive definite, or a Lyapunov residual above
        :data:`LYAPUNOV_TOLERANCE`.
    """
    r, b0 = spec.relative_degree, spec.target.b0
    for what, poles in (("reference_model.poles", spec.reference_model.poles),
                        ("compensator.feedback_poles", spec.compensator.feedback_poles),
                        ("compensator.observer_poles", spec.compensator.observer_poles),
                        ("observer.poles", spec.observer.poles)):
        _require_lhp(poles, what)
    import control as ct

    a_g = np.asarray(spec.target.a, dtype=float)
    rm = reference_model(spec)
    comp = compensator(spec, a_g)
    abar, bbar = error_dynamics(r, b0, a_g, comp)
    for name, m in (("reference model (30)", rm.discrete.phi), ("compensator (17)", comp.c_c),
                    ("compensator (17) d_c", comp.d_c), ("Abar (18)", abar)):
        require_finite(name, m)
    _require_hurwitz(abar, "Abar (18)")
    n_eta = comp.a_c.shape[0]
    cbar = np.zeros((1 + n_eta, r + n_eta))
    cbar[0, 0] = 1.0
    cbar[1:, r:] = np.eye(n_eta)
    k = canonical(place(abar.T, cbar.T, spec.observer.poles, "observer.poles").T)
    _require_hurwitz(abar - k @ cbar, "Abar - K Cbar (19)")
    q = np.diag(spec.lyapunov.q_diag)
    require_finite("K of (19)", k)
    p = canonical(ct.lyap(abar.T, q, method="scipy"))
    p = canonical((p + p.T) / 2)
    require_finite("P of (27)", p)
    residual = lyapunov_residual(abar, p, q)
    if residual > LYAPUNOV_TOLERANCE:
        raise DesignCheckError(f"Lyapunov residual {residual:.3g} exceeds {LYAPUNOV_TOLERANCE:g}")
    if np.min(np.linalg.eigvalsh(p)) <= 0:
        raise DesignCheckError("P of (27) is not positive definite")
    observer = discretise(abar - k @ cbar, k, spec.sample_time)
    require_finite("the discrete observer (19)-(20)", observer.phi)
    return LinearDesign(
        r=r, b0=b0, a=a_g, reference_model=rm, compensator=comp, abar=abar,
        bbar=bbar, cbar=cbar, k=k, q=q, p=p, observer=observer, sample_time=spec.sample_time,
    )
