"""The FMUs of ``nacgen fmu``, checked by a real importer: FMPy validates them, a fixed-step
master over FMPy's low-level API (``tests/fmi_master.py``) closes the loop of the controller
FMU and the plant FMU and compares it with ``NAME_sim`` (bit for bit: the same C), and the
FMI behaviour (steps, states, errors, tokens) is checked call by call; a small C master
(``tests/fmu_check.c``) runs every FMI function under ASan/UBSan and valgrind.

The whole library of every design, the float FMUs and the sanitizers are ``slow``; R-50's
FMUs of both versions are built once per session (:func:`fmus`) for the others."""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from nacgen import fmi, pipeline
from nacgen.codegen.interface import RUN_SETTINGS_FIELDS
from nacgen.controller.guard import INPUT_BOUND, parameter_violation
from nacgen.controller.status import Status
from nacgen.controller.step import DIAGNOSTICS, STATUS_INDEX
from nacgen.fmi.variables import DERIVED_SETTINGS, NORMED_SEGMENTS, smallest_positive
from nacgen.native.toolchain import HARDENED_FLAGS, compile_c
from nacgen.simulation.setup import run_setup
from nacgen.verify import hardening, oracle
from tests.fmi_master import ERROR, WARNING, FMICallException, Slave, closed_loop
from tests.helpers import DESIGNS, assert_one_line_error, prepared, run_cli

VERSIONS = fmi.FMI_VERSIONS
CHECK_MASTER = Path(__file__).with_name("fmu_check.c")
FIELDS = ("y", "delta_c", "delta_applied", "diag", "w_norm", "v_norm")


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """``fmus(design, kind, version, precision)``: the path of that FMU, built once."""
    folder = tmp_path_factory.mktemp("fmus")
    built: dict[tuple, Path] = {}

    def get(design, kind: str = "controller", version: int = 2, precision: str = "double"):
        key = (design.spec.name, kind, version, precision)
        if key not in built:
            unit = pipeline.fmu(design, kind, version, precision)
            built[key] = fmi.write(unit, folder / f"{unit.identifier}-fmi{version}-"
                                   f"{precision}.fmu")
        return built[key]

    return get


def sim_runs(design, drivers, scenarios):
    """The RunSetups of ``scenarios`` and NAME_sim's histories of them."""
    runs = [run_setup(design.spec, design.plant, design.step, s) for s in scenarios]
    return runs, pipeline.c_runner(design, drivers).run_setups(runs)


def fmu_loop(design, fmus, run, version: int, precision: str = "double"):
    """``run`` in the closed loop of the design's controller and plant FMUs."""
    controller = Slave(fmus(design, "controller", version, precision), "controller")
    plant = Slave(fmus(design, "plant", version, precision), "plant")
    delay = design.plant.input_delay if run.scenario.input_delay is None \
        else run.scenario.input_delay
    try:
        return closed_loop(controller, plant, run, design.spec.sample_time, delay, DIAGNOSTICS,
                           design.step.param_layout.names, design.plant.parameter_names,
                           design.plant.state_names,
                           np.float32 if precision == "float" else np.float64)
    finally:
        controller.free()
        plant.free()


def max_difference(loop, history) -> float:
    """The largest difference of any history between the FMU loop and NAME_sim."""
    return max(float(np.max(np.abs(getattr(loop, f) - getattr(history, f)), initial=0.0))
               for f in FIELDS)


def started(design, fmus, kind="controller", version=2, values=None, name="instance"):
    slave = Slave(fmus(design, kind, version), name)
    slave.start(values)
    return slave


def raises_error(slave: Slave, call, *args, match: str) -> None:
    """``call`` fails with fmiError, and the FMU logged why."""
    before = len(slave.errors())
    with pytest.raises(FMICallException) as info:
        call(*args)
    assert info.value.status == ERROR
    new = slave.errors()[before:]
    assert new and match in new[-1], new


# ---------------------------------------------------------------------------- the description


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("kind", fmi.KINDS)
def test_fmpy_validation_reports_nothing(r50, fmus, kind, version):
    assert validate_fmu(str(fmus(r50, kind, version))) == []


def test_controller_variables_follow_the_step_and_the_guard(r50, fmus):
    md = read_model_description(str(fmus(r50, "controller", 3)))
    var = {v.name: v for v in md.modelVariables}
    step = r50.step
    params = [v for v in md.modelVariables if v.causality == "parameter"
              and v.name != "sample_time"]
    assert [v.name for v in params] == list(step.param_layout.names)
    assert [float(v.start) for v in params] == list(step.default_params)
    assert all(v.variability == "tunable" for v in params)
    for v in params:  # the declared range is the documented one (oracle), the guard's
        low, high = float(v.min), float(v.max)
        documented = oracle.parameter_range(v.name, r50.model.parameter_names)
        assert high == documented.hi and documented.hi_closed
        assert low == (documented.lo if documented.lo_closed else smallest_positive("double"))
        assert documented.accepts(low) and not documented.accepts(math.nextafter(low, -1e300))
        assert parameter_violation(v.name, low) is None and \
            parameter_violation(v.name, high) is None, v.name
        assert parameter_violation(v.name, math.nextafter(high, math.inf)) is not None
        assert parameter_violation(v.name, math.nextafter(low, -math.inf)) is not None
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert outputs == ["delta_c", *DIAGNOSTICS, *(f"{s}_norm" for s in NORMED_SEGMENTS)]
    assert var["status"].type == "Int32"
    assert all(str(int(b)) in var["status"].description for b in Status)
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    assert inputs == ["y", "ybar", "y_c"]  # R-50 measures q besides theta
    assert float(var["y"].max) == INPUT_BOUND and var["y"].unit == "rad" \
        and var["y"].displayUnit == "deg"
    ts = var["sample_time"]
    assert ts.variability == "fixed" and float(ts.start) == float(ts.min) == float(ts.max) \
        == r50.spec.sample_time == float(md.defaultExperiment.stepSize)
    assert md.coSimulation.canHandleVariableCommunicationStepSize is False
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert float(md.coSimulation.fixedInternalStepSize) == r50.spec.sample_time


def test_plant_variables_follow_the_plant_and_the_run_settings(r50, fmus):
    md = read_model_description(str(fmus(r50, "plant", 2)))
    var = {v.name: v for v in md.modelVariables}
    plant = r50.plant
    for name, value in zip(plant.parameter_names, plant.nominal_parameters, strict=True):
        assert var[name].variability == "tunable" and float(var[name].start) == value
    settings = [f for f, _, _ in RUN_SETTINGS_FIELDS if f not in DERIVED_SETTINGS]
    assert all(f in var for f in settings)
    assert var["input_delay"].variability == "fixed" and \
        float(var["input_delay"].start) == plant.input_delay
    assert [n for n in var if n.startswith("x0_")] == [f"x0_{s}" for s in plant.state_names]
    assert [v.name for v in md.modelVariables if v.causality == "output"] == \
        ["y", "ybar", "delta_applied"]
    assert float(var["magnitude_limit"].start) == r50.spec.actuator.magnitude_limit


# ---------------------------------------------------------------------------- the closed loop


def awkward_run(design):
    """A short run through every path of the plant's side: a fractional delay, an unmodelled
    actuator, input gain and disturbance, an initial state, noise, tight limits."""
    nominal = design.scenario("nominal")
    noise = design.scenario("noise-1").noise
    scenario = dataclasses.replace(
        nominal, name="awkward", duration=3.0, input_delay=0.0337, actuator_bandwidth=60.0,
        actuator_damping=0.6, input_gain=0.9, input_disturbance=0.002, noise=noise,
        actuator=(0.2, 2.0), initial_state=tuple(0.01 * (i + 1)
                                                 for i in range(design.plant.n)))
    return scenario


@pytest.mark.parametrize("version", VERSIONS)
def test_closed_loop_of_the_two_fmus_is_name_sim(r50, r50_drivers, fmus, version):
    scenarios = [r50.scenario("nominal"), awkward_run(r50)]
    runs, histories = sim_runs(r50, r50_drivers, scenarios)
    assert runs[1].delay_fraction > 0 and runs[1].actuator_bandwidth > 0
    for run, history in zip(runs, histories, strict=True):
        loop = fmu_loop(r50, fmus, run, version)
        assert max_difference(loop, history) == 0.0, run.scenario.name


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_every_library_run_of_the_fmus_is_name_sim(name, fresh, fmus):
    """Every scenario, network on and off: the FMU loop equals NAME_sim. Each scenario runs
    in both versions, the network on in one and off in the other (alternating), so that
    every run is made once (FMI 2 and 3 run the same model C: the wrappers differ)."""
    design = prepared(name)
    for kind in fmi.KINDS:
        for version in VERSIONS:
            assert validate_fmu(str(fmus(design, kind, version))) == []
    scenarios = [design.scenario(s, nn=nn) for s in design.scenarios for nn in (True, False)]
    runs, histories = sim_runs(design, fresh.drivers(design), scenarios)
    worst = {}
    for i, (run, history) in enumerate(zip(runs, histories, strict=True)):
        version = VERSIONS[(i + i // 2) % 2]
        worst[(version, run.scenario.name, run.scenario.nn)] = max_difference(
            fmu_loop(design, fmus, run, version), history)
    assert {v for v, _, _ in worst} == set(VERSIONS)
    assert {(s, nn) for _, s, nn in worst} == {(s, nn) for s in design.scenarios
                                               for nn in (True, False)}
    assert max(worst.values()) <= 1e-12, {k: v for k, v in worst.items() if v > 1e-12}


@pytest.mark.slow
def test_float_fmus_are_the_float_drivers_and_track_the_double_ones(r50, fmus):
    scenario = r50.scenario("nominal")
    (run,), (float_sim,) = sim_runs(r50, pipeline.fresh_drivers(r50, "float"), [scenario])
    loop = fmu_loop(r50, fmus, run, 3, "float")
    assert max_difference(loop, float_sim) == 0.0
    (_,), (double_sim,) = sim_runs(r50, pipeline.fresh_drivers(r50, "double"), [scenario])
    deviation = float(np.max(np.abs(loop.delta_c - double_sim.delta_c)))
    assert 0.0 < deviation <= 1e-4  # test_precision's DELTA_C_BOUND of the float backend
    assert validate_fmu(str(fmus(r50, "controller", 3, "float"))) == []


# ---------------------------------------------------------------------------- FMI behaviour


@pytest.mark.parametrize("kind", fmi.KINDS)
def test_a_do_step_of_k_samples_runs_k_steps(r50, fmus, kind):
    inputs = {"y_c": 0.05, "y": 0.01} if kind == "controller" else {"delta_c": 0.02}
    out = ("delta_c", "v_ad", "W_norm") if kind == "controller" else ("y", "ybar")
    one, five = (started(r50, fmus, kind, 3, name=n) for n in ("one", "five"))
    for slave in (one, five):
        slave.set(inputs)
    for k in range(4):
        for j in range(5):
            one.step((5 * k + j) * 0.01, 0.01)
        five.step(5 * k * 0.01, 0.05)
        assert one.get(out) == five.get(out)
    assert one.serialize(one.get_state()) == five.serialize(five.get_state())


@pytest.mark.parametrize("version", VERSIONS)
def test_wrong_steps_and_wrong_states_are_errors_with_a_message(r50, fmus, version):
    ts = r50.spec.sample_time
    c = Slave(fmus(r50, "controller", version), "c")
    c.instantiate()
    raises_error(c, c.step, 0.0, ts, match="called in Instantiated")
    c.reset()
    c.start({"y_c": 0.1})
    raises_error(c, c.step, 0.0, 1.5 * ts, match="not a whole number of sample times")
    raises_error(c, c.step, 0.0, ts, match="called in the error state")
    c.reset()
    c.start()
    raises_error(c, c.step, ts, ts, match="is not the FMU's time")
    c.reset()
    c.start()
    raises_error(c, c.set, {"delta_c": 1.0}, match="delta_c is an output")
    c.reset()
    c.enter_initialization()
    c.set({"sample_time": ts})  # its own value: accepted
    raises_error(c, c.set, {"sample_time": 2 * ts}, match="fixed at 0.01 by the generated code")
    c.reset()
    c.start()
    c.step(0.0, 2 * ts)
    c.terminate()
    raises_error(c, c.step, 2 * ts, ts, match="called in Terminated")
    plant = Slave(fmus(r50, "plant", version), "p")
    plant.start()
    raises_error(plant, plant.set, {"input_delay": 0.06}, match="fixed parameter")
    plant.reset()
    plant.enter_initialization()
    plant.set({"input_delay": 100.0})
    raises_error(plant, plant.fmu.exitInitializationMode, match="longer than the plant's delay")
    for slave in (c, plant):
        slave.free()


@pytest.mark.parametrize("version", VERSIONS)
def test_a_wrong_token_instantiates_nothing_and_says_why(r50, fmus, version):
    slave = Slave(fmus(r50, "controller", version), token="{not-this-fmu}")
    with pytest.raises(Exception, match="instantiate"):
        slave.instantiate()
    assert slave.errors() and "instantiation token {not-this-fmu} is not this FMU's" in \
        slave.errors()[0]


@pytest.mark.parametrize("version", VERSIONS)
def test_nan_and_inf_inputs_go_through_the_guard(r50, fmus, compiled, version):
    """A bad sample warns and sets the status bit; the run equals the ctypes backend's."""
    step = r50.step
    c = started(r50, fmus, "controller", version)
    compiled.reset(step.initial_state(0.0))
    compiled.set_params(step.default_params)
    bad = {5: ("y", math.nan), 6: ("y_c", math.inf), 7: ("ybar", -math.inf)}
    for k in range(12):
        inputs = {"y": 0.001 * k, "ybar": 0.0, "y_c": 0.1}
        if k in bad:
            inputs[bad[k][0]] = bad[k][1]
        c.set(inputs)
        status = c.step(k * 0.01, 0.01)
        delta, diag = compiled.advance(inputs["y"], [inputs["ybar"]], inputs["y_c"])
        assert c.get(("delta_c",)) == [delta]
        assert c.get_int(("status",)) == [int(diag[STATUS_INDEX])]
        assert (status == WARNING) == (k in bad)
        assert bool(int(diag[STATUS_INDEX]) & Status.INPUT_REJECTED) == (k in bad)
    warnings = c.warnings()
    assert len(warnings) == len(bad)
    assert all(Status.INPUT_REJECTED.meaning in w for w in warnings)
    c.set({"gamma_w": math.nan})
    assert c.step(12 * 0.01, 0.01) == WARNING and c.get_int(("status",)) == [1]
    c.free()


def test_two_instances_in_one_process_are_independent(r50, fmus):
    a, b = (started(r50, fmus, "controller", 2, name=n) for n in ("a", "b"))
    alone = started(r50, fmus, "controller", 2, name="alone")
    for k in range(30):
        a.set({"y_c": 0.1, "y": 0.002 * k})
        b.set({"y_c": -0.3, "y": -0.01 * k, "gamma_w": 2.0})
        alone.set({"y_c": 0.1, "y": 0.002 * k})
        for slave in (a, b, alone):
            slave.step(k * 0.01, 0.01)
        assert a.get(("delta_c", "v_ad")) == alone.get(("delta_c", "v_ad"))
    assert a.get(("delta_c",)) != b.get(("delta_c",))
    for slave in (a, b, alone):
        slave.free()


@pytest.mark.parametrize("kind", fmi.KINDS)
def test_reset_returns_to_the_start(r50, fmus, kind):
    """After a run with a parameter changed, reset: the defaults and the start again."""
    inputs, changed = ({"y_c": 0.05, "y": 0.01}, {"gamma_w": 0.3}) if kind == "controller" \
        else ({"delta_c": 0.02}, {"M_q": -5.0})
    out = ("delta_c", "W_norm") if kind == "controller" else ("y", "delta_applied")

    def run(slave, extra):
        slave.start()
        slave.set({**inputs, **extra})
        for k in range(20):
            slave.step(k * 0.01, 0.01)
        return slave.get(out)

    new, used = Slave(fmus(r50, kind, 3), "new"), Slave(fmus(r50, kind, 3), "used")
    reference = run(new, {})
    assert run(used, changed) != reference
    used.reset()
    assert run(used, {}) == reference
    for slave in (new, used):
        slave.free()


@pytest.mark.parametrize("version", VERSIONS)
def test_a_saved_or_serialized_state_continues_bit_for_bit(r50, r50_drivers, fmus, version):
    scenario = dataclasses.replace(r50.scenario("noise"), duration=1.0)
    (run,), _ = sim_runs(r50, r50_drivers, [scenario])
    controller = Slave(fmus(r50, "controller", version), "c")
    plant = Slave(fmus(r50, "plant", version), "p")
    names = ("delta_c", "v_ad", "W_norm", "V_norm")

    def advance(k0, k1):
        out = []
        for k in range(k0, k1):
            y = plant.get(("y", "ybar"))
            controller.set({"y": y[0] + run.noise[k, 0], "ybar": y[1] + run.noise[k, 1],
                            "y_c": run.y_c[k]})
            controller.step(k * 0.01, 0.01)
            plant.set({"delta_c": controller.get(("delta_c",))[0]})
            plant.step(k * 0.01, 0.01)
            out.append(controller.get(names) + plant.get(("y", "delta_applied")))
        return out

    plant.start()
    controller.start({"y": 0.0})
    advance(0, 40)
    saved = [s.get_state() for s in (controller, plant)]
    data = [s.serialize(state) for s, state in zip((controller, plant), saved, strict=True)]
    reference = advance(40, 100)
    for s, state in zip((controller, plant), saved, strict=True):
        s.set_state(state)
    assert advance(40, 100) == reference
    fresh = (Slave(fmus(r50, "controller", version), "c2"), Slave(fmus(r50, "plant", version),
                                                                   "p2"))
    for s, blob in zip(fresh, data, strict=True):
        s.instantiate()
        s.set_state(s.deserialize(blob))
    controller, plant = fresh
    assert advance(40, 100) == reference
    raises_error(controller, controller.deserialize, data[1], match="serialized state")
    for s in fresh:
        s.free()


def test_a_tunable_parameter_changed_mid_run_is_the_ctypes_backend(r50, fmus, compiled,
                                                                     r50_drivers):
    (run,), (history,) = sim_runs(r50, r50_drivers, [dataclasses.replace(
        r50.scenario("limits-hedged"), duration=4.0)])
    step, names = r50.step, r50.step.param_layout.names
    c = started(r50, fmus, "controller", 3, {"y": float(history.y[0])})
    compiled.reset(run.state0)
    params = run.params.copy()
    c.set(dict(zip(names, params, strict=True)))
    compiled.set_params(params)
    changes = {150: {"gamma_w": 0.5, "k": 1.0}, 250: {"magnitude_limit": 0.04, "nn_enabled": 0.0}}
    for k in range(run.steps):
        if k in changes:
            c.set(changes[k])
            for name, value in changes[k].items():
                params[step.param_layout.slices()[name]] = value
            compiled.set_params(params)
        inputs = {"y": float(history.y[k]), "ybar": 0.0, "y_c": float(run.y_c[k])}
        c.set(inputs)
        c.step(k * 0.01, 0.01)
        delta, diag = compiled.advance(inputs["y"], [0.0], inputs["y_c"])
        assert c.get(("delta_c", "v_ad", "delta_c_hat")) == \
            [delta, diag[DIAGNOSTICS.index("v_ad")], diag[DIAGNOSTICS.index("delta_c_hat")]]
    assert abs(c.get(("delta_c_hat",))[0]) <= 0.04
    c.free()


# ---------------------------------------------------------------------------- the archive


@pytest.mark.slow
def test_the_same_design_gives_the_same_bytes_and_another_another_token(r50, fmus, tmp_path,
                                                                          monkeypatch):
    first = Path(fmus(r50, "controller", 2)).read_bytes()
    monkeypatch.setenv("NACGEN_BUILD_DIR", str(tmp_path / "other-build"))
    again = pipeline.fmu(r50, "controller", 2)
    assert again.archive == first
    with zipfile.ZipFile(fmi.write(again, tmp_path / "a.fmu")) as zf:
        assert {i.date_time for i in zf.infolist()} == {(1980, 1, 1, 0, 0, 0)}
        names = zf.namelist()
        assert f"binaries/{again.platform}/r50_pitch.so" in names
        assert {"sources/r50_pitch_step.c", "sources/fmu_fmi2.c",
                "sources/fmi2Functions.h"} <= set(names)
        assert again.token in zf.read("modelDescription.xml").decode()
        assert again.token in zf.read("sources/fmu_model.h").decode()
    tuned = pipeline.fmu(pipeline.with_overrides(r50, {"gamma_w": 0.2}), "controller", 2)
    assert tuned.token != again.token
    assert again.summary()["sha256"] != tuned.summary()["sha256"]


def test_cli_writes_both_fmus_and_refuses_bad_input(r50, fmus, fresh, tmp_path):
    design = fresh.design_file("r50_pitch")
    out = tmp_path / "out" / "r50.fmu"
    result = run_cli("fmu", design, "--fmi", "3", "--plant", "--out", out, "--json")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert [f["kind"] for f in report["fmus"]] == ["controller", "plant"]
    assert [Path(f["path"]).name for f in report["fmus"]] == ["r50.fmu", "r50_plant.fmu"]
    assert report["fmus"][0]["inputs"] == ["y", "ybar", "y_c"] and report["build_s"] > 0
    for f, kind in zip(report["fmus"], fmi.KINDS, strict=True):
        assert f["fmi_version"] == "3.0"  # the session's build of the same design and version:
        assert Path(f["path"]).read_bytes() == fmus(r50, kind, 3).read_bytes()
    assert_one_line_error(run_cli("fmu", design, "--out", tmp_path / "x.zip"), "ends in .fmu")
    assert not (tmp_path / "x.zip").exists()
    assert run_cli("fmu", design, "--fmi", "4").returncode == 2


# ---------------------------------------------------------------------------- sanitizers


def _check_master(fmu: Path, folder: Path, flags, cc: str = "gcc") -> Path:
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(folder)
    sources = sorted((folder / "sources").glob("*.c"))
    version = 2 if (folder / "sources" / "fmu_fmi2.c").exists() else 3
    return compile_c([*sources, CHECK_MASTER], folder / "check",
                     (*HARDENED_FLAGS, *flags, f"-DFMI_VERSION={version}",
                      f"-I{folder / 'sources'}"), "the FMU check master", cc=cc)


def _passed(proc: subprocess.CompletedProcess) -> None:
    failed = [ln for ln in proc.stdout.splitlines() if ln.startswith("FAIL")]
    assert proc.returncode == 0 and not failed, proc.stdout[-2000:] + proc.stderr[-3000:]
    summary = proc.stdout.strip().splitlines()[-1]
    assert summary.startswith("failures 0 errors_logged ") and "errors_logged 0" not in summary


@pytest.mark.slow
@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("kind", fmi.KINDS)
def test_every_fmi_function_is_clean_under_asan_and_ubsan(r50, fmus, tmp_path, kind, version):
    if shutil.which("gcc") is None:
        pytest.skip("gcc is not installed")
    exe = _check_master(fmus(r50, kind, version), tmp_path, hardening.sanitizer_flags())
    env = {**hardening.sanitizer_env([]), "ASAN_OPTIONS": "detect_leaks=1"}
    proc = subprocess.run([str(exe)], env=env, capture_output=True, text=True, timeout=300,
                          check=False)
    assert hardening.sanitizer_reports(proc.stderr) == [], proc.stderr[-3000:]
    _passed(proc)


@pytest.mark.slow
@pytest.mark.parametrize("kind", fmi.KINDS)
def test_every_fmi_function_is_clean_under_valgrind_and_clang(r50, fmus, tmp_path, kind):
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed (CI installs it)")
    exe = _check_master(fmus(r50, kind, 2), tmp_path / "gcc", ("-O2",))
    proc = subprocess.run(["valgrind", "--error-exitcode=9", "--leak-check=full",
                           "--errors-for-leak-kinds=all", str(exe)], capture_output=True,
                          text=True, timeout=600, check=False)
    assert "ERROR SUMMARY: 0 errors from 0 contexts" in proc.stderr, proc.stderr[-3000:]
    assert "no leaks are possible" in proc.stderr
    _passed(proc)
    if shutil.which("clang") is not None:
        _passed(subprocess.run([str(_check_master(fmus(r50, kind, 3), tmp_path / "clang",
                                                  ("-O2",), cc="clang"))],
                               capture_output=True, text=True, timeout=300, check=False))
