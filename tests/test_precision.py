"""Generated C in single precision: the rewrite, the design option, the float build against the
symbolic (double) step, the float closed loop against the double one."""

import json
import re

import casadi as ca
import numpy as np
import pytest

from nacgen import codegen, pipeline
from nacgen.codegen import precision
from nacgen.codegen.precision import (
    FloatConversionError,
    double_residue,
    to_single_precision,
)
from nacgen.design.spec import load_design
from nacgen.errors import BuildError, DesignCheckError, DesignFileError
from nacgen.native.loader import CompiledFunction
from nacgen.native.toolchain import HARDENED_FLAGS, compile_c, run_checked
from nacgen.validation import FLOAT_COLUMN, validate
from nacgen.verify import hardening
from tests.helpers import (
    ROOT,
    assert_one_line_error,
    float_capable,
    random_inputs,
    run_cli,
    write_design,
)

EPS_FLOAT = float(np.finfo(np.float32).eps)
#: Float step against the symbolic (double) step, per output: every entry i within
#: K * eps_float * (sum_j |d out_i / d in_j| |in_j| + |out_i|). The first term is the
#: first-order effect of rounding the inputs to float (the step's conditioning at that
#: input, from CasADi's exact Jacobian), the second the rounding of the result; K covers
#: the rounding of the ~3000 operations in between (measured on R-50: at most 0.88).
FLOAT_K = {"state_next": 4.0, "delta_c": 4.0, "diag": 4.0}
#: Float closed loop against the double one (R-50 nominal, output unit: deg; delta_c: rad).
RMS_ERROR_BOUND = 0.01
DELTA_C_BOUND = 1e-4
CONFIG = "[codegen]\nprecision = \"float\"\n"


# ---------------------------------------------------------------------------- the rewrite


def test_literals_become_the_nearest_float():
    out = to_single_precision("a=1.; b=9.9999490744099995e-01; c=.5; d=1e-09; e=2; f=0.1;")
    assert out == "a=1.f; b=0.99999493f; c=.5f; d=1e-09f; e=2; f=0.1f;"
    assert np.float32("0.99999493") == np.float32(9.9999490744099995e-01)


def test_math_calls_are_renamed_but_no_other_identifier():
    src = "y=exp(x); z=sqrt (x); w=casadi_fabs(x); v=fabs(x); u=my_exp(x); t=exp;"
    assert to_single_precision(src) == ("y=expf(x); z=sqrtf (x); w=casadi_fabs(x); "
                                        "v=fabsf(x); u=my_exp(x); t=exp;")


def test_comments_strings_and_identifiers_are_untouched():
    src = '/* 1.5 exp(x) */ s="exp(1.5)"; c=\'1\'; a001=a1e5; // 2.5 sqrt(x)\n#if X < 199901L\n'
    assert to_single_precision(src) == src


@pytest.mark.parametrize("src, match", [
    ("a=1.0000000000000001e+300;", "overflows"), ("a=1e-50;", "underflows"),
    ("double x;", "the type 'double'"), ("a=0x1.8p+1;", "hex floating"),
    ("a=1.5L;", "long double")])
def test_what_float_cannot_hold_is_refused(src, match):
    with pytest.raises(FloatConversionError, match=match):
        to_single_precision(src)


def test_residue_scan_finds_each_kind_and_accepts_casts():
    kinds = {r.kind for r in double_residue("a=1.5; b=exp(a); double c; d=2.f;")}
    assert kinds == {"literal", "call", "keyword"}
    assert double_residue("a=1.5f; b=expf(a); /* 1.5 exp( double */") == []
    assert double_residue('printf("%g", (double) x);', casts=True) == []
    assert [r.kind for r in double_residue('printf("%g", (double) x);')] == ["keyword"]


# ---------------------------------------------------------------------------- the option


def test_design_file_precision_and_its_default(tmp_path):
    assert load_design(write_design(tmp_path)).codegen.precision == "double"
    assert load_design(write_design(tmp_path, extra=CONFIG)).codegen.precision == "float"
    with pytest.raises(DesignFileError, match="codegen.precision must be one of 'double', "
                                              "'float', got 'half'"):
        load_design(write_design(tmp_path, extra=CONFIG.replace("float", "half")))
    with pytest.raises(DesignFileError, match="codegen: unknown key.* precison"):
        load_design(write_design(tmp_path, extra=CONFIG.replace("precision", "precison")))


def test_a_newton_tolerance_float_cannot_reach_is_refused(prepared_designs, tmp_path):
    pendulum = prepared_designs["pendulum"]
    with pytest.raises(DesignCheckError, match="inversion.tolerance = 1e-09 is below what a "
                                               "float Newton residual reaches"):
        pipeline.generation_inputs(pendulum, "float")
    result = run_cli("generate", pendulum.source, "--precision", "float", "--out", tmp_path)
    assert_one_line_error(result, "raise it for a float generation")
    for name in ("r50_pitch", "roll_rate"):  # exact inversion: no tolerance involved
        pipeline.generation_inputs(prepared_designs[name], "float")


def test_float_generation_is_single_precision_everywhere(design):
    design = float_capable(design)
    files = codegen.render(pipeline.generation_inputs(design, "float"))
    for name, content in files.items():
        if name.endswith((".c", ".h")):
            text = content.decode()
            assert double_residue(text, casts=name.endswith("_main.c")) == [], name
    step_header = files[f"{design.spec.name}_step.h"].decode()
    assert "#define casadi_real float" in step_header
    assert json.loads(files["design_record.json"])["precision"] == "float"
    double = codegen.render(design.generation_inputs)
    assert "precision" not in json.loads(double["design_record.json"])
    assert files[f"{design.spec.name}_step.casadi"] == double[f"{design.spec.name}_step.casadi"]


# ---------------------------------------------------------------------------- float builds


@pytest.mark.slow
def test_float_generation_builds_strictly_and_its_main_runs(r50, fresh, tmp_path):
    """Every float file under -Wdouble-promotion -Wshadow -Werror (gcc, clang if installed);
    the stand-alone run ends where the double one does."""
    folder = pipeline.generate(r50, tmp_path / r50.spec.name, precision="float")
    builds = hardening.build_strict_all(hardening.design_sources(folder))
    finals = []
    for build in (*builds.values(), hardening.build_strict(hardening.design_sources(
            fresh.generated(r50.spec.name)))):
        output = run_checked([str(build.executable)], build.executable.name).stdout
        finals.append(float(re.match(r"theta (\S+) ", output).group(1)))
    *floats, double = finals
    assert all(abs(f - double) < 1e-4 for f in floats) and floats[0] != double


@pytest.fixture(scope="module")
def r50_float(r50):
    """The R-50 step of a fresh float generation, compiled and loaded."""
    return pipeline.fresh_backend(r50, "float")


def test_float_library_exports_no_double_maths(r50_float):
    nm = run_checked(["nm", "-D", "--undefined-only", str(r50_float.compiled.library)], "nm")
    maths = set(re.findall(r"\bU (\w+?)(?:@\S+)?$", nm.stdout, re.MULTILINE)) \
        & {f"{m}{s}" for m in precision.DOUBLE_MATH for s in ("", "f")}
    assert maths == {"expf", "sqrtf", "sinf", "expm1f"}  # the drivers' output disturbance too


def test_loader_expects_the_precision_of_the_library(r50, r50_float, compiled):
    fn = r50.step.function
    sizes = ([fn.numel_in(i) for i in range(fn.n_in())],
             [fn.numel_out(i) for i in range(fn.n_out())])
    with pytest.raises(BuildError, match="casadi_real is 4 bytes, expected 8 \\(a double"):
        CompiledFunction(r50_float.compiled.library, fn.name(), *sizes)
    with pytest.raises(BuildError, match="casadi_real is 8 bytes, expected 4 \\(a float"):
        CompiledFunction(compiled.compiled.library, fn.name(), *sizes, precision="float")
    assert r50_float.name == "compiled-float"
    assert r50_float.compiled.inputs[0].dtype == np.float32


def _sensitivity(fn: ca.Function, inputs: list[np.ndarray]) -> np.ndarray:
    """sum_j |d out_i / d in_j| |in_j| for every output entry i (rows) and sample (columns)."""
    sym = [ca.SX.sym(fn.name_in(i), fn.sparsity_in(i)) for i in range(fn.n_in())]
    jac = ca.Function("sensitivity", sym, [ca.jacobian(ca.vertcat(*fn(*sym)), ca.vertcat(*sym))])
    n = inputs[0].shape[1]
    values = np.array(jac.map(n)(*inputs))
    stacked = np.vstack([np.atleast_2d(a) for a in inputs])
    width = stacked.shape[0]
    return np.stack([np.abs(values[:, i * width:(i + 1) * width]) @ np.abs(stacked[:, i])
                     for i in range(n)], axis=1)


def test_float_step_matches_the_symbolic_step_within_its_conditioning(design):
    """The float build against the double symbolic step on random inputs (FLOAT_K)."""
    design = float_capable(design)
    step, fn, n = design.step, design.step.function, 200
    backend = pipeline.fresh_backend(design, "float")
    states, y, ybar, y_c, params = random_inputs(step, n, seed=11)
    inputs = [states, y[None, :], ybar, y_c[None, :], params]
    reference = [np.array(r) for r in fn.map(n)(*inputs)]
    sensitivity = _sensitivity(fn, inputs)
    rows = np.cumsum([0] + [fn.numel_out(i) for i in range(fn.n_out())])
    worst = dict.fromkeys(FLOAT_K, 0.0)
    for i in range(n):
        out = backend.step(states[:, i], y[i], ybar[:, i], y_c[i], params[:, i])
        assert out[2][-1] == reference[2][-1, i], f"sample {i}: status differs"
        for j, name in enumerate(FLOAT_K):
            expected = reference[j][:, i]
            scale = sensitivity[rows[j]:rows[j + 1], i] + np.abs(expected)
            error = np.abs(np.ravel(out[j]) - expected)
            ratio = np.where(error > 0, error / (EPS_FLOAT * np.maximum(scale, 1e-300)), 0.0)
            worst[name] = max(worst[name], float(np.max(ratio)))
    assert all(worst[k] <= FLOAT_K[k] for k in FLOAT_K), worst
    assert max(worst.values()) > 0  # the float build really is float


def test_float_closed_loop_tracks_the_double_one(r50, r50_float, compiled):
    scenario = r50.scenario("nominal")
    h_f, s_f = pipeline.simulate(r50, scenario, r50_float)
    h_d, s_d = pipeline.simulate(r50, scenario, compiled)
    assert r50.output.unit == "deg"
    assert abs(s_f["rms_error"] - s_d["rms_error"]) <= RMS_ERROR_BOUND
    assert np.max(np.abs(h_f.delta_c - h_d.delta_c)) <= DELTA_C_BOUND
    assert s_f["healthy"] and not np.array_equal(h_f.delta_c, h_d.delta_c)


def test_every_scenario_is_as_healthy_in_the_float_drivers(r50, r50_drivers):
    scenarios = list(r50.scenarios.values())
    floats = pipeline.simulate_many(r50, scenarios, pipeline.fresh_drivers(r50, "float"))
    doubles = pipeline.simulate_many(r50, scenarios, r50_drivers)
    for scenario, (_, f), (_, d) in zip(scenarios, floats, doubles, strict=True):
        assert f["healthy"] == d["healthy"], scenario.name
        assert f["healthy"] or not scenario.expect_healthy, (scenario.name, f["reasons"])
        assert abs(f["rms_error"] - d["rms_error"]) <= RMS_ERROR_BOUND, scenario.name


def test_float_drivers_loop_and_batch(r50):
    c_drivers = pipeline.fresh_drivers(r50, "float")
    step = r50.step
    state, delta = c_drivers.step_loop(50, step.initial_state(), 0.01, [0.0], 0.02,
                                       step.default_params)
    assert state.dtype == np.float64 and np.isfinite(delta) and delta != 0
    n = 3
    out = (np.zeros((n, step.function.numel_in(0))), np.zeros(n),
           np.zeros((n, step.function.numel_out(2))))
    result = c_drivers.step_batch(np.tile(step.initial_state(), (n, 1)), np.full(n, 0.01),
                                  np.zeros((n, 1)), np.full(n, 0.02),
                                  np.tile(step.default_params, (n, 1)), out)
    assert all(r is o for r, o in zip(result, out, strict=True))
    assert np.all(out[1] == out[1][0]) and out[1][0] != 0


# ---------------------------------------------------------------------------- CLI, validation


def test_cli_generate_check_and_simulate_in_float(tmp_path):
    out = tmp_path / "gen"
    design = write_design(tmp_path)
    assert run_cli("generate", design, "--precision", "float", "--out", out).returncode == 0
    assert run_cli("check", design, "--precision", "float", "--out", out).returncode == 0
    assert run_cli("check", design, "--out", out).returncode == 1
    result = run_cli("simulate", design, "--precision", "float", "--out", out, "--json",
                     "--duration", "1")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["backend"] == "compiled-float"
    stale = run_cli("simulate", design, "--out", out)
    assert stale.returncode == 2 and "--precision" not in stale.stderr
    assert run_cli("generate", design, "--precision", "half").returncode == 2


def test_validate_of_a_float_design_adds_the_float_column(tmp_path):
    design = pipeline.prepare(write_design(tmp_path, extra=CONFIG))
    assert design.precision == "float"
    pipeline.generate(design)
    rows = validate(design, tmp_path / "out", duration=1.0, progress=False)
    assert all(abs(r[FLOAT_COLUMN]) < RMS_ERROR_BOUND for r in rows)
    assert any(r[FLOAT_COLUMN] != 0 for r in rows)
    assert FLOAT_COLUMN in (tmp_path / "out" / "summary.md").read_text().splitlines()[0]


def test_the_readme_firmware_snippet_compiles_against_a_float_generation(r50, tmp_path):
    """docs/target.md's "Taking the controller into a firmware project" snippet, its file-scope
    lines as they are and its statements in a function, compiled against the float C under
    the strict flags: every header, macro and call it names exists."""
    readme = (ROOT / "docs" / "target.md").read_text()
    start = readme.index("**Taking the controller into a firmware project**")
    block = readme[readme.index("```c", start) + 4:readme.index("```", readme.index("```c",
                                                                                 start) + 4)]
    lines = [ln.strip() for ln in block.splitlines() if ln.strip()]
    top = [ln for ln in lines if ln.startswith(("#include", "static"))]
    body = [ln for ln in lines if ln not in top]
    source = "\n".join([*top, "void firmware_task(float y, const float *ybar, float y_c);",
                        "void firmware_task(float y, const float *ybar, float y_c) {",
                        *body, "(void) diag;", "}"]) + "\n"
    (tmp_path / "firmware.c").write_text(source)
    folder = pipeline.generate(r50, tmp_path / "gen", "float")
    compile_c([tmp_path / "firmware.c"], tmp_path / "firmware.o",
              (*HARDENED_FLAGS, "-O2", f"-I{folder}", "-c"), "the README's snippet", libs=())
    assert (tmp_path / "firmware.o").stat().st_size > 0
