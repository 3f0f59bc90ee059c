"""Plant facts of docs/reading-notes.md for the R-50 pitch channel (9)-(10)."""

import math

import casadi as ca
import numpy as np
import pytest

from nacgen.compat import deprecated_metric_aliases
from nacgen.errors import DesignCheckError, NacgenDeprecationWarning
from nacgen.plant import Signal, relative_degree
from nacgen.plant.model import LEGACY_OUTPUT, ApproximateModel, Plant
from tests.helpers import design_module

r50 = design_module("r50_pitch")


@pytest.fixture(scope="module")
def lin():
    return r50.plant().linearization()


def test_relative_degree_is_three():
    assert relative_degree(r50.plant()) == 3


def test_markov_parameters(lin):
    a, b, c = lin
    assert (c @ b).item() == 0.0
    assert (c @ a @ b).item() == 0.0
    assert (c @ a @ a @ b).item() == pytest.approx(r50.DERIVATIVES["Md"] / r50.TAU)
    assert (c @ a @ a @ b).item() == pytest.approx(-965.66, abs=0.01)


def test_rows_in_state_order(lin):
    a, _, _ = lin
    assert a[2].tolist() == [0, 1, 0, 0, 0, 0]  # thetadot = q
    assert a[3, 1] == -1.0  # betadot has -q
    assert a[4, 2] == -0.2358  # Z_theta
    assert a[5, 5] == pytest.approx(-1 / r50.TAU)


def test_open_loop_stable_with_small_rhp_zero(lin):
    a, b, c = lin
    assert np.max(np.linalg.eigvals(a).real) < 0
    # zeros of c (sI - A)^-1 b: finite eigenvalues of the Rosenbrock pencil
    import control as ct
    zeros = ct.ss(a, b, c, 0).zeros()
    rhp = [z.real for z in zeros if z.real > 0]
    assert len(rhp) == 1 and rhp[0] == pytest.approx(0.014, abs=0.001)


def test_no_input_dependence_is_refused():
    x = ca.SX.sym("x", 2)
    u = ca.SX.sym("u")
    plant = Plant("bad", x, u, ca.vertcat(x[1], -x[0]), x[0], x[1], ("a", "b"), 0.0)
    with pytest.raises(DesignCheckError, match="does not depend on the input"):
        relative_degree(plant)


def test_signals_convert_between_model_and_shown_units():
    deg = Signal.degrees("theta")
    assert deg.shown(np.pi) == pytest.approx(180.0, rel=1e-15)
    assert deg.model(90.0) == pytest.approx(np.pi / 2, rel=1e-15)
    assert deg.label == "theta, deg" and Signal("x").label == "x"
    with pytest.raises(DesignCheckError, match="scale must be finite and > 0"):
        Signal("x", "m", 0.0)


def test_deprecated_deg_keys_only_for_an_output_shown_in_degrees():
    values = {"rms_error": 0.5, "max_error": 1.0, "rms_command_error": 2.0}
    for signal in (Signal.degrees("theta"), Signal.degrees("p", per_second=True),
                   LEGACY_OUTPUT):
        assert signal.in_degrees
        aliases = deprecated_metric_aliases(values, signal)
        assert aliases == {"rms_error_deg": math.degrees(0.5), "max_error_deg":
                           math.degrees(1.0), "rms_command_error_deg": math.degrees(2.0)}
    for signal in (Signal("y"), Signal("phi", "rad"), Signal("h", "m"), Signal("a", "deg"),
                   Signal("a", "deg/s", 2.0)):
        assert not signal.in_degrees and deprecated_metric_aliases(values, signal) == {}


def test_a_plant_without_signals_keeps_the_0_1_convention_with_a_warning():
    x, u = ca.SX.sym("x", 1), ca.SX.sym("u")
    plant = Plant("old", x, u, -x + u, x[0], ca.SX(0, 1), ("x",), 0.0)
    with pytest.warns(NacgenDeprecationWarning, match="declares no output signal"):
        assert plant.output_signal is LEGACY_OUTPUT


def test_model_accepts_the_0_1_keywords_with_a_warning():
    y, u, p = ca.SX.sym("y"), ca.SX.sym("u"), ca.SX.sym("p")
    with pytest.warns(NacgenDeprecationWarning, match="theta"):
        old = ApproximateModel(y, ca.SX(0, 1), u, theta=p, theta_names=("p",),
                               theta_nominal=(1.0,), derivatives=p * u)
    assert old.parameter_names == ("p",) and old.parameters is p
    with pytest.raises(TypeError, match="both 'theta' and 'parameters'"):
        ApproximateModel(y, ca.SX(0, 1), u, p, ("p",), (1.0,), p * u, theta=p)
