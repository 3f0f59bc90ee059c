"""``nacgen new NAME``: a starter design file and plant module for a user to fill in.

Adding a plant is a two-file job: ``design/NAME_plant.py`` (the true plant, the
designer's approximate model and the scenarios, as CasADi expressions) and
``design/NAME.toml`` (every design parameter). The starter works as written - a plant of
the chosen relative degree r with an unmodelled quadratic damping - so that ``nacgen
generate``, ``check``, ``simulate``, ``validate``, ``margin``, ``montecarlo`` and ``tune``
run on it before any edit.

The design's numbers are derived from r and the sample time T_s (:func:`derive`), not
fixed, and chosen to be robust rather than fast, so that a user's own plant of that r put
in their place does not burst on its first run (measured on a first-order plant with an
unmodelled second-order actuator near crossover, ``tests/designs/lag_plant.py``):

* bandwidth ``w = OMEGA_SAMPLES / T_s`` (4 rad/s at 100 Hz): the reference model's poles at
  w, the compensator's at 2-3 w, the observers' at 6-12 w (all well below Nyquist);
* the training signal's weight ``Q`` scaled so that xi = E^T P bbar is the size of a
  constant error e at rest; the network's adaptation gain ``gamma_w`` such that
  its integral action on a constant error (``gamma_w |sigma_bar|^2 xi/e`` at rest, the
  network seen as an integrator of xi) puts the zero it adds to the compensator at
  ``NN_ZERO w``, a quarter of the loop's bandwidth: the network corrects slowly what the
  compensator leaves, and costs little phase at crossover; ``gamma_v = gamma_w / 3``;
* the damping ``k`` of (27) such that the weights forget at ``LEAK w`` (``gamma_w k``): a
  bounded excursion under unmodelled dynamics instead of a drift;
* the input normalisation ``v_scale = w^r`` (the pseudo-control of a unit step at
  bandwidth w) and the weight bounds from it.
"""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path

import numpy as np

from nacgen.design.spec import c_identifier
from nacgen.errors import GenerationError
from nacgen.fileio import write_file

#: The bandwidth w of the starter's reference model is this over the sample time.
OMEGA_SAMPLES = 0.04
#: The network's integral action puts its zero at this share of w.
NN_ZERO = 0.25
#: The weights forget at this share of w (``gamma_w k``).
LEAK = 0.04
#: Relative degrees the starter writes a plant for.
DEGREES = (1, 2, 3)
#: Hidden sigmoids of the starter's network.
HIDDEN = 6

_HEAD = '''"""Plant module of the {name} design (written by `nacgen new`; edit it).

Three functions, referenced from {name}.toml:

* plant()     -> nacgen.plant.Plant: the true plant (1), xdot = f(x, u), controlled
                 output y = g(x), further measured outputs ybar, input delay, and the
                 names and units shown of y and u (Signal);
* model()     -> nacgen.plant.ApproximateModel: the designer's estimates of
                 [y', ..., y^(r)] from (y, ybar, u) and uncertain parameter estimates (3);
                 only y^(r) may depend on u; if it is not affine in u, nacgen inverts
                 it by Newton iterations (see [inversion] in {name}.toml);
* scenarios() -> list of nacgen.simulation.scenarios.Scenario, one named "nominal".

Everything else (integrator chain, G_d, compensator, Abar, P, K, network sizes,
hedge) is derived from {name}.toml. Its numbers were derived by `nacgen new` from the
relative degree ({r}) and the sample time ({ts:g} s) for robustness: see its comments.
"""

import casadi as ca

from nacgen.plant.model import ApproximateModel, Plant, Signal
from nacgen.simulation.scenarios import Scale, Scenario, StepCommand

# TODO: your plant's constants.
'''

_PLANTS = {
    1: '''DAMPING = -1.5       # 1/s
QUADRATIC = 0.5      # unmodelled quadratic damping
GAIN = 2.0           # control power
INPUT_DELAY = {delay!r}   # s, a multiple of sample_time / plant_substeps


def plant() -> Plant:
    """TODO: the true plant. Here: y' = a y - c y|y| + b u, with y the only output."""
    x = ca.SX.sym("x", 1)
    u = ca.SX.sym("u")
    y = x[0]
    xdot = ca.vertcat(DAMPING * y - QUADRATIC * y * ca.fabs(y) + GAIN * u)
    # TODO: the output's name and the unit its commands and errors are shown in
    # (Signal.degrees("name") for an output in radians shown in degrees).
    return Plant("{name}", x, u, xdot, y, ca.SX(0, 1), ("y",), INPUT_DELAY,
                 output=Signal("y"), input=Signal("u"))


def model() -> ApproximateModel:
    """TODO: the designer's model. Here: y' ~ a_hat y + b_hat u (affine in u)."""
    y, ybar, u = ca.SX.sym("y"), ca.SX(0, 1), ca.SX.sym("u")
    est = ca.SX.sym("estimates", 2)
    return ApproximateModel(y, ybar, u, est, ("a_hat", "b_hat"), (DAMPING, GAIN),
                            est[0] * y + est[1] * u)
''',
    2: '''OMEGA = 1.0          # rad/s, natural frequency
ZETA = 0.3           # damping ratio
QUADRATIC = 0.5      # unmodelled quadratic damping of the rate
GAIN = 2.0           # control power
INPUT_DELAY = {delay!r}   # s, a multiple of sample_time / plant_substeps


def plant() -> Plant:
    """TODO: the true plant. Here: y'' = -w^2 y - 2 zeta w y' - c y'|y'| + b u, measured y
    and y' (ybar)."""
    x = ca.SX.sym("x", 2)
    u = ca.SX.sym("u")
    y, yd = x[0], x[1]
    xdot = ca.vertcat(yd, -OMEGA ** 2 * y - 2 * ZETA * OMEGA * yd
                      - QUADRATIC * yd * ca.fabs(yd) + GAIN * u)
    return Plant("{name}", x, u, xdot, y, yd, ("y", "yd"), INPUT_DELAY,
                 output=Signal("y"), input=Signal("u"))


def model() -> ApproximateModel:
    """TODO: the designer's model. Here: y' = ybar, y'' ~ -w_hat^2 y - 2 zeta w ybar + b_hat u."""
    y, yd, u = ca.SX.sym("y"), ca.SX.sym("yd"), ca.SX.sym("u")
    est = ca.SX.sym("estimates", 2)
    second = -est[0] * y - 2 * ZETA * OMEGA * yd + est[1] * u
    return ApproximateModel(y, yd, u, est, ("w2_hat", "b_hat"), (OMEGA ** 2, GAIN),
                            ca.vertcat(yd, second))
''',
    3: '''OMEGA = 1.0          # rad/s, natural frequency
ZETA = 0.3           # damping ratio
QUADRATIC = 0.5      # unmodelled quadratic damping of the rate
GAIN = 2.0           # control power
LAG = 0.05           # s, a first-order actuator lag of the plant
INPUT_DELAY = {delay!r}   # s, a multiple of sample_time / plant_substeps


def plant() -> Plant:
    """TODO: the true plant. Here: y'' = -w^2 y - 2 zeta w y' - c y'|y'| + b a with the
    actuator a' = (u - a) / lag, measured y and y' (ybar)."""
    x = ca.SX.sym("x", 3)
    u = ca.SX.sym("u")
    y, yd, a = x[0], x[1], x[2]
    xdot = ca.vertcat(yd, -OMEGA ** 2 * y - 2 * ZETA * OMEGA * yd
                      - QUADRATIC * yd * ca.fabs(yd) + GAIN * a, (u - a) / LAG)
    return Plant("{name}", x, u, xdot, y, yd, ("y", "yd", "a"), INPUT_DELAY,
                 output=Signal("y"), input=Signal("u"))


def model() -> ApproximateModel:
    """TODO: the designer's model. Here, the lag's state unmeasured: y' = ybar,
    y'' ~ -2 zeta w ybar, y^(3) ~ (2 zeta w)^2 ybar + b_hat / lag u."""
    y, yd, u = ca.SX.sym("y"), ca.SX.sym("yd"), ca.SX.sym("u")
    est = ca.SX.sym("estimates", 1)
    m = -2 * ZETA * OMEGA
    return ApproximateModel(y, yd, u, est, ("b_hat",), (GAIN,),
                            ca.vertcat(yd, m * yd, m * m * yd + est[0] / LAG * u))
''',
}

_SCENARIOS = '''

def scenarios() -> list[Scenario]:
    """TODO: your scenarios; commands are in the output's unit shown (Signal above)."""
    steps = StepCommand({times}, (0.0, 0.5, -0.5, 0.0))
    estimate = "{estimate}"
    return [
        Scenario("nominal", "+-0.5 steps", {duration}, steps),
        Scenario(f"uncertain-{{estimate}}0.5", f"{{estimate}} = 0.5 its true value", {duration},
                 steps, params={{estimate: Scale(0.5)}}),
        Scenario("limits-hedged", "|u| <= 0.3", {duration}, steps, actuator=(0.3, 5.0)),
        Scenario("limits-unhedged", "|u| <= 0.3, no hedging", {duration}, steps, hedging=False,
                 actuator=(0.3, 5.0), expect_healthy=False),
    ]
'''

DESIGN_TEMPLATE = '''# {name}: written by `nacgen new` for relative degree {r} and sample time
# {ts:g} s; edit with {name}_plant.py. Every key is required unless marked optional;
# unknown keys are errors.
# Poles: a number, or [re, im] for re +- j im. The numbers are derived for robustness
# (nacgen/starter.py): bandwidth w = {omega:g} rad/s ({omega_samples:g} / sample_time).

name = "{name}"
plant = "{name}_plant.py:plant"
model = "{name}_plant.py:model"
scenarios = "{name}_plant.py:scenarios"
relative_degree = {r}                        # TODO: r of y w.r.t. u (checked against the plant)
sample_time = {ts!r}
plant_substeps = 2

[target]            # G_d = b0 / (s^r + a_(r-1) s^(r-1) + ... + a_0), (12)
b0 = 1.0
a = {a}                                  # a_0 ... a_(r-1): r entries

[reference_model]   # (30): r poles around w, unit DC gain
poles = {rm_poles}

[compensator]       # (17): r state-feedback poles (2-3 w), r - 1 reduced-observer poles (6 w)
feedback_poles = {feedback}
observer_poles = {comp_observer}

[observer]          # (19): 2r - 1 poles of Abar - K Cbar (8-12 w)
poles = {observer}

[lyapunov]          # Q of (27): 2r - 1 positive entries, scaled so that xi ~ e at rest
q_diag = {q}

[network]           # (21), (25), (28)
n1 = {n1}                                     # >= plant order n
n2 = {n2}
activation_potential = 1.0
sample_spacing = {spacing!r}                     # d, a multiple of sample_time
y_scale = 1.0                              # TODO: about the commands' amplitude
v_scale = {v_scale}                          # w^r: the pseudo-control of a unit step
init_scale = 0.1
seed = 1

[adaptation]        # (27): its integral action's zero at w / 4, forgetting at w / 25
gamma_v = {gamma_v}
gamma_w = {gamma_w}
k = {k}
v_norm_bound = 10.0
w_norm_bound = {w_bound}

[actuator]          # TODO: your actuator's limits (here w^r / 2 and 25 w^r)
magnitude_limit = {magnitude}
rate_limit = {rate}

[inversion]         # Newton iterations when the model is not affine in u
newton_iterations = 8
tolerance = 1e-9

# What the controller does not know about the plant, inherited by every run (README,
# "The true plant"); uncomment to simulate an unmodelled actuator, say:
# [true_plant]
# actuator_bandwidth = 30.0                # rad/s, 2nd order in series with u (0: none)
# actuator_damping = 0.7

# What `nacgen montecarlo` samples (design/README.md, "Monte Carlo"); name your plant's
# physical parameters under [uncertainty.plant] once plant() declares them.
[uncertainty]
scenario = "nominal"
input_delay = {{ uniform = [{delay_low!r}, {delay_high!r}] }}     # s around the plant's {delay:g}
noise_y = {{ uniform = [0.0, 0.01] }}          # in y's model unit
'''


def _poles(values: list) -> str:
    return "[" + ", ".join(f"[{v[0]:.6g}, {v[1]:.6g}]" if isinstance(v, tuple) else f"{v:.6g}"
                           for v in values) + "]"


def _numbers(values: list[float]) -> str:
    return "[" + ", ".join(f"{v:.6g}" for v in values) + "]"


def _round(x: float) -> float:
    return float(f"{x:.3g}")


def structure(r: int, ts: float) -> dict:
    """The design file's poles, sizes and scales for relative degree r and sample time ts."""
    w = OMEGA_SAMPLES / ts
    rm = {1: [-w], 2: [(-0.8 * w, 0.6 * w)], 3: [-2 * w, (-0.8 * w, 0.6 * w)]}[r]
    return {
        "omega": w, "a": _numbers([0.0] * r), "rm_poles": _poles(rm),
        "feedback": _poles([-(2.0 + 0.5 * i) * w for i in range(r)]),
        "comp_observer": _poles([-(6.0 + i) * w for i in range(r - 1)]),
        "observer": _poles([-(8.0 + i) * w for i in range(2 * r - 1)]),
        "n1": r + 1, "n2": HIDDEN,
        "spacing": round(2 * ts, 12), "v_scale": f"{w ** r:.6g}",
        "magnitude": _round(w ** r / 2), "rate": _round(25 * w ** r),
        "delay": round(2 * ts, 12), "delay_low": round(ts, 12), "delay_high": round(3 * ts, 12),
    }


def _dc_gains(spec) -> tuple[float, float]:
    """``(xi/e, F0)`` of the design ``spec`` at rest (see :func:`adaptation`)."""
    from nacgen.design.linear import linear_design

    lin = linear_design(spec)
    comp, r = lin.compensator, spec.relative_degree
    eta = -np.linalg.solve(comp.a_c, comp.b_c).ravel() if comp.a_c.size else np.zeros(0)
    e_dc = np.concatenate([[1.0], np.zeros(r - 1), eta])
    xi_per_e = float(e_dc @ lin.p @ lin.bbar.ravel())
    f0 = float(np.ravel(comp.d_c)[0] + (np.ravel(comp.c_c) @ eta if eta.size else 0.0))
    return xi_per_e, f0


def adaptation(spec) -> dict:
    """Q and the adaptation gains of the module docstring, from the linear design of ``spec``
    (whose Q is the identity).

    With xi/e the training signal per unit of a constant error at rest (E at its steady
    state for that error) and F0 the compensator's DC gain (v_dc per unit e), Q is scaled
    so that xi/e = 1 (the training signal is the error's size), and the network adds
    ``gamma_w S / s`` (S = |sigma_bar|^2 = 1 + n2/4 at rest) to F0: its zero at
    ``gamma_w S / F0 = NN_ZERO w``.
    """
    r, w = spec.relative_degree, OMEGA_SAMPLES / spec.sample_time
    xi_per_e, f0 = _dc_gains(spec)
    q = _round(1.0 / abs(xi_per_e))
    s = 1.0 + spec.network.n2 / 4.0
    gamma_w = _round(NN_ZERO * w * abs(f0) / (s * q * abs(xi_per_e)))
    return {"q": _numbers([q] * (2 * r - 1)), "gamma_w": gamma_w,
            "gamma_v": _round(gamma_w / 3.0), "k": _round(LEAK * w / gamma_w),
            "w_bound": _round(4.0 * w ** r)}


def render(name: str, r: int, ts: float) -> tuple[str, str]:
    """The design file's and the plant module's text."""
    from nacgen.design.spec import DesignSpec, _build

    numbers = {"name": name, "r": r, "ts": ts, "omega_samples": OMEGA_SAMPLES,
               **structure(r, ts)}
    provisional = DESIGN_TEMPLATE.format(**numbers, q=_numbers([1.0] * (2 * r - 1)),
                                         gamma_v=1.0, gamma_w=1.0, k=1.0, w_bound=1.0)
    spec = _build(DesignSpec, tomllib.loads(provisional), "")
    spec = dataclasses.replace(spec, name=name)
    design = DESIGN_TEMPLATE.format(**numbers, **adaptation(spec))
    w = numbers["omega"]
    times = "(0.0, " + ", ".join(f"{t / w:.6g}" for t in (4.0, 16.0, 28.0)) + ")"
    estimate = {1: "b_hat", 2: "b_hat", 3: "b_hat"}[r]
    plant = (_HEAD.format(name=name, r=r, ts=ts) + _PLANTS[r].format(name=name,
                                                                       delay=numbers["delay"])
             + _SCENARIOS.format(times=times, duration=f"{40.0 / w:.6g}", estimate=estimate))
    return design, plant


def write_starter(name: str, folder: str | Path = "design", relative_degree: int = 1,
                  sample_time: float = 0.01) -> tuple[Path, Path]:
    """Write ``<folder>/<name>.toml`` and ``<folder>/<name>_plant.py``; refuse to overwrite.

    Raises
    ------
    GenerationError
        ``name`` is not an identifier, r is not one of :data:`DEGREES`, the sample time
        is out of range, a file exists, or the folder is not writable.
    """
    from nacgen.design.spec import LIMITS

    if not (c_identifier(name) and name.isidentifier()):
        raise GenerationError(f"design name must be an ASCII identifier and no C keyword (it "
                              f"prefixes C symbols and names a Python module), got {name!r}")
    if relative_degree not in DEGREES:
        raise GenerationError(f"--relative-degree must be one of {DEGREES}, got "
                              f"{relative_degree}")
    if not LIMITS["sample_time_min"] <= sample_time <= LIMITS["sample_time_max"]:
        raise GenerationError(f"--sample-time must be {LIMITS['sample_time_min']:g}.."
                              f"{LIMITS['sample_time_max']:g} s, got {sample_time:g}")
    folder = Path(folder)
    design, plant = render(name, relative_degree, sample_time)
    files = {folder / f"{name}.toml": design, folder / f"{name}_plant.py": plant}
    # a file identical to the starter's is what an interrupted earlier run wrote: no conflict
    existing = [str(p) for p, text in files.items()
                if p.exists() and not (p.is_file() and p.read_bytes() == text.encode())]
    if existing:
        raise GenerationError(f"{existing[0]} exists: choose another name or remove it")
    written = []
    try:
        for path, text in files.items():
            written.append(write_file(path, text))
    except GenerationError:
        for path in written:
            path.unlink()
        raise
    toml_path, plant_path = files
    return toml_path, plant_path
