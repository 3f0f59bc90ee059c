"""The linear design (17)-(20), (27), (30) and its refusals."""

import numpy as np
import pytest

from nacgen import pipeline
from nacgen.design.linear import lyapunov_residual
from nacgen.design.spec import load_design
from nacgen.errors import DesignCheckError, DesignFileError
from tests.helpers import write_design


def _sorted(z):
    return np.array(sorted(np.asarray(z, dtype=complex), key=lambda v: (v.real, v.imag)))


def test_abar_has_the_placed_poles(r50):
    spec = r50.spec
    want = list(spec.compensator.feedback_poles) + list(spec.compensator.observer_poles)
    np.testing.assert_allclose(_sorted(np.linalg.eigvals(r50.linear.abar)), _sorted(want),
                               atol=1e-6)


def test_observer_has_the_placed_poles(r50):
    lin = r50.linear
    np.testing.assert_allclose(_sorted(np.linalg.eigvals(lin.abar - lin.k @ lin.cbar)),
                               _sorted(r50.spec.observer.poles), atol=1e-5)


def test_lyapunov_convention(r50):
    lin = r50.linear
    # Abar^T P + P Abar = -Q (not Abar P + P Abar^T = -Q)
    np.testing.assert_allclose(lin.abar.T @ lin.p + lin.p @ lin.abar, -lin.q, atol=1e-6)
    assert np.linalg.norm(lin.abar @ lin.p + lin.p @ lin.abar.T + lin.q) > 1.0
    assert np.all(np.linalg.eigvalsh(lin.p) > 0)
    assert lyapunov_residual(lin.abar, lin.p, lin.q) < 1e-12


def test_abar_structure_matches_18(r50):
    lin, r = r50.linear, r50.spec.relative_degree
    comp = lin.compensator
    b0 = lin.b0
    top_left = np.eye(r, k=1)
    top_left[-1] -= b0 * comp.d_c[0, 0] * np.eye(r)[0] + lin.a
    np.testing.assert_allclose(lin.abar[:r, :r], top_left)
    np.testing.assert_allclose(lin.abar[r:, r:], comp.a_c)
    np.testing.assert_allclose(lin.abar[r - 1, r:], -b0 * comp.c_c[0])
    np.testing.assert_allclose(lin.bbar.ravel(), [0, 0, b0, 0, 0])


def test_compensator_stabilises_the_target_loop(r50):
    """Closing G_d (12) with the compensator transfer function gives the placed poles."""
    import control as ct
    comp = r50.linear.compensator
    c_s = ct.ss(comp.a_c, comp.b_c, comp.c_c, comp.d_c)
    loop = ct.feedback(r50.linear.g_d, c_s)  # e = -G_d v_dc: negative feedback
    want = list(r50.spec.compensator.feedback_poles) + list(r50.spec.compensator.observer_poles)
    np.testing.assert_allclose(_sorted(loop.poles()), _sorted(want), atol=1e-5)


def test_reference_model_unit_dc_gain(r50):
    rm = r50.linear.reference_model
    x_ss = np.linalg.solve(-rm.a, rm.b[:, 0])
    assert x_ss[0] == pytest.approx(1.0)
    assert np.allclose(x_ss[1:], 0)


@pytest.mark.parametrize("replace,error,match", [
    ({"feedback_poles": "[-6.0, 8.0, -10.0]"}, DesignCheckError, "not in the open left half"),
    ({"relative_degree": "2"}, DesignFileError,
     "target.a has 3 entries, but relative_degree = 2 needs 2"),
    ({"sample_time": "0.0"}, DesignFileError, "sample_time must be > 0"),
    ({"sample_time": "'fast'"}, DesignFileError, "expected a number"),
    ({"n1": "5"}, DesignCheckError, "below the plant order"),
    ({"sample_spacing": "0.025"}, DesignFileError, "multiple of sample_time"),
    ({"q_diag": "[1.0, -1.0, 1.0, 1.0, 1.0]"}, DesignFileError, "Q > 0"),
])
def test_bad_designs_are_refused(tmp_path, replace, error, match):
    path = write_design(tmp_path, replace)
    with pytest.raises(error, match=match):
        pipeline.prepare(path)


def test_wrong_relative_degree_of_plant(tmp_path):
    path = write_design(tmp_path, {
        "relative_degree": "2", "a": "[0.0, 25.0]", "poles": "[-5.0, -4.0]",
        "feedback_poles": "[-6.0, -8.0]", "observer_poles": "[-30.0]",
    })
    text = path.read_text().replace("poles = [-20.0, -22.0, -24.0, -26.0, -28.0]",
                                    "poles = [-20.0, -22.0, -24.0]")
    path.write_text(text.replace("q_diag = [1.0, 1.0, 1.0, 1.0, 1.0]", "q_diag = [1.0, 1.0, 1.0]"))
    with pytest.raises(DesignCheckError, match="relative degree 3.*relative_degree = 2"):
        pipeline.prepare(path)


def test_unknown_and_missing_keys(tmp_path):
    path = write_design(tmp_path, extra="\n[network_extra]\nx = 1\n")
    with pytest.raises(DesignFileError, match="unknown key.*network_extra"):
        load_design(path)
    lines = write_design(tmp_path).read_text().splitlines()
    path.write_text("\n".join(ln for ln in lines if not ln.startswith("k =")))
    with pytest.raises(DesignFileError, match=r"adaptation: missing key\(s\) k"):
        load_design(path)


def test_malformed_toml(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("name = \n")
    with pytest.raises(DesignFileError, match="not valid TOML"):
        load_design(path)


def test_a_0_1_design_file_still_works_with_a_warning(tmp_path, r50):
    """The 0.1 references of the R-50 design resolve to design/r50_pitch_plant.py."""
    from nacgen.errors import NacgenDeprecationWarning

    path = write_design(tmp_path, {"plant": '"nacgen.plant.r50:pitch_channel"',
                                   "model": '"nacgen.plant.r50:pitch_model"',
                                   "scenarios": '"nacgen.simulation.scenarios:r50_pitch"'})
    with pytest.warns(NacgenDeprecationWarning, match="nacgen.plant.r50:pitch_channel"):
        old = pipeline.prepare(path)
    np.testing.assert_array_equal(old.step.default_params, r50.step.default_params)
    assert str(old.step.function) == str(r50.step.function)
    assert set(old.scenarios) == set(r50.scenarios)
