"""The command line: check, simulate --json, and one-line errors with nothing left behind."""

import json
import os
import shutil
import subprocess
import sys

import pytest

from nacgen import pipeline
from tests.conftest import R50, ROOT, write_design


def run(*args, env=None):
    return subprocess.run([sys.executable, "-m", "nacgen.cli", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, env=env, check=False)


def assert_one_line_error(proc, match: str):
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("nacgen: error: ")
    assert match in lines[0]
    assert "Traceback" not in proc.stderr


def test_check_passes_on_committed_tree():
    proc = run("check", R50)
    assert proc.returncode == 0, proc.stderr


def test_check_fails_naming_altered_file(r50, tmp_path):
    out = tmp_path / "gen"
    shutil.copytree(pipeline.generated_dir(r50), out)
    record = out / "design_record.json"
    record.write_text(record.read_text().replace('"n1": 6', '"n1": 7'))
    proc = run("check", R50, "--out", out)
    assert proc.returncode == 1
    assert str(record) in proc.stderr


def test_simulate_json_keys():
    proc = run("simulate", R50, "--scenario", "nominal", "--json", "--duration", "2")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    for key in ("scenario", "backend", "rms_error_deg", "max_error_deg", "rms_command_error_deg",
                "max_abs_delta_c", "max_abs_W", "max_abs_V", "finite", "steps", "wall_s"):
        assert key in summary
    assert summary["backend"] == "compiled" and summary["steps"] == 200
    assert summary["finite"] is True


@pytest.mark.parametrize("replace,extra,match", [
    ({}, "\nbogus = 1\n", "unknown key(s) bogus"),
    ({"observer_poles": "[-30.0, 40.0]"}, "", "is not in the open left half plane"),
    ({"relative_degree": "4"}, "", "target.a must have r=4"),
    ({"name": "'not an identifier'"}, "", "name must be a C identifier"),
])
def test_bad_design_one_line_error_no_files(tmp_path, replace, extra, match):
    path = write_design(tmp_path, replace, extra)
    out = tmp_path / "gen"
    proc = run("generate", path, "--out", out)
    assert_one_line_error(proc, match)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["design"]


def test_unreadable_design():
    assert_one_line_error(run("check", "no/such/design.toml"), "cannot read design file")


def test_compiler_failure_one_line(tmp_path):
    env = {**os.environ, "CC": "false", "NACGEN_BUILD_DIR": str(tmp_path)}
    proc = run("simulate", R50, "--duration", "0.1", env=env)
    assert_one_line_error(proc, "C compiler on r50_pitch_step.c failed")
    assert list(tmp_path.iterdir()) == []


def test_missing_compiler_one_line(tmp_path):
    env = {**os.environ, "CC": "no-such-cc", "NACGEN_BUILD_DIR": str(tmp_path)}
    assert_one_line_error(run("simulate", R50, "--duration", "0.1", env=env),
                          "C compiler 'no-such-cc' not found")


def test_stale_generated_files_refused(r50, tmp_path):
    out = tmp_path / "gen"
    shutil.copytree(pipeline.generated_dir(r50), out)
    (out / f"{r50.step.name}.c").write_text("/* stale */\n")
    assert_one_line_error(run("simulate", R50, "--out", out), "stale")


def test_unwritable_output_folder(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert_one_line_error(run("generate", R50, "--out", blocker / "gen"), "cannot write")
