"""The command line: check, simulate --json, and one-line errors with nothing left behind.

Commands run in-process (``cli.main``); one smoke test runs the installed entry point in a
child process.
"""

import argparse
import json
import shutil

import pytest

from nacgen import arguments, cli, pipeline
from nacgen.errors import NacgenError
from tests.helpers import R50, assert_one_line_error, run_cli, run_cli_process, write_design


def test_entry_point_runs_in_a_process(fresh):
    proc = run_cli_process("simulate", fresh.design_file("r50_pitch"), "--duration", "0.5",
                           "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["steps"] == 50


def test_check_passes_on_committed_tree():
    """The command's success path (whether every design's files are current is
    test_codegen.py::test_committed_files_are_current, with a diff)."""
    result = run_cli("check", R50)
    assert result.returncode == 0, result.stderr
    assert "up to date" in result.stdout


def test_an_unknown_backend_is_a_clear_error(r50):
    with pytest.raises(NacgenError, match="unknown backend 'fast'"):
        pipeline.backend(r50, "fast")


def test_an_unknown_name_of_a_table_is_one_error_listing_the_known_ones():
    """Backends and MCUs are checked by one helper (nacgen.choices.one_of)."""
    from nacgen.choices import BACKENDS, check_kind, one_of
    from nacgen.errors import BuildError
    from nacgen.target.mcu import MCUS, mcu

    assert one_of("symbolic", BACKENDS, "backend") == "symbolic"
    assert mcu("cortex-m4f") is MCUS["cortex-m4f"]
    with pytest.raises(BuildError, match=f"unknown MCU 'z80' \\({', '.join(MCUS)}\\)$"):
        mcu("z80")
    with pytest.raises(NacgenError, match=r"unknown backend 'fast' \(compiled or symbolic\)$"):
        check_kind("fast")


def test_check_fails_naming_altered_file(r50, fresh, tmp_path):
    out = tmp_path / "gen"
    shutil.copytree(fresh.generated(r50.spec.name), out)
    record = out / "design_record.json"
    record.write_text(record.read_text().replace('"n1": 6', '"n1": 7'))
    result = run_cli("check", R50, "--out", out)
    assert result.returncode == 1
    assert str(record) in result.stderr


def test_simulate_json_keys(fresh):
    result = run_cli("simulate", fresh.design_file("r50_pitch"), "--scenario", "nominal",
                     "--json", "--duration", "2")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    for key in ("scenario", "backend", "rms_error", "max_error", "rms_command_error", "unit",
                "max_abs_delta_c", "max_abs_W", "max_abs_V", "finite", "steps", "wall_s"):
        assert key in summary
    assert summary["backend"] == "compiled" and summary["steps"] == 200
    assert summary["finite"] is True and summary["unit"] == "deg"
    # the deprecated 0.1 keys are aliases of the new ones for R-50 (degrees)
    assert summary["rms_error_deg"] == summary["rms_error"] > 0


@pytest.mark.parametrize("replace,extra,match", [
    ({}, "\nbogus = 1\n", "unknown key(s) bogus"),
    ({"observer_poles": "[-30.0, 40.0]"}, "", "is not in the open left half plane"),
    ({"relative_degree": "4"}, "", "target.a has 3 entries, but relative_degree = 4 needs 4"),
    ({"name": "'not an identifier'"}, "", "name must be a C identifier"),
])
def test_bad_design_one_line_error_no_files(tmp_path, replace, extra, match):
    path = write_design(tmp_path, replace, extra)
    out = tmp_path / "gen"
    result = run_cli("generate", path, "--out", out)
    assert_one_line_error(result, match)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["design"]


def test_unreadable_design():
    assert_one_line_error(run_cli("check", "no/such/design.toml"), "cannot read design file")


def test_compiler_failure_one_line(fresh, tmp_path, monkeypatch):
    monkeypatch.setenv("CC", "false")
    monkeypatch.setenv("NACGEN_BUILD_DIR", str(tmp_path))
    result = run_cli("simulate", fresh.design_file("r50_pitch"), "--duration", "0.1")
    assert_one_line_error(result, "C compiler on r50_pitch_step.c failed")
    # no library, no temporary file; the design's preparation (complete) is cached
    assert [p.name for p in tmp_path.iterdir()] == ["prepared"]


def test_missing_compiler_one_line(fresh, tmp_path, monkeypatch):
    monkeypatch.setenv("CC", "no-such-cc")
    monkeypatch.setenv("NACGEN_BUILD_DIR", str(tmp_path))
    assert_one_line_error(run_cli("simulate", fresh.design_file("r50_pitch"), "--duration",
                                  "0.1"),
                          "C compiler 'no-such-cc' not found")


def test_stale_generated_files_refused(r50, fresh, tmp_path):
    out = tmp_path / "gen"
    shutil.copytree(fresh.generated(r50.spec.name), out)
    (out / f"{r50.step.name}.c").write_text("/* stale */\n")
    assert_one_line_error(run_cli("simulate", R50, "--out", out), "stale")


def test_unwritable_output_folder(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert_one_line_error(run_cli("generate", R50, "--out", blocker / "gen"), "cannot write")


def test_default_design_comes_from_the_project_file(tmp_path, monkeypatch):
    from nacgen.cli import BUNDLED_DESIGN, default_design

    (tmp_path / "pyproject.toml").write_text('[tool.nacgen]\ndefault-design = "d/x.toml"\n')
    assert default_design(tmp_path) == (tmp_path / "d" / "x.toml", False)
    (tmp_path / "pyproject.toml").write_text("[project]\nname = 'other'\n")
    path, bundled = default_design(tmp_path)
    assert bundled and path.name == BUNDLED_DESIGN and path.is_file()


def test_without_a_bundled_example_the_error_says_name_a_design(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr("nacgen.cli.BUNDLED_DESIGN", "absent.toml")
    assert_one_line_error(run_cli("demo"), "name a design file")


#: Commands that read or write a design's generated folder (target, tune and fmu build from
#: a fresh generation of their own and read none).
GENERATED_COMMANDS = ("generate", "check", "simulate", "validate", "margin", "montecarlo",
                      "bench", "demo", "report")


@pytest.mark.parametrize("command", GENERATED_COMMANDS)
def test_every_command_reading_generated_code_takes_generated(command):
    args = cli.build_parser().parse_args([command, "d.toml", "--generated", "elsewhere/g"])
    assert args.generated == "elsewhere/g"


#: Commands that run a design (its step, its closed loop): each takes --set.
RUNNING_COMMANDS = ("simulate", "validate", "margin", "target", "montecarlo", "tune", "bench")


@pytest.mark.parametrize("command", RUNNING_COMMANDS)
def test_every_command_running_a_design_takes_set(command):
    extra = ("--budget", "1") if command == "tune" else ()
    args = cli.build_parser().parse_args([command, "d.toml", *extra, "--set", "gamma_w=0.5",
                                          "--set", "input_gain=2"])
    assert args.set == [("gamma_w", 0.5), ("input_gain", 2.0)]


def test_bench_set_is_checked_as_on_simulate(fresh):
    """bench applies --set (pipeline.with_overrides): a bad name is one line, before timing."""
    result = run_cli("bench", fresh.design_file("r50_pitch"), "--set", "gama_w=0.5")
    assert_one_line_error(result, "--set gama_w: no runtime parameter of that name")


def _out_help(command: str) -> str:
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return next(a.help for a in sub.choices[command]._actions if "--out" in a.option_strings)


@pytest.mark.parametrize("command", [c.name for c in arguments.COMMANDS
                                     if c.name not in ("generate", "check", "new", "bench")])
def test_out_names_the_results_of_every_command(command):
    """One meaning of --out: where the command writes its results (a folder, or the one
    file that is the result)."""
    kind = "results file" if command in ("tune", "fmu", "report") else "results folder"
    assert _out_help(command).startswith(f"{kind}: ")


def test_generate_and_check_out_is_the_deprecated_spelling_of_generated(fresh, tmp_path):
    out = tmp_path / "g"
    for command in ("generate", "check"):
        result = run_cli(command, fresh.design_file("r50_pitch"), "--out", out)
        assert result.returncode == 0, result.stderr
        assert f"nacgen: warning: {command} --out is deprecated" in result.stderr
        assert "use --generated" in result.stderr
    assert (out / "r50_pitch_step.c").is_file()
    result = run_cli("check", fresh.design_file("r50_pitch"), "--generated", out)
    assert result.returncode == 0 and "warning" not in result.stderr
    assert _out_help("generate").startswith("deprecated: --generated")


def test_montecarlo_and_demo_use_the_generated_folder_given(tmp_path):
    """A design file whose own generated folder does not exist: montecarlo runs on the one
    --generated names; demo generates into it."""
    design = write_design(tmp_path, {"scenario": '"nominal"\nduration = 0.5'})
    elsewhere = tmp_path / "elsewhere"
    assert run_cli("generate", design, "--generated", elsewhere).returncode == 0
    missing = run_cli("montecarlo", design, "--runs", 2, "--inline", "--quiet",
                      "--out", tmp_path / "mc0")
    assert_one_line_error(missing, "generated files are missing or stale")
    result = run_cli("montecarlo", design, "--runs", 2, "--inline", "--quiet", "--json",
                     "--out", tmp_path / "mc", "--generated", elsewhere)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["runs_computed"] == 2
    demo = run_cli("demo", design, "--out", tmp_path / "demo", "--generated", tmp_path / "g")
    assert demo.returncode == 0, demo.stderr
    assert (tmp_path / "g" / "r50_pitch_step.c").is_file()
    assert not (design.parent / "generated").exists()
