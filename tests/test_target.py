"""The controller on the target: size, stack, PIL under QEMU against the host (Cortex-M4F in
float and double, the bit-exact mode, the Cortex-M7), and the parsers behind the report."""

import dataclasses
import json
import os
import re

import numpy as np
import pytest

from nacgen import pipeline
from nacgen.controller.step import DIAGNOSTICS
from nacgen.errors import BuildError
from nacgen.native.toolchain import HARDENED_FLAGS
from nacgen.target import pil, stack
from nacgen.target import report as report_module
from nacgen.target.mcu import PACKAGES, missing_tools
from nacgen.target.report import STACK_LIMIT, failures, target_report
from nacgen.target.size import double_symbols, footprint, maths_symbols, parse_sizes
from tests.helpers import R50, assert_one_line_error, design_path, run_cli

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
    # the objects hold the whole step beside its split; the image links only what
    # NAME_controller_step calls (--gc-sections), with the start-up code and libm
    assert 10_000 < report["image"]["text"] < report["text_bytes"] + 8_000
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
def test_pil_float_equals_the_host_float_build_within_the_tolerance(m4f_float):
    report, _ = m4f_float
    assert report["pil_within_bound"] and report["pil_first_beyond"] is None
    assert report["pil_bound_eps"] == pytest.approx(pil.PIL_ULPS * np.sqrt(SAMPLES))
    # measured at most 1.1 eps of the entries' scales: far inside the tolerance (89)
    assert max(report["pil_max_eps_of_scale"].values()) <= 8.0
    assert report["pil_worst"]["eps_of_scale"] == max(report["pil_max_eps_of_scale"].values())
    assert report["pil_max_abs_diff_per_output"]["delta_c"] <= 1e-6  # rad: a few float ulps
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
def test_pil_double_equals_the_host_double_build_within_the_tolerance(m4f_double):
    assert m4f_double["pil_within_bound"], m4f_double["pil_explanation"]
    assert m4f_double["pil_samples"] == SAMPLES
    assert "__aeabi_dadd" in m4f_double["double_symbols"]  # soft double on the M4F
    assert m4f_double["stack"]["controller_step"]["unbounded"] == []


def _perturbed_literal(source: str, value: float, factor: float) -> str:
    """``source`` with every C literal ``aN=<value>;`` (double or float) times ``factor``
    (in each function that has it: the step's C holds the whole step and its split)."""
    def perturb(match: re.Match) -> str:
        if np.float32(float(match.group(2))) != np.float32(value):
            return match.group(0)
        new = float(np.float32(value * factor)) if match.group(3) else value * factor
        return f"{match.group(1)}{new!r}{match.group(3)};"

    changed = re.sub(r"(a\d+=)(-?[0-9.]+(?:e[-+]?\d+)?)(f?);", perturb, source)
    if changed == source:
        raise AssertionError(f"no literal {value} in the step's C")
    return changed


@pytest.mark.slow
@pytest.mark.parametrize("precision", ["float", "double"])
def test_a_changed_constant_in_the_target_build_fails_naming_the_entry(r50, monkeypatch,
                                                                       precision, tmp_path):
    """The target's step with one literal (the compensator's Phi[0, 0], (17)) a 1e-4 part
    off, the host's as generated: the PIL fails, and the message names the entry, the
    sample and both values (and no libm)."""
    _require_tools()
    phi = float(r50.linear.compensator.discrete.phi[0, 0])
    build = report_module.build_images

    def perturbed(name, core, src, programs, out, wrap_exp):
        step = src / f"{name}_step.c"
        step.write_text(_perturbed_literal(step.read_text(), phi, 1.0 + 1e-4))
        return build(name, core, src, programs, out, wrap_exp)

    monkeypatch.setattr(report_module, "build_images", perturbed)
    result = run_cli("target", R50, "--precision", precision, "--out", tmp_path / "t")
    assert result.returncode == 1
    message = [ln for ln in result.stderr.splitlines() if ln.startswith("nacgen: target")]
    assert len(message) == 1 and "beyond what rounding explains" in message[0]
    assert re.search(r"first (delta_c|diag \w+|state \w+\[\d+\]) at sample \d+ \(t = "
                     r"[0-9.]+ s\): target -?[0-9.e+-]+, host -?[0-9.e+-]+, \|diff\|",
                     message[0]), message[0]
    assert not re.search(r"\bexpf?\b|newlib|libm", message[0])  # no blame of the libm
    report = json.loads((tmp_path / "t" / "report.json").read_text())
    worst = report["pil_worst"]
    assert worst["diff"] > 10 * worst["tolerance"] and report["pil_entries_beyond"] > 10


@pytest.mark.slow
@pytest.mark.parametrize("design, precision, overrides", [
    ("pendulum", "double", ()), ("roll_rate", "float", ()), ("roll_rate", "double", ()),
    ("r50_pitch", "float", ("--set", "magnitude_limit=0.0855"))])
def test_the_default_pil_of_every_committed_design_passes(design, precision, overrides,
                                                          tmp_path):
    """(R-50 float and double: the fixtures above.) R-50 with its limit just below the
    nominal peak: the near-zero hedge that nacgen 0.2 scored at 838 eps of its own range."""
    _require_tools()
    result = run_cli("target", design_path(design), "--precision", precision, "--json",
                     "--out", tmp_path / "t", *overrides)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["pil_within_bound"] and report["pil_first_beyond"] is None
    assert report["pil_worst"]["eps_of_scale"] < report["pil_bound_eps"] / 8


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


#: Entry names of :func:`_recording`'s outputs (a two-entry diagnostic, the status word last).
NAMES = ["delta_c", "diag v", "diag status", "state a[0]", "state a[1]", "state b[0]"]


def test_entry_names_follow_the_layouts(r50):
    names = pil.entry_names(r50.step.state_layout)
    assert names[:3] == ["delta_c", "diag v", "diag v_rm"] and "diag status" in names
    first = 1 + len(DIAGNOSTICS)  # delta_c, then the diagnostics, then the state
    assert names[first:first + 3] == ["state x_rm[0]", "state x_rm[1]", "state x_rm[2]"]
    assert "state W[10]" in names and names[-1] == "state delta_c_hat[0]"
    assert len(names) == 1 + r50.step.function.numel_out(2) + r50.step.state_layout.size


def test_compare_states_bits_and_epsilons_and_names_the_entry_beyond_its_tolerance():
    rec = _recording()
    rec = dataclasses.replace(rec, **{k: getattr(rec, k).astype(np.float32).astype(float)
                                      for k in pil.OUTPUTS})
    rec = dataclasses.replace(rec, diag=np.column_stack([rec.diag[:, 0], [0.0, 4.0, 0, 4]]))
    scales = np.max(np.abs(pil.entries(rec)), axis=0)
    same = pil.compare(_run_of(rec), rec, "float", scales, NAMES)
    assert same["bit_identical"] and same["first_differing_sample"] is None
    assert same["within_tolerance"] and same["worst"] is None
    eps, rho = float(np.finfo(np.float32).eps), pil.tolerance_ulps(4)
    assert rho == 4.0  # 2 ulps, sqrt(4 samples)
    run = _run_of(rec)
    run.state[2, 1] += np.float32(3 * eps * scales[4])  # 3 eps of its scale: within
    within = pil.compare(run, rec, "float", scales, NAMES)
    assert not within["bit_identical"] and within["first_differing_sample"] == 2
    assert within["within_tolerance"] and within["first_beyond"] is None
    assert within["max_eps_of_scale"]["state"] == pytest.approx(3, rel=0.1)
    assert within["worst"]["entry"] == "state a[1]" and within["worst"]["sample"] == 2
    run.state[3, 2] += np.float32(100 * eps * scales[5])  # 100 eps: beyond
    beyond = pil.compare(run, rec, "float", scales, NAMES)
    assert not beyond["within_tolerance"] and beyond["samples_beyond"] == 1
    first = beyond["first_beyond"]
    assert (first["entry"], first["sample"]) == ("state b[0]", 3)
    assert first["target"] == float(run.state[3, 2]) and first["host"] == rec.state[3, 2]
    assert first["diff"] > first["tolerance"] == pytest.approx(
        rho * eps * (scales[5] + abs(rec.state[3, 2])))
    assert pil.describe(first, 0.01).startswith("state b[0] at sample 3 (t = 0.03 s): target ")
    assert beyond["max_eps_of_scale"]["delta_c"] == 0.0


def test_a_non_finite_target_value_is_beyond_any_tolerance():
    rec = _recording()
    rec = dataclasses.replace(rec, diag=np.column_stack([rec.diag[:, 0], [0.0, 4.0, 0, 4]]))
    scales = np.max(np.abs(pil.entries(rec)), axis=0) * 1e6
    for bad in (np.nan, np.inf):
        run = _run_of(rec, np.float64)
        run.state[1, 0] = bad
        result = pil.compare(run, rec, "double", scales, NAMES)
        assert not result["within_tolerance"]
        assert (result["first_beyond"]["entry"], result["first_beyond"]["sample"]) == (
            "state a[0]", 1)


def test_the_status_word_is_compared_exactly():
    rec = _recording()
    rec = dataclasses.replace(rec, diag=np.column_stack([rec.diag[:, 0], [0.0, 4.0, 0, 4]]))
    scales = np.max(np.abs(pil.entries(rec)), axis=0) + 1e6  # a scale would hide it
    run = _run_of(rec, np.float64)
    run.diag[2, 1] = 4.0  # ACTUATOR_LIMITED on the target only
    result = pil.compare(run, rec, "double", scales, NAMES)
    assert result["first_beyond"]["entry"] == "diag status"
    assert result["first_beyond"]["tolerance"] == 0.0


def test_a_near_zero_diagnostic_is_judged_against_its_operands(r50, compiled):
    """R-50 with its magnitude limit 0.5 % below the nominal run's peak command: the hedge
    v_h is 0 but at a few samples, where it is a difference of two pseudo-controls of about
    3. A one-ulp difference of those (what a libm's exp makes) is about 900 eps of v_h's own
    range (nacgen 0.2's measure failed the design at 838), but within the tolerance of the
    operand scale; a difference a thousand times larger is beyond it, naming v_h."""
    nominal = dataclasses.replace(r50.scenario("nominal"), duration=12.0)
    _, summary = pipeline.simulate(r50, nominal, compiled)
    peak = summary["max_abs_delta_c"]  # 0.0866 rad
    design = pipeline.with_overrides(r50, {"magnitude_limit": 0.995 * peak})
    rec = pil.record(design, compiled, dataclasses.replace(design.scenario("nominal"),
                                                           duration=12.0))
    names = pil.entry_names(design.step.state_layout)
    scales = pil.operand_scales(design.step.function, rec)
    i_vh = names.index("diag v_h")
    hedged = np.flatnonzero(rec.diag[:, 4] != 0)
    assert 0 < hedged.size < rec.samples // 20  # almost always 0
    # its scale is that of the pseudo-controls it is the difference of, not its own range
    assert np.max(np.abs(rec.diag[:, 4])) < 0.01 < 1.0 < scales[i_vh]
    run = pil.PilRun(rec.output("delta_c"), rec.diag.copy(), rec.state.copy(), (0, 0, 0),
                     (1, 0), None)
    ulp = np.spacing(np.abs(rec.diag[hedged, 0]))  # one ulp of v at those samples
    run.diag[hedged, 4] += ulp
    own_range = np.max(ulp) / (np.finfo(float).eps * np.max(np.abs(rec.diag[:, 4])))
    assert own_range > 100  # what nacgen 0.2 scored against its bound of 16
    result = pil.compare(run, rec, "double", scales, names)
    assert result["within_tolerance"], result["first_beyond"]
    assert result["worst"]["entry"] == "diag v_h" and result["worst"]["eps_of_scale"] < 2
    run.diag[hedged, 4] += 1000 * ulp
    result = pil.compare(run, rec, "double", scales, names)
    assert result["first_beyond"]["entry"] == "diag v_h"
    assert result["first_beyond"]["sample"] == hedged[0]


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


def test_the_report_reads_every_key_it_shows_from_the_target_folder(m4f_float):
    """``nacgen report --target DIR``: report.json read back as printed, and every key the
    report's target section shows is in it (none shown as missing)."""
    from nacgen.report.evidence import read_target
    from nacgen.report.target import ROWS

    printed, out = m4f_float
    found = read_target(out)
    assert found == printed
    assert [key for _, key in ROWS if key not in found] == []
