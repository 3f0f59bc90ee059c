"""python-control in and out: the design's linear parts as StateSpace systems, and a plant
given as a control.StateSpace (Plant.from_state_space) behaving as the CasADi plant."""

from __future__ import annotations

import dataclasses

import casadi as ca
import control as ct
import numpy as np
import pytest

from nacgen import pipeline
from nacgen.design import lti
from nacgen.design.linear import linear_design
from nacgen.design.spec import load_design
from nacgen.errors import DesignCheckError
from nacgen.plant.model import Plant, Signal, relative_degree
from tests.helpers import R50, ROOT, write_design

PARTS = (lti.reference_model, lti.compensator, lti.observer, lti.target)
R50_LTI = ROOT / "tests" / "designs" / "r50_lti_plant.py"


@pytest.mark.parametrize("part", PARTS, ids=lambda f: f.__name__)
def test_discrete_parts_are_the_zoh_of_the_continuous_ones(design, part):
    lin = design.linear
    cont, disc = part(lin), part(lin, discrete=True)
    assert cont.dt == 0 and disc.dt == lin.sample_time
    ref = ct.c2d(cont, lin.sample_time, method="zoh")
    for got, want in ((disc.A, ref.A), (disc.B, ref.B), (disc.C, ref.C), (disc.D, ref.D)):
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)


def test_the_parts_are_the_designs(r50):
    lin = r50.linear
    rm = lti.reference_model(lin)
    assert rm.input_labels == ["y_c", "v_h"] and rm.output_labels[0] == "y_rm"
    assert ct.dcgain(rm)[0, 0] == pytest.approx(1.0)                 # y_rm follows y_c
    np.testing.assert_allclose(lti.reference_model(lin, True).A, lin.reference_model.discrete.phi)
    np.testing.assert_allclose(lti.observer(lin, True).B, lin.observer.gamma)
    np.testing.assert_allclose(np.linalg.eigvals(lti.observer(lin).A).real.max(), -20.0,
                               rtol=1e-6)                          # [observer] poles
    s = 1j * np.array([0.1, 1.0, 10.0, 100.0])
    np.testing.assert_allclose(lti.target(lin)(s), lin.g_d(s), rtol=1e-12)   # G_d (32)
    comp = lti.compensator(lin)
    assert comp.nstates == 2 and comp.input_labels == ["e"]


def test_parts_with_the_compensators_extensions():
    """Integral action and a measurement filter add compensator states (r - 1 + 2)."""
    spec = load_design(R50)
    spec = dataclasses.replace(
        spec, compensator=dataclasses.replace(spec.compensator, integral=True,
                                              filter_time_constant=0.02,
                                              feedback_poles=(-6.0, -8.0, -10.0, -3.0)),
        observer=dataclasses.replace(spec.observer, poles=tuple(-20.0 - 2 * i for i in range(7))),
        lyapunov=dataclasses.replace(spec.lyapunov, q_diag=(1.0,) * 7))
    lin = linear_design(spec)
    comp, obs = lti.compensator(lin, discrete=True), lti.observer(lin)
    assert comp.nstates == 4 and obs.input_labels == ["e", "eta0", "eta1", "eta2", "eta3"]
    np.testing.assert_allclose(comp.A, ct.c2d(lti.compensator(lin), lin.sample_time).A,
                               rtol=1e-10, atol=1e-12)


def test_roll_rates_compensator_is_a_static_gain(prepared_designs):
    comp = lti.compensator(prepared_designs["roll_rate"].linear, discrete=True)
    assert comp.nstates == 0 and comp.D[0, 0] == prepared_designs["roll_rate"].linear \
        .compensator.d_c[0, 0]


def test_from_state_space_refuses_what_nacgen_cannot_simulate():
    good = ct.ss([[0.0, 1.0], [-1.0, -1.0]], [[0.0], [1.0]], np.eye(2), 0)
    with pytest.raises(DesignCheckError, match="discrete"):
        Plant.from_state_space("p", ct.c2d(good, 0.01), 0.0)
    with pytest.raises(DesignCheckError, match="2 inputs"):
        Plant.from_state_space("p", ct.ss(good.A, np.eye(2), np.eye(2), 0), 0.0)
    with pytest.raises(DesignCheckError, match="D is not zero"):
        Plant.from_state_space("p", ct.ss(good.A, good.B, good.C, [[1.0], [0.0]]), 0.0)
    plant = Plant.from_state_space("p", good, 0.02, output=Signal("y"))
    assert (plant.n, plant.n_ybar, plant.input_delay, relative_degree(plant)) == (2, 1, 0.02, 2)


@pytest.fixture(scope="module")
def r50_from_state_space(tmp_path_factory):
    """The R-50 design with its plant given as a control.StateSpace."""
    path = write_design(tmp_path_factory.mktemp("ss"),
                        replace={"plant": f'"{R50_LTI.as_posix()}:plant"'})
    return pipeline.prepare(path)


def test_state_space_plant_is_the_casadi_plant(r50, r50_from_state_space):
    ss, cas = r50_from_state_space.plant, r50.plant
    assert (ss.n, ss.n_ybar, ss.input_delay, relative_degree(ss)) == (6, 1, 0.03, 3)
    f_ss, f_cas = ss.dynamics_function(), cas.dynamics_function()
    g_ss, g_cas = ss.output_function(), cas.output_function()
    rng = np.random.default_rng(5)
    for _ in range(20):
        x, u = rng.standard_normal(6), rng.standard_normal()
        np.testing.assert_allclose(np.array(f_ss(x, u, ca.DM())),
                                   np.array(f_cas(x, u, cas.nominal_parameters)), rtol=1e-14,
                                   atol=1e-14)
        for a, b in zip(g_ss(x, ca.DM()), g_cas(x, cas.nominal_parameters), strict=True):
            np.testing.assert_array_equal(np.array(a), np.array(b))


def test_state_space_plant_gives_the_same_step_and_closed_loop(r50, r50_from_state_space):
    ss = r50_from_state_space
    rng = np.random.default_rng(2)
    for _ in range(10):
        args = (r50.step.initial_state() + 0.01 * rng.standard_normal(r50.step.initial_state()
                                                                      .size),
                rng.standard_normal(), rng.standard_normal(1), rng.standard_normal(),
                r50.step.default_params)
        for a, b in zip(ss.step.function(*args), r50.step.function(*args), strict=True):
            np.testing.assert_array_equal(np.array(a), np.array(b))
    scenario = r50.scenario("nominal", duration=6.0)
    h_ss, m_ss = pipeline.simulate(ss, scenario, pipeline.backend(ss, "symbolic"))
    h_cas, m_cas = pipeline.simulate(r50, scenario, pipeline.backend(r50, "symbolic"))
    np.testing.assert_allclose(h_ss.y, h_cas.y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(h_ss.delta_c, h_cas.delta_c, rtol=0, atol=1e-12)
    assert m_ss["rms_error"] == pytest.approx(m_cas["rms_error"], rel=1e-10)
    assert np.max(np.abs(h_cas.y)) > 0.1
