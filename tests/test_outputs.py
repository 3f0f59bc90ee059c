"""Outputs never destroy: every --out, --generated and --plot refuses a target nacgen did not
write (a file, a folder with other content, a folder of another kind of output) unless
--force, checks it before any expensive work, and one process at a time writes it."""

from __future__ import annotations

import importlib
import os
import shutil
import subprocess
import sys
import textwrap

import pytest

from nacgen import fileio, pipeline
from nacgen.errors import GenerationError
from tests.helpers import R50, ROOT, assert_one_line_error, run_cli

# nacgen.outputs is imported by the tests that call it; the others need only the CLI.
#: Any attempt to do the expensive work of a command fails the test loudly.
NOT_REACHED = "the expensive work began before the output was checked"


@pytest.fixture
def no_work(monkeypatch):
    """Every stage a command would start with raises :data:`NOT_REACHED`."""
    def refuse(*_args, **_kwargs):
        raise AssertionError(NOT_REACHED)
    from nacgen.margins import search
    from nacgen.target import report
    from nacgen.tune import parallel

    for owner, name in ((pipeline, "prepare"), (pipeline, "prepare_spec"),
                        (parallel, "evaluator"), (report, "target_report"),
                        (search, "margins")):
        monkeypatch.setattr(owner, name, refuse)


def _tree(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def test_tune_out_never_overwrites_a_file(tmp_path, no_work):
    module = tmp_path / "plant.py"
    module.write_text("def plant(): ...\n")
    for target in (module, tmp_path / "notes.txt"):
        target.write_text(target.read_text() if target.exists() else "mine\n")
        before = target.read_bytes()
        assert_one_line_error(run_cli("tune", R50, "--budget", 1, "--out", target),
                              "exists and nacgen did not write it")
        assert target.read_bytes() == before  # checked before the search (no_work)


@pytest.fixture
def r50_generated(fresh):
    """R-50's fresh generated folder, built before ``no_work`` stops every stage (run alone,
    the test would otherwise build it under ``no_work``)."""
    return fresh.generated("r50_pitch")


def test_validate_out_never_replaces_a_generated_folder(r50_generated, tmp_path, no_work):
    generated = tmp_path / "gen"
    shutil.copytree(r50_generated, generated)
    before = _tree(generated)
    assert_one_line_error(run_cli("validate", R50, "--out", generated, "--duration", 1),
                          "is a generated folder nacgen wrote, not a validation folder")
    assert _tree(generated) == before


@pytest.mark.parametrize("command", [
    ("validate", "--duration", 1), ("simulate", "--duration", 1, "--out"),
    ("target",)])
def test_results_outputs_refuse_a_file_and_a_folder_of_the_users(tmp_path, no_work, command):
    name, *rest = command
    flag = () if rest[-1:] == ["--out"] else ("--out",)
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.md").write_text("mine\n")
    a_file = tmp_path / "a-file"
    a_file.write_text("mine\n")
    for target, match in ((mine, "holds files nacgen did not write"),
                          (a_file, "exists and is not a folder")):
        assert_one_line_error(run_cli(name, R50, *rest, *flag, target), match)
    assert (mine / "notes.md").read_text() == a_file.read_text() == "mine\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file", "mine"]


def test_generate_refuses_a_results_folder(fresh, tmp_path):
    outputs = importlib.import_module("nacgen.outputs")
    results = tmp_path / "validation"
    fileio.write_folder(results, {"summary.json": "[]\n"}, outputs.VALIDATION)
    design = fresh.design_file("roll_rate")
    assert_one_line_error(run_cli("generate", design, "--generated", results),
                          "is a validation folder nacgen wrote, not a generated folder")
    assert (results / "summary.json").read_text() == "[]\n"
    done = run_cli("generate", design, "--generated", results, "--force")
    assert done.returncode == 0, done.stderr
    assert (results / "design_record.json").is_file()


def test_a_generated_folder_with_a_file_of_the_users_is_not_replaced(fresh, tmp_path):
    generated = tmp_path / "gen"
    shutil.copytree(fresh.generated("roll_rate"), generated)
    (generated / "my_notes.txt").write_text("mine\n")
    with pytest.raises(GenerationError, match="did not write there .*my_notes.txt"):
        pipeline.generate(pipeline.prepare(fresh.design_file("roll_rate")), generated)
    assert (generated / "my_notes.txt").read_text() == "mine\n"


def test_plot_replaces_its_own_figure_only(fresh, tmp_path):
    outputs = importlib.import_module("nacgen.outputs")
    design = fresh.design_file("roll_rate")
    figure = tmp_path / "run.png"
    for _ in range(2):  # a figure nacgen wrote is replaced without --force
        done = run_cli("simulate", design, "--duration", 0.2, "--plot", figure)
        assert done.returncode == 0, done.stderr
    assert outputs.written_png(figure)
    foreign = tmp_path / "photo.png"
    foreign.write_bytes(b"\x89PNG\r\n\x1a\n not nacgen's")
    assert_one_line_error(run_cli("simulate", design, "--duration", 0.2, "--plot", foreign),
                          "--plot")
    assert foreign.read_bytes().endswith(b"not nacgen's")


def test_margin_and_demo_add_figures_beside_what_is_there(tmp_path, no_work):
    outputs = importlib.import_module("nacgen.outputs")
    folder = tmp_path / "figures"
    folder.mkdir()
    (folder / "notes.md").write_text("mine\n")
    (folder / "r50_pitch_nn.png").write_bytes(b"a figure of the user's")
    assert_one_line_error(run_cli("margin", R50, "--out", folder),
                          "r50_pitch_nn.png exists and nacgen did not write it there")
    written = outputs.write_into(folder, {"r50_pitch_no-nn.png": b"new"}, outputs.MARGINS)
    assert [p.name for p in written] == ["r50_pitch_no-nn.png"]
    assert (folder / "notes.md").read_text() == "mine\n"
    outputs.write_into(folder, {"r50_pitch_no-nn.png": b"newer"}, outputs.MARGINS)
    (folder / "r50_pitch_no-nn.png").write_bytes(b"edited by hand")
    with pytest.raises(GenerationError, match="or it changed since"):
        outputs.write_into(folder, {"r50_pitch_no-nn.png": b"newest"}, outputs.MARGINS)
    fileio.write_folder(tmp_path / "gen-like", {"design_record.json": "{}"}, "generated")
    assert_one_line_error(run_cli("demo", R50, "--out", tmp_path / "gen-like"),
                          "is a generated folder nacgen wrote, not a demo folder")


def test_montecarlo_out_a_file_is_one_line(tmp_path, no_work):
    a_file = tmp_path / "campaign"
    a_file.write_text("mine\n")
    assert_one_line_error(run_cli("montecarlo", R50, "--runs", 2, "--out", a_file),
                          "exists and is not a folder: choose another --out")
    assert a_file.read_text() == "mine\n"


HOLD_LOCK = """
import sys, time
from nacgen import fileio
with fileio.output_lock(sys.argv[1]):
    print("locked", flush=True)
    time.sleep(60)
"""


def test_one_process_at_a_time_writes_an_output(tmp_path, no_work):
    target = tmp_path / "out"
    child = subprocess.Popen([sys.executable, "-c", HOLD_LOCK, str(target)], cwd=ROOT,
                             stdout=subprocess.PIPE, text=True,
                             env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        assert child.stdout.readline().strip() == "locked"
        for args in (("validate", R50, "--out", target), ("montecarlo", R50, "--runs", 2,
                                                          "--out", target)):
            assert_one_line_error(run_cli(*args), f"is being written by process {child.pid}")
    finally:
        child.kill()
        child.wait()
    with fileio.output_lock(target):  # the kernel released it with the process
        pass
    assert not fileio.lock_path(target).exists()


def test_force_replaces_what_is_refused(tmp_path):
    outputs = importlib.import_module("nacgen.outputs")
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.md").write_text("mine\n")
    with pytest.raises(GenerationError):
        fileio.write_folder(mine, {"a.txt": "a"}, outputs.SIMULATION)
    fileio.write_folder(mine, {"a.txt": "a"}, outputs.SIMULATION, force=True)
    assert sorted(p.name for p in mine.iterdir()) == [fileio.MANIFEST, "a.txt"]
    script = textwrap.dedent("""
        from nacgen import outputs
        with outputs.claim_file("x.toml", force=True):
            pass
    """)
    (tmp_path / "x.toml").write_text("mine\n")
    subprocess.run([sys.executable, "-c", script], cwd=tmp_path, check=True,
                   env={**os.environ, "PYTHONPATH": str(ROOT)})
