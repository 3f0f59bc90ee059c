"""Hardening of the generated R-50 C: strict warnings (gcc, clang), sanitizers, valgrind and
the source checks (no heap, no recursion, no mutable static state).

The sanitizer run happens in a child process (this file run as a script, see the end) with
the ASan/UBSan runtimes preloaded into Python; it loads the sanitized library through
nacgen's own wrappers and runs the 20 s nominal closed loop and bad-input steps.
"""

from __future__ import annotations

import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from nacgen.errors import BuildError
from nacgen.native import toolchain
from nacgen.verify import hardening, source_checks

ROOT = Path(__file__).resolve().parents[1]
DESIGN = ROOT / "design" / "r50_pitch.toml"
#: Values a step must survive in any input or runtime parameter.
BAD_VALUES = (math.nan, math.inf, -math.inf, 1e308, -1e308)
#: Status bit of the step's guard: input rejected.
INPUT_REJECTED = 1
pytestmark = pytest.mark.slow

#: The main program's last line.
MAIN_OUTPUT = re.compile(r"^theta (\S+) delta_c (\S+) checksum (\S+)$", re.MULTILINE)


@pytest.fixture(scope="module")
def generated(fresh):
    """The R-50 C of a fresh generation (equal to the committed one when that is current)."""
    return fresh.generated("r50_pitch")


@pytest.fixture(scope="module")
def sources(generated):
    return hardening.design_sources(generated)


def _require(tool: str) -> None:
    if shutil.which(tool) is None:
        pytest.skip(f"{tool} is not installed (CI installs it: apt-get install -y {tool})")


def _run_main(executable: Path, env=None) -> tuple[float, float, float]:
    proc = toolchain.run_checked([str(executable)], executable.name, env=env, timeout=120)
    match = MAIN_OUTPUT.search(proc.stdout)
    assert match, f"unexpected output of {executable.name}: {proc.stdout!r}"
    values = tuple(float(v) for v in match.groups())
    assert all(math.isfinite(v) for v in values)
    return values


# ---------------------------------------------------------------------------- strict builds


@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_strict_build_is_warning_free(sources, cc):
    _require(cc)
    build = hardening.build_strict(sources, cc)
    assert "-Wshadow" in build.flags and "-Wdouble-promotion" in build.flags
    nm = toolchain.run_checked(["nm", "-D", "--defined-only", str(build.library)], "nm")
    exported = set(re.findall(r"\bT (\w+)$", nm.stdout, re.MULTILINE))
    assert {"r50_pitch_step", "r50_pitch_plant", "r50_pitch_sim"} <= exported
    theta, _, _ = _run_main(build.executable)
    assert abs(theta - math.radians(10.0)) < math.radians(2.0)  # main steps theta to 10 deg


def test_strict_builds_of_gcc_and_clang_agree(sources):
    if toolchain.available_compilers() != ("gcc", "clang"):
        pytest.skip("needs gcc and clang (CI installs clang: apt-get install -y clang)")
    builds = hardening.build_strict_all(sources)
    assert list(builds) == ["gcc", "clang"]
    results = [_run_main(build.executable) for build in builds.values()]
    np.testing.assert_allclose(results[0], results[1], rtol=1e-12, atol=0)


@pytest.mark.parametrize("snippet, warning", [
    ("int f(int x) { int y = x; { int x = 2; y += x; } return y; }", "shadow"),
    ("double f(float x) { return x * 2.0; }", "double-promotion"),
    ("int f(void) { int unused; return 0; }", "unused-variable"),
])
def test_strict_flags_turn_warnings_into_errors(tmp_path, snippet, warning):
    _require("gcc")
    src = tmp_path / "bad.c"
    src.write_text(snippet + "\n")
    with pytest.raises(BuildError, match=re.escape(f"[-Werror={warning}]")) as info:
        toolchain.compile_c([src], tmp_path / "bad.o", (*toolchain.HARDENED_FLAGS, "-c"),
                            "strict compile", cc="gcc", libs=())
    assert "\n" not in str(info.value)
    assert not (tmp_path / "bad.o").exists()


def test_compiler_output_is_an_error_even_on_success(tmp_path):
    _require("gcc")
    src = tmp_path / "warn.c"
    src.write_text("#warning not silent\nint f(void) { return 0; }\n")
    with pytest.raises(BuildError, match="not warning-free: .*not silent"):
        toolchain.compile_c([src], tmp_path / "warn.o", ("-std=c99", "-c"), "cc", cc="gcc",
                            libs=())


# ---------------------------------------------------------------------------- sanitizers

#: Extra flags of the sanitized builds: none, every check is fatal (-fno-sanitize-recover=all).
#: (A float division by zero that a discarded if_else branch computed was found this way
#: and fixed in nacgen/controller/step.py: safe_divisor.)
COLLECT_DIVISION = ()


def bad_input_cases(prepared) -> list[tuple[str, int, float]]:
    """(input, index, value): every bad value in y, each ybar entry, y_c and each parameter."""
    fn = prepared.step.function
    slots = [("y", 0)] + [("ybar", i) for i in range(fn.numel_in(2))] + [("y_c", 0)]
    slots += [("params", i) for i in range(fn.numel_in(4))]
    return [(what, i, v) for what, i in slots for v in BAD_VALUES]


def exercise(prepared, step, drivers) -> dict[str, np.ndarray]:
    """The nominal 20 s closed loop and bad-input steps; every result, for comparison."""
    from nacgen import pipeline

    (history, _), = pipeline.simulate_many(prepared, [prepared.scenario("nominal")], drivers)
    out = {f"loop_{k}": getattr(history, k)
           for k in ("y", "delta_c", "delta_applied", "diag", "w_norm", "v_norm")}
    order = {"state": 0, "y": 1, "ybar": 2, "y_c": 3, "params": 4}
    state0 = prepared.step.initial_state()
    state1, _ = drivers.step_loop(50, state0, 0.01, [0.02], 0.1, prepared.step.params())
    cases = bad_input_cases(prepared)
    for label, state in (("initial", state0), ("adapted", state1)):
        rows = []
        for what, i, value in cases:
            inputs = [state, [0.01], [0.02] * step.inputs[2].size, [0.1],
                      prepared.step.params()]
            inputs[order[what]] = np.array(inputs[order[what]], dtype=float)
            inputs[order[what]][i] = value
            for buf, val in zip(step.inputs, inputs, strict=True):
                buf[:] = val
            step.call()
            rows.append(np.concatenate([o.copy() for o in step.outputs]))
        out[f"bad_{label}"] = np.array(rows)
        out[f"bad_{label}_state"] = np.tile(state, (len(cases), 1))
    # the same through the batch driver, and a loop fed NaN
    y = np.full(len(cases), 0.01)
    y[::len(BAD_VALUES)] = BAD_VALUES[0]
    batch = drivers.step_batch(np.tile(state1, (len(cases), 1)), y, np.full((len(cases), 1), 0.02),
                               np.full(len(cases), 0.1), np.tile(prepared.step.params(),
                                                                  (len(cases), 1)))
    out["batch_state"], out["batch_delta_c"], out["batch_diag"] = batch
    out["loop_nan_state"], _ = drivers.step_loop(10, state1, math.nan, [0.0], 0.1,
                                                 prepared.step.params())
    out["bad_arrays_refused"] = np.array(bad_array_calls(prepared, drivers))
    return out


def bad_array_calls(prepared, drivers) -> list[bool]:
    """Calls of the drivers with arrays of the wrong length, dtype, layout or None: whether
    each was refused (in the sanitized process, nothing of them may reach the C)."""
    from nacgen.errors import NacgenError

    state, params = prepared.step.initial_state(), prepared.step.params()
    calls = [
        lambda: drivers.step_loop(5, state[:80], 0.0, [0.0], 0.0, params),
        lambda: drivers.step_loop(5, state, 0.0, [0.0], 0.0, None),
        lambda: drivers.step_batch(state[None, :80], np.zeros(1), np.zeros((1, 1)),
                                   np.zeros(1), params[None]),
        lambda: drivers.step_batch(state[None], np.zeros(1), np.zeros((1, 1)), np.zeros(1),
                                   params[None], out=(np.zeros((1, 10)), np.zeros(1),
                                                      np.zeros((1, 10)))),
        lambda: drivers.sim(np.zeros((1, 6)), np.zeros((1, 3)), state[None, :80],
                            params[None], np.zeros((1, 3)), []),
    ]
    refused = []
    for call in calls:
        try:
            call()
            refused.append(False)
        except NacgenError:
            refused.append(True)
    return refused


def load(prepared, library: Path):
    """The step and drivers of ``library``, as :func:`nacgen.pipeline.drivers` builds them."""
    from nacgen.native.drivers import CompiledDrivers
    from nacgen.native.loader import CompiledFunction

    fn = prepared.step.function
    step = CompiledFunction(library, fn.name(), [fn.numel_in(i) for i in range(fn.n_in())],
                            [fn.numel_out(i) for i in range(fn.n_out())])
    return step, CompiledDrivers(step, prepared.spec.name, prepared.plant.n,
                                 prepared.plant.n_parameters)


def child(library: str, out: str) -> int:
    """In the sanitized process: run :func:`exercise` on ``library``, save to ``out``."""
    from nacgen import pipeline

    prepared = pipeline.prepare(DESIGN)
    np.savez(out, **exercise(prepared, *load(prepared, Path(library))))
    return 0


def run_sanitized(sources, out: Path):
    """Build ``sources`` with sanitizers, run :func:`child` on it; the process and results."""
    build = hardening.build_sanitized(sources, "gcc", extra=COLLECT_DIVISION)
    env = hardening.sanitizer_env(hardening.sanitizer_runtime("gcc"))
    proc = subprocess.run([sys.executable, __file__, str(build.library), str(out)], env=env,
                          capture_output=True, text=True, timeout=300, check=False)
    results = dict(np.load(out)) if proc.returncode == 0 and out.is_file() else {}
    return proc, results


@pytest.fixture(scope="module")
def sanitized_run(sources, tmp_path_factory):
    """The child process (exit code, stderr) and its results."""
    _require("gcc")
    return run_sanitized(sources, tmp_path_factory.mktemp("sanitized") / "results.npz")


@pytest.fixture(scope="module")
def normal_results(r50, compiled, r50_drivers):
    return exercise(r50, compiled.compiled, r50_drivers)


def test_sanitizer_runtime_is_found():
    _require("gcc")
    runtimes = hardening.sanitizer_runtime("gcc")
    assert [p.name.split(".so")[0] for p in runtimes] == ["libasan", "libubsan"]
    assert all(p.is_file() for p in runtimes)


def test_sanitized_run_has_no_memory_error_or_undefined_behaviour(sanitized_run):
    proc, results = sanitized_run
    reports = hardening.sanitizer_reports(proc.stderr)
    assert proc.returncode == 0, f"exit code {proc.returncode}: {proc.stderr[-3000:]}"
    assert reports == [], "\n".join(reports)
    assert results, "the child wrote no results"


def test_sanitized_run_equals_normal_build(sanitized_run, normal_results):
    _, results = sanitized_run
    assert results, "the sanitized run failed"
    assert results.keys() == normal_results.keys()
    for key, value in normal_results.items():
        np.testing.assert_allclose(results[key], value, rtol=0, atol=1e-12, err_msg=key)
    assert np.all(np.isfinite(results["loop_y"]))


def test_bad_inputs_are_rejected_and_leave_the_state(r50, sanitized_run):
    _, results = sanitized_run
    assert results, "the sanitized run failed"
    nx = r50.step.function.numel_out(0)
    for label in ("initial", "adapted"):
        rows, state = results[f"bad_{label}"], results[f"bad_{label}_state"]
        status = rows[:, -1].astype(int)
        assert np.all(status & INPUT_REJECTED), label
        np.testing.assert_array_equal(rows[:, :nx], state, err_msg=label)
        assert np.all(np.isfinite(rows))
    np.testing.assert_array_equal(results["loop_nan_state"], results["bad_adapted_state"][0])


def test_bad_arrays_are_refused_in_the_sanitized_process(sanitized_run):
    _, results = sanitized_run
    assert results, "the sanitized run failed"
    assert results["bad_arrays_refused"].all()


def test_sanitized_run_has_no_float_division_by_zero(sanitized_run):
    proc, _ = sanitized_run
    divisions = [r for r in hardening.sanitizer_reports(proc.stderr) if "division by zero" in r]
    assert divisions == [], "\n".join(divisions)


def test_sanitized_run_catches_an_overflow_in_the_drivers(generated, tmp_path):
    """The same run on a copy whose driver writes one double past ``out_state`` must fail."""
    _require("gcc")
    copy = tmp_path / generated.name
    shutil.copytree(generated, copy)
    sim = copy / "r50_pitch_sim.c"
    good = "memcpy(out_state, state, sizeof state);"
    assert sim.read_text().count(good) == 1
    sim.write_text(sim.read_text().replace(good, "memcpy(out_state + 1, state, sizeof state);"))
    proc, results = run_sanitized(hardening.design_sources(copy), tmp_path / "results.npz")
    assert proc.returncode != 0 and not results
    assert any("AddressSanitizer: heap-buffer-overflow" in r
               for r in hardening.sanitizer_reports(proc.stderr)), proc.stderr[-3000:]


def test_sanitized_main_runs_clean_and_matches_strict_build(sources):
    _require("gcc")
    sanitized = hardening.build_sanitized(sources, "gcc", extra=COLLECT_DIVISION)
    env = hardening.sanitizer_env([])
    proc = subprocess.run([str(sanitized.executable)], env=env, capture_output=True, text=True,
                          timeout=120, check=False)
    reports = hardening.sanitizer_reports(proc.stderr)
    assert proc.returncode == 0 and reports == [], proc.stderr[-3000:]
    strict = _run_main(hardening.build_strict(sources, "gcc").executable)
    np.testing.assert_allclose(_run_main(sanitized.executable, env), strict, rtol=1e-12)


@pytest.mark.parametrize("body, report", [
    ("double a[4] = {0}; double* volatile p = a; volatile int i = 4; p[i] = 1.0; "
     "return (int) a[0];", "AddressSanitizer: stack-buffer-overflow"),
    ("volatile int i = 2147483647; volatile int j = i + 1; return j < 0;",
     "runtime error: signed integer overflow"),
    ("volatile double z = 0.0; return (int) (1.0 / z > 0.0);", "runtime error: division by zero"),
])
def test_sanitizers_catch_errors(tmp_path, body, report):
    _require("gcc")
    src = tmp_path / "bad.c"
    src.write_text(f"int main(void) {{ {body} }}\n")
    exe = toolchain.compile_c([src], tmp_path / "bad", ("-std=c99", *hardening.sanitizer_flags()),
                              "cc", cc="gcc", libs=())
    proc = subprocess.run([str(exe)], env=hardening.sanitizer_env([]), capture_output=True,
                          text=True, timeout=60, check=False)
    assert proc.returncode != 0
    assert any(report in r for r in hardening.sanitizer_reports(proc.stderr)), proc.stderr


# ---------------------------------------------------------------------------- valgrind


def test_main_is_clean_under_valgrind(sources):
    _require("valgrind")
    build = hardening.build_strict(sources, "gcc")
    cmd = ["valgrind", "--error-exitcode=9", "--leak-check=full", "--errors-for-leak-kinds=all",
           str(build.executable)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    summary = [ln for ln in proc.stderr.splitlines() if "ERROR SUMMARY" in ln]
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert summary and re.search(r"ERROR SUMMARY: 0 errors from 0 contexts", summary[-1])
    assert MAIN_OUTPUT.search(proc.stdout)


# ---------------------------------------------------------------------------- source checks


def test_generated_sources_pass_the_static_checks(sources):
    findings = source_checks.check_sources(sources.all_files)
    assert findings == [], "\n".join(map(str, findings))
    source_checks.require_clean_sources(sources.all_files)
    # the parser sees the functions it must check
    code = source_checks.strip_c(sources.library[0].read_text())
    names = {fn.name for fn in source_checks.function_definitions(code)}
    assert {"r50_pitch_step", "casadi_f0", "r50_pitch_step_work"} <= names


BAD_SNIPPETS = {
    "heap": ("#include <stdlib.h>\n/* malloc( in a comment is fine */\n"
             "double* make(int n) { const char* s = \"free(\"; (void) s;\n"
             "  return (double*) malloc((size_t) n * sizeof(double)); }\n", {"heap": [4]}),
    "direct recursion": ("static int fact(int n) {\n  return n <= 1 ? 1 : n * fact(n - 1);\n}\n"
                         "int entry(int n) { return fact(n); }\n", {"recursion": [1]}),
    "indirect recursion": ("int pong(int n);\nint ping(int n) { return n ? pong(n - 1) : 0; }\n"
                           "int pong(int n) { return n ? ping(n - 1) : 0; }\n",
                           {"recursion": [2, 3]}),
    "static counter": ("#ifdef __cplusplus\nextern \"C\" {\n#endif\n"
                       "static double counter;\nstatic const double gain = 2.0;\n"
                       "static int helper(void);\n"
                       "double step(double x) { counter += x; return gain * counter; }\n"
                       "#ifdef __cplusplus\n}\n#endif\n", {"static-state": [4]}),
    "global and pointer": ("double total = 0.0;\nstatic const double* table;\n"
                           "static const double* const fixed = 0;\n"
                           "typedef struct { int a; } pair;\n", {"static-state": [1, 2]}),
    "static in a function": ("int calls(void) {\n  static const int limit = 3;\n"
                             "  static int n = 0;\n  return ++n < limit;\n}\n",
                             {"static-state": [3]}),
}


@pytest.mark.parametrize("name", list(BAD_SNIPPETS))
def test_static_checks_find_the_bad_snippets(tmp_path, name):
    text, expected = BAD_SNIPPETS[name]
    src = tmp_path / "bad.c"
    src.write_text(text)
    found: dict[str, list[int]] = {}
    for f in source_checks.check_sources([src]):
        found.setdefault(f.check, []).append(f.line)
    assert {k: sorted(v) for k, v in found.items()} == expected
    with pytest.raises(BuildError, match=r"source check finding\(s\), first: bad\.c:") as info:
        source_checks.require_clean_sources([src])
    assert "\n" not in str(info.value)


def test_bad_snippets_are_valid_c(tmp_path):
    """The snippets compile: the checks find real C, not syntax the parser chokes on."""
    _require("gcc")
    for i, (text, _) in enumerate(BAD_SNIPPETS.values()):
        src = tmp_path / f"s{i}.c"
        src.write_text(text)
        toolchain.run_checked(["gcc", "-std=c99", "-fsyntax-only", str(src)], src.name)


def test_build_errors_are_one_line(tmp_path):
    _require("gcc")
    with pytest.raises(BuildError, match="not found"):
        hardening.design_sources(tmp_path / "nothing")
    with pytest.raises(BuildError, match="not found"):
        toolchain.find_compiler("no-such-cc-anywhere")
    with pytest.raises(BuildError, match=r"exit code 3") as info:
        toolchain.run_checked([sys.executable, "-c", "import sys; sys.exit(3)"], "python")
    assert "\n" not in str(info.value)


if __name__ == "__main__":
    sys.exit(child(sys.argv[1], sys.argv[2]))


# ---------------------------------------------------------------------------- NULL pointers

NULL_HARNESS = r"""
#include <stdio.h>
#include "r50_pitch_defaults.h"
#include "r50_pitch_sim.h"

static int failures = 0;
#define CHECK(what) do { if (!(what)) { ++failures; printf("failed: %s\n", #what); } } while (0)

int main(void) {
  double state[R50_PITCH_NX], next[R50_PITCH_NX], diag[R50_PITCH_NDIAG];
  double params[R50_PITCH_NP] = R50_PITCH_DEFAULT_PARAMS;
  double ybar[R50_PITCH_NYBAR] = {0.0};
  double d = 123.0, y = 0.0, y_c = 0.1;
  double x0[R50_PITCH_NX_PLANT] = {0.0};
  double plant_p[R50_PITCH_NP_PLANT + 1] = R50_PITCH_DEFAULT_PLANT_PARAMS;
  double out[4][10], out_diag[10 * R50_PITCH_NDIAG], out_norms[10 * R50_PITCH_NNORMS];
  double out_state[R50_PITCH_NX];
  r50_pitch_run_settings settings = {0};
  const int null = R50_PITCH_CONTROLLER_NULL_ARGUMENT;
  CHECK(r50_pitch_controller_init(0.0, NULL) == null);
  CHECK(r50_pitch_controller_init(0.0, state) == 0);
  CHECK(r50_pitch_controller_step(NULL, y, ybar, y_c, params, next, &d, diag) == null);
  CHECK(d == R50_PITCH_SAFE_COMMAND);
  d = 123.0;
  CHECK(r50_pitch_controller_step(state, y, NULL, y_c, params, next, &d, diag) == null);
  CHECK(r50_pitch_controller_step(state, y, ybar, y_c, NULL, next, &d, diag) == null);
  CHECK(r50_pitch_controller_step(state, y, ybar, y_c, params, NULL, &d, diag) == null);
  CHECK(r50_pitch_controller_step(state, y, ybar, y_c, params, next, NULL, diag) == null);
  CHECK(r50_pitch_controller_step(state, y, ybar, y_c, params, next, &d, NULL) == null);
  CHECK(r50_pitch_controller_step(state, y, ybar, y_c, params, next, &d, diag) == 0);
  /* NULL diag and NULL state_next on a rejected input (the guard's held path) */
  CHECK(r50_pitch_controller_step(state, 1e300, ybar, y_c, params, next, &d, NULL) == null);
  CHECK(r50_pitch_controller_step(state, 1e300, ybar, y_c, params, NULL, &d, diag) == null);
  CHECK(r50_pitch_step_loop(5, NULL, y, ybar, y_c, params, &d) == R50_PITCH_ERR_ARGUMENT);
  CHECK(r50_pitch_step_loop(5, state, y, NULL, y_c, params, &d) == R50_PITCH_ERR_ARGUMENT);
  CHECK(r50_pitch_step_loop(5, state, y, ybar, y_c, NULL, &d) == R50_PITCH_ERR_ARGUMENT);
  CHECK(r50_pitch_step_loop(5, state, y, ybar, y_c, params, NULL) == R50_PITCH_ERR_ARGUMENT);
  CHECK(r50_pitch_step_loop(-1, state, y, ybar, y_c, params, &d) == R50_PITCH_ERR_ARGUMENT);
  CHECK(r50_pitch_step_loop(5, state, y, ybar, y_c, params, &d) == R50_PITCH_OK);
  CHECK(r50_pitch_step_batch(1, NULL, &y, ybar, &y_c, params, next, &d, diag)
        == R50_PITCH_ERR_ARGUMENT);
  CHECK(r50_pitch_step_batch(1, state, NULL, ybar, &y_c, params, next, &d, diag)
        == R50_PITCH_ERR_ARGUMENT);
  CHECK(r50_pitch_step_batch(1, state, &y, ybar, &y_c, params, next, &d, NULL)
        == R50_PITCH_ERR_ARGUMENT);
  CHECK(r50_pitch_step_batch(1, state, &y, ybar, &y_c, params, next, &d, diag) == R50_PITCH_OK);
  settings.magnitude_limit = 0.35;
  settings.rate_limit = 3.0;
  settings.sample_time = R50_PITCH_SAMPLE_TIME;
  settings.input_gain = 1.0;
  CHECK(r50_pitch_sim(1, 10, NULL, plant_p, state, params, out[0], NULL, &settings, out[1],
                      out[2], out[3], out_diag, out_norms, out_state) == R50_PITCH_ERR_ARGUMENT);
  CHECK(r50_pitch_sim(1, 10, x0, plant_p, state, params, out[0], NULL, NULL, out[1],
                      out[2], out[3], out_diag, out_norms, out_state) == R50_PITCH_ERR_ARGUMENT);
  CHECK(r50_pitch_sim(1, 10, x0, plant_p, state, params, out[0], NULL, &settings, out[1],
                      out[2], out[3], NULL, out_norms, out_state) == R50_PITCH_ERR_ARGUMENT);
  CHECK(r50_pitch_sim(1, -10, x0, plant_p, state, params, out[0], NULL, &settings, out[1],
                      out[2], out[3], out_diag, out_norms, out_state) == R50_PITCH_ERR_ARGUMENT);
  out[0][0] = 0.0;
  CHECK(r50_pitch_sim(1, 1, x0, plant_p, state, params, out[0], NULL, &settings, out[1],
                      out[2], out[3], out_diag, out_norms, out_state) == R50_PITCH_OK);
  printf("failures %d\n", failures);
  return failures != 0;
}
"""


def test_null_pointers_are_refused_with_a_status_under_the_sanitizers(sources, tmp_path):
    """Every pointer of the C API NULL in turn (the guard's held path included): a status,
    no crash, and no report of AddressSanitizer or UndefinedBehaviorSanitizer."""
    _require("gcc")
    harness = tmp_path / "null_harness.c"
    harness.write_text(NULL_HARNESS)
    exe = toolchain.compile_c([harness, *sources.library], tmp_path / "null_harness",
                              ("-std=c99", "-O1", "-g", f"-I{sources.folder}",
                               "-Wno-unused-parameter", *hardening.sanitizer_flags()),
                              "the NULL harness", cc="gcc")
    proc = subprocess.run([str(exe)], env=hardening.sanitizer_env([]), capture_output=True,
                          text=True, timeout=120, check=False)
    assert hardening.sanitizer_reports(proc.stderr) == [], proc.stderr[-3000:]
    assert proc.returncode == 0 and proc.stdout.strip().endswith("failures 0"), proc.stdout
