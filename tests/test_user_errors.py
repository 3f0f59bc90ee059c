"""Every user error ends in one line, ``nacgen: error: <what, where, what to do>``, exit 2,
with no traceback and nothing half-written; resource-exhausting sizes are refused up front."""

import os
import stat

import pytest

from tests.helpers import R50, assert_one_line_error, run_cli, write_design

PLANT = '''
import casadi as ca
from nacgen.plant.model import ApproximateModel, Plant, Signal
from nacgen.simulation.scenarios import Scenario, StepCommand

def plant():
    {plant_body}

def model():
    y, u, p = ca.SX.sym("y"), ca.SX.sym("u"), ca.SX.sym("p")
    return ApproximateModel(y, ca.SX(0, 1), u, p, ("g_hat",), (2.0,), p * u)

def scenarios():
    return [Scenario("nominal", "steps", 2.0, StepCommand((0.0, 0.5), (0.0, 0.2)))]
'''
GOOD_PLANT = ('x = ca.SX.sym("x", 1); u = ca.SX.sym("u")\n    '
              'return Plant("p", x, u, -x + 2.0 * u, x[0], ca.SX(0, 1), ("x",), 0.0, '
              'output=Signal("x"))')


def _design_with_plant(tmp_path, plant_body: str, **replace):
    folder = tmp_path / "design"
    folder.mkdir(exist_ok=True)
    (folder / "p_plant.py").write_text(PLANT.replace("{plant_body}", plant_body))
    starter = R50.parent / "roll_rate.toml"
    path = write_design(tmp_path, {"name": '"p"', "plant": '"p_plant.py:plant"',
                                   "model": '"p_plant.py:model"',
                                   "scenarios": '"p_plant.py:scenarios"', "n1": "1",
                                   **replace}, source=starter)
    return path


def _no_litter(tmp_path):
    return [p for p in tmp_path.rglob(".nacgen-*")] == []


@pytest.mark.parametrize("body,match", [
    ("raise ValueError('no such mode')", "p_plant.py:plant() raised ValueError: no such mode"),
    ("return 42", "p_plant.py:plant() returned int, expected Plant"),
    ("return (", "plant module p_plant.py failed to load: SyntaxError at line"),
])
def test_a_broken_plant_module(tmp_path, body, match):
    path = _design_with_plant(tmp_path, body)
    result = run_cli("generate", path, "--out", tmp_path / "gen")
    assert_one_line_error(result, match)
    assert not (tmp_path / "gen").exists() and _no_litter(tmp_path)


def test_debug_shows_the_plant_modules_traceback(tmp_path, monkeypatch):
    path = _design_with_plant(tmp_path, "raise ValueError('no such mode')")
    result = run_cli("generate", path, "--debug")
    assert result.returncode == 2 and "Traceback" in result.stderr
    assert "raise ValueError('no such mode')" in result.stderr
    monkeypatch.setenv("NACGEN_DEBUG", "1")
    assert "Traceback" in run_cli("check", path).stderr


def test_a_good_plant_module_works(tmp_path):
    path = _design_with_plant(tmp_path, GOOD_PLANT)
    assert run_cli("generate", path, "--out", tmp_path / "gen").returncode == 0


@pytest.mark.parametrize("replace,match", [
    ({"seed": "-1"}, "network.seed must be >= 0"),
    ({"name": '"int"'}, "name must be a C identifier"),
    ({"name": '"ñame"'}, "name must be a C identifier"),
    ({"n2": str(10 ** 6)}, "network.n2 must be 1..500"),
    ({"n1": str(10 ** 5)}, "network.n1 = 100000 exceeds the limit 100"),
    ({"sample_time": "1e-9"}, "sample_time = 1e-09 s is outside"),
    ({"magnitude_limit": "1e13"}, "actuator.magnitude_limit = 1e+13 is not finite and within"),
    ({"gamma_w": "1e13"}, "adaptation.gamma_w = 1e+13 is not finite and within"),
    ({"b0": "1e300"}, "non-finite"),
])
def test_refused_design_values(tmp_path, replace, match):
    path = write_design(tmp_path, replace, source=R50)
    result = run_cli("generate", path, "--out", tmp_path / "gen")
    assert_one_line_error(result, match)
    assert not (tmp_path / "gen").exists() and _no_litter(tmp_path)


def test_an_unknown_key_names_the_closest(tmp_path):
    path = write_design(tmp_path, source=R50)
    path.write_text(path.read_text().replace("n2 = 10", "n2x = 10"))
    assert_one_line_error(run_cli("check", path), "unknown key(s) n2x (did you mean 'n2'?)")


def test_duplicated_poles_are_a_placement_error(tmp_path):
    path = write_design(tmp_path, {"poles": "[-20.0, -20.0, -20.0, -20.0, -20.0]"}, source=R50)
    path.write_text(path.read_text().replace("poles = [-20.0, -20.0, -20.0, -20.0, -20.0]",
                                             "poles = [-5.0, [-2.0, 1.5]]", 1)
                    .replace("[observer]      # (19): poles of Abar - K Cbar (-40..-60 diverged "
                             "with the network on)\npoles = [-20.0, -22.0, -24.0, -26.0, -28.0]",
                             "[observer]\npoles = [-20.0, -20.0, -20.0, -20.0, -20.0]"))
    assert_one_line_error(run_cli("generate", path, "--out", tmp_path / "gen"),
                          "observer.poles: pole placement failed")


def test_a_binary_design_file(tmp_path):
    path = tmp_path / "d.toml"
    path.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe")
    assert_one_line_error(run_cli("generate", path), "not a text (UTF-8) file")


def test_unknown_section_names_the_closest(tmp_path):
    path = write_design(tmp_path, extra="\n[netwrk]\nn1 = 2\n", source=R50)
    assert_one_line_error(run_cli("check", path),
                          "top level: unknown key or section(s) netwrk (did you mean 'network'?)")


def test_a_module_path_that_is_not_importable(tmp_path):
    path = write_design(tmp_path, {"plant": '"../../x:plant"'}, source=R50)
    assert_one_line_error(run_cli("generate", path), "cannot import ../../x")


@pytest.mark.parametrize("value", ["-1", "0", "nan", "inf", "abc"])
def test_bad_durations(value):
    result = run_cli("simulate", R50, f"--duration={value}")
    assert_one_line_error(result, "--duration")


def test_a_delay_beyond_the_driver_is_refused(tmp_path):
    path = write_design(tmp_path, {"sample_time": "0.01"}, source=R50)
    plant = tmp_path / "design" / "long_delay.py"
    plant.write_text(f"import sys\nsys.path.insert(0, {str(R50.parent)!r})\n"
                     "import r50_pitch_plant as r\n"
                     "def plant():\n    return r.plant(input_delay=3.0)\n")
    path.write_text(path.read_text().replace(
        f'"{(R50.parent / "r50_pitch_plant.py").as_posix()}:plant"', '"long_delay.py:plant"'))
    assert_one_line_error(run_cli("generate", path, "--out", tmp_path / "gen"),
                          "input_delay 3 s is 1200 RK4 substeps; the C driver holds at most 1024")


def test_plot_and_demo_into_an_unwritable_place(fresh, tmp_path):
    """(demo regenerates its design's generated/: the fresh copy's, never the committed.)"""
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    design = fresh.design_file("r50_pitch")
    assert_one_line_error(run_cli("simulate", design, "--duration", "0.5", "--plot",
                                  blocker / "x.png"), "cannot write")
    assert_one_line_error(run_cli("demo", design, "--out", blocker / "out"), "cannot write")
    assert _no_litter(tmp_path)


def test_disk_full_in_the_build_folder_is_reported(fresh, tmp_path, monkeypatch):
    """A compiler that runs out of space: its cause, not collect2's generic line nor a
    FileNotFoundError (the output of GCC's link on a full tmpfs)."""
    fake = tmp_path / "cc"
    fake.write_text("#!/bin/sh\necho '/usr/bin/ld: final link failed: No space left on device'"
                    " >&2\necho 'collect2: error: ld returned 1 exit status' >&2\nexit 1\n")
    fake.chmod(fake.stat().st_mode | stat.S_IEXEC)
    monkeypatch.setenv("CC", str(fake))
    monkeypatch.setenv("NACGEN_BUILD_DIR", str(tmp_path / "cache"))
    result = run_cli("simulate", fresh.design_file("r50_pitch"), "--duration", "0.5")
    assert_one_line_error(result, "No space left on device")
    assert os.listdir(tmp_path / "cache") == ["prepared"]  # (the preparation, complete)


@pytest.mark.parametrize("name", ["for", "while", "caf\u00e9", "double"])
def test_new_refuses_a_name_generate_would_refuse(tmp_path, name):
    assert_one_line_error(run_cli("new", name, "--dir", tmp_path / "d"), "design name")
    assert not (tmp_path / "d").exists()


@pytest.mark.parametrize("tune, match", [
    ('parameters = ["adaptation.k"]\nranges = { "adaptation.k" = ["a", "b"] }',
     "tune.ranges.adaptation.k: expected [low, high], two finite numbers"),
    ('parameters = ["adaptation.k"]\nranges = { "adaptation.k" = ["0", "10"] }',
     "expected [low, high], two finite numbers"),
    ('parameters = ["adaptation.k"]\nranges = { "adaptation.k" = [0.0, nan] }',
     "expected [low, high], two finite numbers"),
    ('parameters = ["foo.bar"]', "unknown design-file key 'foo.bar'"),
    ('parameters = ["adaptation.k.x"]', "unknown design-file key 'adaptation.k.x'"),
    ('parameters = ["adaptation"]', "unknown design-file key 'adaptation'"),
    ('parameters = ["adaptation.gama_w"]', "did you mean 'adaptation.gamma_w'?"),
])
def test_a_bad_tune_section_is_one_line(tmp_path, tune, match):
    text = R50.read_text()
    start = text.index("[tune]")
    end = text.index("\n[", start + 1) if "\n[" in text[start + 1:] else len(text)
    path = write_design(tmp_path, source=R50)
    body = path.read_text()
    path.write_text(body.replace(text[start:end], f"[tune]\n{tune}\n"))
    result = run_cli("tune", path, "--budget", 1, "--out", tmp_path / "t.toml")
    assert_one_line_error(result, match)
    assert not (tmp_path / "t.toml").exists()
