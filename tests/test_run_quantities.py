"""The runtime parameters: one declaration, every list derived.

Each test walks the declaration (``nacgen.design.runtime_parameters``), so a parameter
added there is tested here without a new test.
"""

import dataclasses

import pytest

from nacgen.controller import checks
from nacgen.design import runtime_parameters as rp
from nacgen.design.spec import structural_dict
from nacgen.errors import DesignCheckError


@pytest.mark.parametrize("param", [p for p in rp.RUNTIME_PARAMETERS if p.design_key],
                         ids=lambda p: p.name)
def test_a_refused_default_names_its_design_key(r50, param):
    bad = -1.0 if param.rule != "flag" else 2.0
    params = r50.step.default_params.copy()
    params[r50.step.param_layout.slices()[param.name]] = bad
    with pytest.raises(DesignCheckError, match=rf"^{param.design_key} = -1 is"):
        checks.check_defaults(dataclasses.replace(r50.step, default_params=params))


@pytest.mark.parametrize("param", rp.RUNTIME_PARAMETERS, ids=lambda p: p.name)
def test_a_default_comes_from_its_key_and_leaves_the_code_alone(r50, param):
    assert r50.step.params()[r50.step.param_layout.slices()[param.name]][0] == \
        param.default(r50.spec)
    if param.design_key is None:
        assert param.default(r50.spec) == 1.0
        return
    section, key = param.design_key.split(".")
    changed = dataclasses.replace(r50.spec, **{section: dataclasses.replace(
        getattr(r50.spec, section), **{key: 2 * getattr(getattr(r50.spec, section), key)})})
    assert param.default(changed) == 2 * param.default(r50.spec)
    assert structural_dict(changed) == structural_dict(r50.spec)
