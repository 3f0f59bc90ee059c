"""nacgen new: the starter design works through every command before any edit."""

import json
import os

import pytest

from tests.helpers import assert_one_line_error
from tests.helpers import run_cli as run


def test_new_design_runs_through_every_command(tmp_path):
    folder = tmp_path / "design"
    proc = run("new", "my_plant", "--dir", folder)
    assert proc.returncode == 0, proc.stderr
    design = folder / "my_plant.toml"
    assert design.is_file() and (folder / "my_plant_plant.py").is_file()
    assert run("generate", design).returncode == 0
    assert (folder / "generated" / "my_plant" / "my_plant_step.c").is_file()  # beside it
    assert run("check", design).returncode == 0
    proc = run("simulate", design, "--json")
    assert proc.returncode == 0, proc.stderr
    with_nn = json.loads(proc.stdout)
    without = json.loads(run("simulate", design, "--json", "--no-nn").stdout)
    assert with_nn["finite"] and with_nn["rms_error"] < without["rms_error"]
    out = tmp_path / "validation"
    assert run("validate", design, "--out", out, "--duration", "2").returncode == 0
    assert (out / "summary.json").is_file()
    campaign = tmp_path / "campaign"  # the starter's [uncertainty], in this process
    proc = run("montecarlo", design, "--runs", "20", "--inline", "--quiet", "--json",
               "--out", campaign)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["runs"] == 20 and (campaign / "runs.csv").is_file()


def test_new_refuses_to_overwrite(tmp_path):
    assert run("new", "p", "--dir", tmp_path).returncode == 0
    edited = (tmp_path / "p.toml").read_text() + "# my edit\n"
    (tmp_path / "p.toml").write_text(edited)
    assert_one_line_error(run("new", "p", "--dir", tmp_path), "exists")
    assert (tmp_path / "p.toml").read_text() == edited


def test_new_honours_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        assert run("new", "q", "--dir", tmp_path).returncode == 0
    finally:
        os.umask(old)
    assert (tmp_path / "q.toml").stat().st_mode & 0o777 == 0o640
    assert (tmp_path / "q_plant.py").stat().st_mode & 0o777 == 0o640


def test_new_refuses_a_bad_name(tmp_path):
    assert_one_line_error(run("new", "my-plant", "--dir", tmp_path), "identifier")
    assert list(tmp_path.iterdir()) == []


def test_new_derives_its_numbers_from_the_relative_degree_and_sample_time(tmp_path):
    """The poles scale with the bandwidth w = 0.04 / T_s, the gains follow the rules of
    nacgen/starter.py: a slower sample time gives a slower design, not the same numbers."""
    import tomllib

    from nacgen.starter import LEAK, NN_ZERO, OMEGA_SAMPLES, adaptation

    texts = {}
    for ts in (0.01, 0.02):
        folder = tmp_path / f"ts{ts}"
        assert run("new", "p", "--dir", folder, "--sample-time", str(ts)).returncode == 0
        texts[ts] = tomllib.loads((folder / "p.toml").read_text())
    fast, slow = texts[0.01], texts[0.02]
    assert fast["reference_model"]["poles"] == [-OMEGA_SAMPLES / 0.01]
    assert slow["reference_model"]["poles"] == [-OMEGA_SAMPLES / 0.02]
    # r = 1: gamma_w ~ w F0 and the compensator's gain F0 ~ w: twice the bandwidth, 4x
    assert fast["adaptation"]["gamma_w"] == pytest.approx(4 * slow["adaptation"]["gamma_w"],
                                                          rel=0.01)
    w = OMEGA_SAMPLES / 0.01
    assert fast["adaptation"]["gamma_w"] * fast["adaptation"]["k"] == pytest.approx(
        LEAK * w, rel=0.01)
    assert NN_ZERO == 0.25 and callable(adaptation)


@pytest.mark.parametrize("r", [2, 3])
def test_new_writes_a_working_design_of_each_relative_degree(tmp_path, r):
    folder = tmp_path / "design"
    assert run("new", "p", "--dir", folder, "--relative-degree", str(r)).returncode == 0
    design = folder / "p.toml"
    assert run("generate", design).returncode == 0
    proc = run("simulate", design, "--json")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["healthy"] and summary["finite"]


def test_new_refuses_a_relative_degree_it_has_no_plant_for(tmp_path):
    proc = run("new", "p", "--dir", tmp_path, "--relative-degree", "4")
    assert proc.returncode == 2 and "invalid choice" in proc.stderr
    assert list(tmp_path.iterdir()) == []
