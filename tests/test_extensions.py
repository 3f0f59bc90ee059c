"""The controller's extensions (docs/extensions.md): integral action and a measurement filter
in the compensator (17), the smooth projection of the weights (27), the magnitude-only hedge
(35); each switchable in the design file, the paper's behaviour the default."""

from __future__ import annotations

import dataclasses
import re

import casadi as ca
import numpy as np
import pytest

from nacgen import pipeline
from nacgen.controller import network
from nacgen.controller.step import DIAGNOSTICS
from nacgen.design import linear
from nacgen.design.spec import EXTENSION_DEFAULTS, load_design, structural_dict
from nacgen.errors import DesignFileError
from tests.helpers import (
    DESIGNS,
    R50,
    assert_matches_symbolic,
    design_path,
    fresh_compiled,
    variant,
)


@pytest.fixture(scope="module", params=sorted(DESIGNS))
def extended(request):
    """Each committed design with every extension on (helpers.with_extensions)."""
    return variant(f"{request.param}-extensions")


#: The design-file keys of the extensions (docs/extensions.md), the tolerance of the smooth
#: projection with them.
EXTENSION_KEYS = (*(key for _, key in EXTENSION_DEFAULTS), "projection_tolerance")


def test_defaults_are_the_paper_and_leave_the_record_unchanged(design, tmp_path):
    """A design file that names no extension gets the paper's controller, and a record (and
    so generated code) with no trace of the options."""
    source = design_path(design.spec.name)
    lines = [line for line in source.read_text().splitlines()
             if line.split("=")[0].strip() not in EXTENSION_KEYS]
    path = tmp_path / source.name
    text = re.sub(r'^(plant|model|scenarios) = "', rf'\1 = "{source.parent.as_posix()}/',
                  "\n".join(lines), flags=re.M)
    path.write_text(text + "\n")
    spec = load_design(path)
    assert (spec.compensator.integral, spec.compensator.filter_time_constant,
            spec.adaptation.projection, spec.actuator.hedge) == (False, 0.0, "norm", "full")
    record = structural_dict(spec)
    assert "integral" not in record["compensator"] and "hedge" not in record["actuator"]
    assert "adaptation" not in record  # gains are runtime, the projection at its default


def test_extended_record_names_the_options(extended):
    record = structural_dict(extended.spec)
    assert record["compensator"]["integral"] is True
    assert record["compensator"]["filter_time_constant"] == 0.02
    assert {k: record["adaptation"][k] for k in ("projection", "projection_tolerance")} == \
        {"projection": "smooth", "projection_tolerance": 0.2}
    assert record["actuator"]["hedge"] == "magnitude"


def test_extended_state_has_the_extra_compensator_states(extended):
    r = extended.spec.relative_degree
    sizes = dict(extended.step.state_layout.entries)
    assert sizes["eta"] == r + 1 and sizes["E_hat"] == 2 * r + 1


def test_extended_c_matches_symbolic(extended):
    backend = fresh_compiled(f"{extended.spec.name}-extensions")
    statuses = assert_matches_symbolic(extended.step, backend, n=100)
    assert any(s & 4 for s in statuses)  # limited steps ran: the magnitude hedge's branch


def _spec(**compensator):
    spec = load_design(R50)
    return dataclasses.replace(spec, compensator=dataclasses.replace(spec.compensator,
                                                                     **compensator))


def test_integral_places_r_plus_1_feedback_poles_and_the_observer_poles():
    feedback = (-4.0, -6.0, -8.0, -10.0)
    spec = _spec(integral=True, feedback_poles=feedback)
    a_g = np.asarray(spec.target.a)
    comp = linear.compensator(spec, a_g)
    abar, _ = linear.error_dynamics(3, spec.target.b0, a_g, comp)
    expected = sorted([*feedback, *(p.real for p in spec.compensator.observer_poles)])
    assert np.allclose(sorted(np.linalg.eigvals(abar).real), expected, atol=1e-6)
    assert np.allclose(np.linalg.eigvals(abar).imag, 0, atol=1e-6)
    # an integrator: the compensator's gain grows without bound towards DC
    assert abs(np.linalg.det(comp.a_c)) < 1e-9


def test_filter_is_the_plain_compensator_after_a_first_order_lag():
    plain = linear.compensator(load_design(R50), np.array([0.0, 0.0, 25.0]))
    filtered = linear.compensator(_spec(filter_time_constant=0.05), np.array([0.0, 0.0, 25.0]))
    assert filtered.d_c[0, 0] == 0.0  # no direct feedthrough of the measured error
    def tf(c, s):
        n = c.a_c.shape[0]
        return (c.c_c @ np.linalg.solve(s * np.eye(n) - c.a_c, c.b_c) + c.d_c)[0, 0]

    for s in (0.1j, 3.0j, 60.0j):
        assert np.isclose(tf(filtered, s), tf(plain, s) / (0.05 * s + 1), rtol=1e-9)


def _projection(epsilon=0.2):
    theta, rate, bound = ca.SX.sym("theta", 3), ca.SX.sym("rate", 3), ca.SX.sym("bound")
    return ca.Function("proj", [theta, rate, bound],
                       [network.smooth_projection(theta, rate, bound, epsilon)])


def test_projection_is_the_law_inside_and_tangent_on_the_bound():
    proj = _projection()
    rate = np.array([1.0, -2.0, 0.5])
    inside = np.array([0.1, 0.2, 0.0])
    assert np.array_equal(np.array(proj(inside, rate, 1.0)).ravel(), rate)
    on_bound = np.array([0.6, 0.8, 0.0])  # ||theta|| = 1 = bound: f = 1
    outward = np.array([0.6, 0.8, 0.3])
    projected = np.array(proj(on_bound, outward, 1.0)).ravel()
    assert abs(projected @ on_bound) < 1e-12  # tangent: the norm stops growing
    assert np.allclose(projected, outward - on_bound * (outward @ on_bound))
    inward = -outward
    assert np.array_equal(np.array(proj(on_bound, inward, 1.0)).ravel(), inward)


def test_projection_is_continuous_across_its_inner_sphere():
    proj = _projection(0.2)
    rate = np.array([1.0, 1.0, 0.0])
    direction = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    inner = 1.0 / np.sqrt(1.2)
    below = np.array(proj(direction * (inner - 1e-9), rate, 1.0)).ravel()
    above = np.array(proj(direction * (inner + 1e-9), rate, 1.0)).ravel()
    assert np.allclose(below, above, atol=1e-7) and np.array_equal(below, rate)


def test_projection_keeps_the_discrete_weights_bounded():
    """Euler steps of a law that pushes outward: the norm settles at the bound, not beyond."""
    proj = _projection(0.2)
    theta = np.array([0.5, 0.0, 0.0])
    for _ in range(2000):
        theta = theta + 0.01 * np.array(proj(theta, np.array([1.0, 0.5, 0.0]), 1.0)).ravel()
    assert 1.0 / np.sqrt(1.2) < np.linalg.norm(theta) <= 1.0 + 1e-3


def test_magnitude_hedge_ignores_rate_limiting(r50):
    def with_hedge(hedge: str):
        spec = dataclasses.replace(r50.spec, actuator=dataclasses.replace(r50.spec.actuator,
                                                                          hedge=hedge))
        return pipeline.prepare_spec(spec, R50.resolve()).step

    full, mag = with_hedge("full"), with_hedge("magnitude")
    h = full.state_layout.slices()
    state = full.initial_state(0.0)
    # a large command error: delta_c jumps beyond the rate limit but not the magnitude one
    state[h["x_rm"]] = [0.02, 0.0, 0.0]
    out_full = [np.array(o).ravel() for o in full.function(state, 0.0, 0.0, 0.0,
                                                           full.default_params)]
    out_mag = [np.array(o).ravel() for o in mag.function(state, 0.0, 0.0, 0.0,
                                                         mag.default_params)]
    v_h, unclipped = DIAGNOSTICS.index("v_h"), DIAGNOSTICS.index("delta_c_unclipped")
    assert out_full[2][unclipped] == out_mag[2][unclipped]
    assert abs(out_full[2][unclipped]) < 0.35
    assert abs(out_full[2][unclipped]) > 3.0 * 0.01  # the rate limit clips it
    assert out_full[1][0] == out_mag[1][0] == np.copysign(3.0 * 0.01, out_full[2][unclipped])
    assert out_full[2][v_h] != 0.0 and out_mag[2][v_h] == 0.0


@pytest.mark.parametrize("key, value, match", [
    ("projection", '"box"', "adaptation.projection must be one of 'norm', 'smooth'"),
    ("projection_tolerance", "1.5", "projection_tolerance must be in"),
    ("hedge", '"rate"', "actuator.hedge must be one of 'full', 'magnitude'"),
    ("filter_time_constant", "0.001", "filter_time_constant must be 0"),
    ("integral", "1", "expected true or false"),
])
def test_bad_extension_values_are_one_line_errors(tmp_path, key, value, match):
    section = {"projection": "adaptation", "projection_tolerance": "adaptation",
               "hedge": "actuator"}.get(key, "compensator")
    lines = [line for line in R50.read_text().splitlines()
             if line.split("=")[0].strip() != key]  # the design's own value, if any
    text = "\n".join(lines).replace(f"[{section}]", f"[{section}]\n{key} = {value}", 1)
    path = tmp_path / "d.toml"
    path.write_text(text)
    with pytest.raises(DesignFileError, match=match):
        load_design(path)


def test_integral_needs_one_more_feedback_pole(tmp_path):
    text = R50.read_text().replace("[compensator]", "[compensator]\nintegral = true", 1)
    path = tmp_path / "d.toml"
    path.write_text(text)
    with pytest.raises(DesignFileError, match=r"feedback_poles: need 4 poles \(r \+ 1 with "
                       "integral action\\)"):
        load_design(path)
