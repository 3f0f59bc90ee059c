"""Plant facts of READING-NOTES.md for the R-50 pitch channel (9)-(10)."""

import casadi as ca
import numpy as np
import pytest

from nacgen.errors import DesignCheckError
from nacgen.plant import r50, relative_degree
from nacgen.plant.model import Plant


@pytest.fixture(scope="module")
def lin():
    return r50.pitch_channel().linearization()


def test_relative_degree_is_three():
    assert relative_degree(r50.pitch_channel()) == 3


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
