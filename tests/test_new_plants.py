"""Two new users' plants from `nacgen new` through every command with the default
[operation] (issue 23): a second-order plant with an unmodelled softening cubic spring and
a bias (tests/designs/cubic.toml), and a first-order plant with an unmodelled second-order
actuator near crossover (tests/designs/lag.toml). No run is non-finite, every unhealthy
run says why, and the target build passes by default."""

from __future__ import annotations

import json
import shutil

import pytest

from tests.helpers import ROOT, run_cli

pytestmark = pytest.mark.slow

SOURCE = ROOT / "tests" / "designs"
PLANTS = ("cubic", "lag")


@pytest.fixture(scope="module", params=PLANTS)
def design(request, tmp_path_factory):
    folder = tmp_path_factory.mktemp(request.param)
    for suffix in (".toml", "_plant.py"):
        shutil.copy(SOURCE / f"{request.param}{suffix}", folder / f"{request.param}{suffix}")
    path = folder / f"{request.param}.toml"
    assert run_cli("generate", path).returncode == 0
    return path


def test_validate_has_no_non_finite_run_and_says_why_a_run_is_unhealthy(design, tmp_path):
    result = run_cli("validate", design, "--out", tmp_path / "v", "--allow-unhealthy")
    assert result.returncode == 0, result.stderr
    rows = json.loads((tmp_path / "v" / "summary.json").read_text())
    assert all(r["finite"] for r in rows)
    assert all(r["reasons"] for r in rows if not r["healthy"])
    names = {r["scenario"] for r in rows}
    assert {"hold-tracked-50%", "hold-tracked-90%", "sine-crossover"} <= names  # the classes


def test_the_cubic_plant_leaves_out_the_classes_it_cannot_survive(tmp_path):
    """Held at its input limit the softening spring escapes in finite time: hold-infeasible
    and recover-* are left out with a warning (a command beyond reach is beyond recovery)."""
    folder = tmp_path / "c"
    folder.mkdir()
    for suffix in (".toml", "_plant.py"):
        shutil.copy(SOURCE / f"cubic{suffix}", folder / f"cubic{suffix}")
    from nacgen import pipeline
    from nacgen.errors import NacgenWarning
    with pytest.warns(NacgenWarning, match="escapes in finite time"):
        names = set(pipeline.prepare(folder / "cubic.toml").scenarios)
    assert not any(n.startswith(("recover-", "hold-infeasible")) for n in names)
    assert "hold-dc-60%" in names


def test_margin_montecarlo_tune_and_target_run(design, tmp_path):
    for flag in ((), ("--no-nn",)):
        result = run_cli("margin", design, *flag, "--json", "--out", tmp_path / "m")
        assert result.returncode == 0, result.stderr
        assert json.loads(result.stdout.splitlines()[-1])["delay_margin_s"] > 0
    result = run_cli("montecarlo", design, "--runs", 40, "--out", tmp_path / "mc", "--inline",
                     "--quiet", "--json")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["healthy_fraction"] >= 0.95
    result = run_cli("tune", design, "--budget", 2, "--out", tmp_path / "t.toml")
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "t.toml").is_file()
    result = run_cli("target", design, "--out", tmp_path / "target")
    assert result.returncode == 0, result.stderr
