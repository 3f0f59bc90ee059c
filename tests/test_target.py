"""The controller on the target: size, stack, PIL under QEMU against the host (Cortex-M4F in
float and double, the bit-exact mode, the Cortex-M7), and the parsers behind the report."""

import dataclasses
import json
import os

import numpy as np
import pytest

from nacgen.errors import BuildError
from nacgen.native.toolchain import HARDENED_FLAGS
from nacgen.target import pil, stack
from nacgen.target.mcu import PACKAGES, missing_tools
from nacgen.target.report import STACK_LIMIT, failures, target_report
from nacgen.target.size import double_symbols, footprint, maths_symbols, parse_sizes
from tests.helpers import R50, assert_one_line_error, run_cli

#: The report's keys the issue asks for.
KEYS = ("mcu", "precision", "text_bytes", "rodata_bytes", "data_bytes", "bss_bytes",
        "stack_bytes", "pil_samples", "pil_max_abs_diff", "double_symbols",
        "float_vs_double_rms_error_diff", "instructions_per_step")
#: R-50 nominal: 20 s at 0.01 s.
SAMPLES = 2000


def _require_tools() -> None:
    missing = missing_tools()
    if missing:
        pytest.skip(f"{', '.join(missing)} not installed (CI installs them: apt-get install -y "
                    f"{PACKAGES})")


@pytest.fixture(scope="module")
def m4f_float(tmp_path_factory):
    """``nacgen target design/r50_pitch.toml --precision float --json``: report and folder."""
    _require_tools()
    out = tmp_path_factory.mktemp("target") / "m4f-float"
    result = run_cli("target", R50, "--mcu", "cortex-m4f", "--precision", "float", "--json",
                     "--out", out)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout), out


@pytest.fixture(scope="module")
def m4f_double(r50):
    _require_tools()
    return target_report(r50, "cortex-m4f", "double")[0]


# ---------------------------------------------------------------------------- Cortex-M4F

@pytest.mark.slow
def test_report_has_every_key_and_its_files(m4f_float):
    report, out = m4f_float
    assert all(key in report for key in KEYS)
    assert (report["mcu"], report["precision"], report["pil_samples"]) == ("cortex-m4f",
                                                                          "float", SAMPLES)
    assert json.loads((out / "report.json").read_text()) == report
    for name in ("r50_pitch_firmware.elf", "r50_pitch_pil.elf", "r50_pitch_pil.c"):
        assert (out / name).stat().st_size > 1000, name
    assert failures(report) == []


@pytest.mark.slow
def test_float_image_links_no_double_code_under_the_strict_flags(m4f_float):
    report, _ = m4f_float
    assert report["double_symbols"] == []
    assert report["maths_symbols"] == ["expf", "sqrtf"]
    assert set(HARDENED_FLAGS) | {"-O2", "-ffp-contract=off", "-mfpu=fpv4-sp-d16"} \
        <= set(report["flags"])


@pytest.mark.slow
def test_size_report(m4f_float):
    report, _ = m4f_float
    objects = report["objects"]
    assert set(objects) == {"r50_pitch_step.o", "r50_pitch_controller.o"}
    for key in ("text", "rodata", "data", "bss"):
        assert report[f"{key}_bytes"] == sum(o[key] for o in objects.values())
    assert 10_000 < report["text_bytes"] < 64_000
    assert report["data_bytes"] == report["bss_bytes"] == 0  # no mutable static state
    assert report["text_bytes"] < report["image"]["text"] < report["text_bytes"] + 8_000
    assert report["pil_image"]["rodata"] > 3 * SAMPLES * 4  # the recorded inputs


@pytest.mark.slow
def test_stack_is_bounded_and_below_3_kb(m4f_float):
    report, _ = m4f_float
    step = report["stack"]["controller_step"]
    assert report["stack_bytes"] == step["bytes"] < STACK_LIMIT == 3072
    assert step["unbounded"] == []
    functions = [p["function"] for p in step["path"]]
    assert functions[0] == "r50_pitch_controller_step" and "expf" in functions
    assert step["bytes"] == sum(p["bytes"] for p in step["path"])
    # the static bound holds what the run used, and is not far above it
    assert 0.8 * step["bytes"] <= report["stack"]["measured_bytes"] <= step["bytes"]


@pytest.mark.slow
def test_pil_float_equals_the_host_float_build_within_the_bound(m4f_float):
    report, _ = m4f_float
    assert report["pil_within_bound"]
    assert max(report["pil_max_eps_of_range"].values()) <= pil.PIL_BOUND
    eps = float(np.finfo(np.float32).eps)
    assert report["pil_max_abs_diff_per_output"]["delta_c"] <= pil.PIL_BOUND * eps * 0.5
    assert report["pil_max_abs_diff"] == max(report["pil_max_abs_diff_per_output"].values())
    instructions = report["instructions_per_step_detail"]
    assert instructions["instructions_per_tick"] == 40.0
    assert 1_000 < instructions["min"] <= report["instructions_per_step"] <= instructions["max"]


@pytest.mark.slow
def test_float_closed_loop_within_a_hundredth_of_a_degree(m4f_float):
    report, _ = m4f_float
    loop = report["float_vs_double"]
    assert loop["unit"] == "deg" and loop["healthy_float"]
    assert abs(report["float_vs_double_rms_error_diff"]) <= 0.01
    assert loop["max_abs_delta_c_diff"] <= 1e-4


@pytest.mark.slow
def test_pil_double_equals_the_host_double_build_within_the_bound(m4f_double):
    assert m4f_double["pil_within_bound"], m4f_double["pil_max_eps_of_range"]
    assert m4f_double["pil_samples"] == SAMPLES
    assert "__aeabi_dadd" in m4f_double["double_symbols"]  # soft double on the M4F
    assert m4f_double["stack"]["controller_step"]["unbounded"] == []


@pytest.mark.slow
def test_bit_exact_mode_equals_the_host_to_the_bit(r50):
    _require_tools()
    report, _ = target_report(r50, "cortex-m4f", "float", exact=True)
    assert report["pil_exp"] == "portable" and report["pil_bound_eps"] == 0.0
    assert report["pil_bit_identical"], report["pil_max_abs_diff_per_output"]
    assert failures(report) == []


@pytest.mark.slow
@pytest.mark.skipif(os.environ.get("NACGEN_TEST_M7") != "1",
                    reason="the Cortex-M7 run is optional: NACGEN_TEST_M7=1 runs it")
def test_cortex_m7_double_equals_the_host_to_the_bit(r50):
    _require_tools()
    report, _ = target_report(r50, "cortex-m7", "double")
    assert report["pil_bit_identical"] and report["board"] == "mps2-an500"


# ---------------------------------------------------------------------------- without tools

def test_missing_tools_are_one_line_naming_the_packages(monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))
    result = run_cli("target", R50, "--out", tmp_path / "out")
    assert_one_line_error(result, f"apt-get install -y {PACKAGES}")
    assert "arm-none-eabi-gcc" in result.stderr and not (tmp_path / "out").exists()


def _recording(n: int = 4, nx: int = 3, ndiag: int = 2) -> pil.Recording:
    rng = np.random.default_rng(1)
    return pil.Recording(state0=np.zeros(nx), params=np.zeros(1), y=np.zeros(n),
                         ybar=np.zeros((n, 0)), y_c=np.zeros(n), delta_c=rng.normal(size=n),
                         diag=rng.normal(size=(n, ndiag)), state=rng.normal(size=(n, nx)))


def _run_of(rec: pil.Recording, dtype=np.float32) -> pil.PilRun:
    return pil.PilRun(rec.output("delta_c").astype(dtype), rec.diag.astype(dtype),
                      rec.state.astype(dtype), (0, 0, 0), (2, 0), None)


def test_compare_states_bits_and_epsilons_and_fails_beyond_the_bound():
    rec = _recording()
    rec = dataclasses.replace(rec, **{k: getattr(rec, k).astype(np.float32).astype(float)
                                      for k in pil.OUTPUTS})
    same = pil.compare(_run_of(rec), rec, "float")
    assert same["bit_identical"] and same["first_differing_sample"] is None
    run = _run_of(rec)
    scale = np.max(np.abs(rec.state[:, 1]))
    run.state[2, 1] += np.float32(100 * np.finfo(np.float32).eps * scale)
    differing = pil.compare(run, rec, "float")
    assert not differing["bit_identical"] and differing["first_differing_sample"] == 2
    assert differing["max_eps_of_range"]["state"] == pytest.approx(100, rel=0.01)
    assert differing["max_eps_of_range"]["delta_c"] == 0.0


def test_parse_output_refuses_an_incomplete_run():
    text = ("pil 1 2 1 4\no 0 3f800000 00000000\nx 0 0 3f800000 40000000\n"
            "ticks 10 10 10\ncalib 2000000 50000\nstack 1200\nend\n")
    run = pil.parse_output(text)
    assert run.state.tolist() == [[1.0, 2.0]] and run.stack_bytes == 1200
    assert pil.instructions_per_step(run)[0]["mean"] == 400
    for broken in (text.replace("end\n", ""), text.replace("x 0 0 3f800000 40000000\n", ""),
                   "error 0\n"):
        with pytest.raises(BuildError, match="PIL output incomplete"):
            pil.parse_output(broken)
    still = text.replace("calib 2000000 50000", "calib 2000000 0")
    assert pil.instructions_per_step(pil.parse_output(still))[0] is None


SIZE_A = """r50_pitch_step.o  :
section                            size   addr
.text                                 0      0
.text.r50_pitch_step_f0.constprop.0 33000 0
.text.r50_pitch_step                  4      0
.rodata.casadi_s0                    24      0
.data                                 0      0
.bss                                  8      0
.comment                             38      0
Total                             33074
"""


def test_size_parser_sums_the_sections_of_each_group():
    sections = parse_sizes(SIZE_A)
    assert ".comment" in sections and ".text" not in sections  # empty ones left out
    assert footprint(sections) == {"text": 33004, "rodata": 24, "data": 0, "bss": 8}
    names = {"expf", "sqrtf", "__aeabi_dadd", "__aeabi_f2d", "__adddf3", "exp",
             "__ieee754_expf", "__ieee754_exp", "memcpy", "__exp_data"}
    assert double_symbols(names) == ["__adddf3", "__aeabi_dadd", "__aeabi_f2d", "__exp_data",
                                     "__ieee754_exp", "exp"]
    assert maths_symbols(names) == ["exp", "expf", "sqrtf"]


CI = '''graph: { title: "s.c"
node: { title: "s.c:inner" label: "inner\\ns.c:3:12\\n100 bytes (static)" }
node: { title: "expf" label: "expf\\n/usr/include/newlib/math.h:361:14" shape : ellipse }
node: { title: "entry" label: "entry\\ns.c:9:5\\n8 bytes (static)" }
node: { title: "leaf" label: "leaf\\ns.c:20:5\\n40 bytes (static)" }
edge: { sourcename: "s.c:inner" targetname: "expf" label: "s.c:4:8" }
edge: { sourcename: "entry" targetname: "s.c:inner" label: "s.c:10:3" }
edge: { sourcename: "entry" targetname: "leaf" label: "s.c:11:3" }
}
'''
DISASSEMBLY = """
00000100 <expf>:
 100:	push	{r4, lr}
 102:	vpush	{d8}
 106:	sub	sp, #8
 108:	bl	200 <__errno>
 10c:	pop	{r4, pc}

00000200 <__errno>:
 200:	bx	lr
"""


def test_stack_analysis_bounds_the_library_from_the_image():
    graph = stack.parse_ci([CI])
    unbounded = stack.worst_case(graph, "entry")
    assert unbounded.bytes == 108 and unbounded.unbounded[0].startswith("expf")
    library = stack.library_frames(DISASSEMBLY, "00000100 T expf\n00000200 T __errno\n")
    bounded = stack.worst_case(graph, "entry", library)
    assert bounded.bytes == 8 + 100 + (8 + 8 + 8)
    assert [p[0] for p in bounded.path] == ["entry", "inner", "expf", "__errno"]
    assert bounded.unbounded == ()


@pytest.mark.parametrize("mnemonic, ops, expected", [
    ("push", "{r4-r11, lr}", (36, "")), ("vpush", "{s16-s21}", (24, "")),
    ("sub.w", "sp, sp, #2048", (2048, "")), ("str.w", "lr, [sp, #-4]!", (4, "")),
    ("sub", "sp, r3", (0, "sp moved by a register"))])
def test_frame_bytes_of_one_instruction(mnemonic, ops, expected):
    assert stack.frame_bytes(mnemonic, ops) == expected


def test_recursion_is_an_error():
    ci = ('node: { title: "f" label: "f\\nr.c:1:1\\n8 bytes (static)" }\n'
          'edge: { sourcename: "f" targetname: "f" label: "r.c:2:3" }\n')
    with pytest.raises(BuildError, match="recursion f -> f"):
        stack.worst_case(stack.parse_ci([ci]), "f")


def test_failures_name_each_failed_check():
    report = {"pil_within_bound": False, "pil_explanation": "x", "precision": "float",
              "double_symbols": ["__aeabi_dadd"], "stack_bytes": STACK_LIMIT,
              "stack": {"controller_step": {"unbounded": ["memcpy (indirect call)"]}}}
    messages = failures(report)
    assert len(messages) == 4
    assert [m.split(":")[0].split(" ")[0] for m in messages] == ["PIL", "double", "stack",
                                                                 "stack"]
    good = {**report, "pil_within_bound": True, "double_symbols": [], "stack_bytes": 1432,
            "stack": {"controller_step": {"unbounded": []}}}
    assert failures(good) == []
