"""``nacgen new NAME``: a starter design file and plant module for a user to fill in.

Adding a plant is a two-file job: ``design/NAME_plant.py`` (the true plant, the
designer's approximate model and the scenarios, as CasADi expressions) and
``design/NAME.toml`` (every design parameter). The starter works as written - a
first-order plant with an unmodelled quadratic damping - so that ``nacgen generate``,
``check``, ``simulate`` and ``validate`` run on it before any edit.
"""

from __future__ import annotations

from pathlib import Path

from nacgen.design.spec import c_identifier
from nacgen.errors import GenerationError
from nacgen.fileio import write_file

PLANT_TEMPLATE = '''"""Plant module of the {name} design (written by `nacgen new`; edit it).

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
hedge) is derived from {name}.toml.
"""

import casadi as ca

from nacgen.plant.model import ApproximateModel, Plant, Signal
from nacgen.simulation.scenarios import Scale, Scenario, StepCommand

# TODO: your plant's constants.
DAMPING = -1.5       # 1/s
QUADRATIC = 0.5      # unmodelled quadratic damping
GAIN = 2.0           # control power
INPUT_DELAY = 0.02   # s, a multiple of sample_time / plant_substeps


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


def scenarios() -> list[Scenario]:
    """TODO: your scenarios; commands are in the output's unit shown (Signal above)."""
    steps = StepCommand((0.0, 1.0, 4.0, 7.0), (0.0, 0.5, -0.5, 0.0))
    return [
        Scenario("nominal", "+-0.5 steps at 1, 4, 7 s", 10.0, steps),
        Scenario("uncertain-b0.5", "b_hat = 0.5 b", 10.0, steps, params={{"b_hat": Scale(0.5)}}),
        Scenario("limits-hedged", "|u| <= 0.3", 10.0, steps, actuator=(0.3, 5.0)),
        Scenario("limits-unhedged", "|u| <= 0.3, no hedging", 10.0, steps, hedging=False,
                 actuator=(0.3, 5.0), expect_healthy=False),
    ]
'''

DESIGN_TEMPLATE = '''# {name}: written by `nacgen new`; edit with {name}_plant.py.
# Every key is required; unknown keys are errors. Poles: a number, or [re, im] for re +- j im.

name = "{name}"
plant = "{name}_plant.py:plant"
model = "{name}_plant.py:model"
scenarios = "{name}_plant.py:scenarios"
relative_degree = 1                        # TODO: r of y w.r.t. u (checked against the plant)
sample_time = 0.01
plant_substeps = 2

[target]            # G_d = b0 / (s^r + a_(r-1) s^(r-1) + ... + a_0), (12)
b0 = 1.0
a = [0.0]                                  # a_0 ... a_(r-1): r entries

[reference_model]   # (30): r poles, unit DC gain
poles = [-4.0]

[compensator]       # (17): r state-feedback poles, r - 1 reduced-observer poles
feedback_poles = [-8.0]
observer_poles = []

[observer]          # (19): 2r - 1 poles of Abar - K Cbar
poles = [-25.0]

[lyapunov]          # Q of (27): 2r - 1 positive entries
q_diag = [100.0]

[network]           # (21), (25), (28)
n1 = 2                                     # >= plant order n
n2 = 6
activation_potential = 1.0
sample_spacing = 0.02                      # d, a multiple of sample_time
y_scale = 1.0
v_scale = 10.0
init_scale = 0.1
seed = 1

[adaptation]        # (27) and the weight norm bounds
gamma_v = 1.0
gamma_w = 3.0
k = 0.001
v_norm_bound = 10.0
w_norm_bound = 20.0

[actuator]
magnitude_limit = 2.0
rate_limit = 100.0

[inversion]         # Newton iterations when the model is not affine in u
newton_iterations = 8
tolerance = 1e-9

# What `nacgen montecarlo` samples (design/README.md, "Monte Carlo"); name your plant's
# physical parameters under [uncertainty.plant] once plant() declares them.
[uncertainty]
scenario = "nominal"
input_delay = {{ uniform = [0.01, 0.03] }}     # s around the plant's 0.02
noise_y = {{ uniform = [0.0, 0.01] }}          # in y's model unit
'''


def write_starter(name: str, folder: str | Path = "design") -> tuple[Path, Path]:
    """Write ``<folder>/<name>.toml`` and ``<folder>/<name>_plant.py``; refuse to overwrite.

    Raises
    ------
    GenerationError
        ``name`` is not an identifier, a file exists, or the folder is not writable.
    """
    if not (c_identifier(name) and name.isidentifier()):
        raise GenerationError(f"design name must be an ASCII identifier and no C keyword (it "
                              f"prefixes C symbols and names a Python module), got {name!r}")
    folder = Path(folder)
    files = {folder / f"{name}.toml": DESIGN_TEMPLATE.format(name=name),
             folder / f"{name}_plant.py": PLANT_TEMPLATE.format(name=name)}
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
