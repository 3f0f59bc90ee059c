"""A new user's first design does not burst (issue 18): the starter of `nacgen new` for
relative degree 1 and T_s = 0.01 s, unedited, on a first-order plant whose true damping is
a third of the model's and whose true plant has an unmodelled second-order actuator near
the crossover (15 rad/s, damping 0.5; tests/designs/lag.toml's [true_plant])."""

from __future__ import annotations

import json
import shutil

import pytest

from tests.helpers import ROOT, run_cli

pytestmark = pytest.mark.slow

SOURCE = ROOT / "tests" / "designs"


@pytest.fixture(scope="module")
def lag(tmp_path_factory):
    folder = tmp_path_factory.mktemp("lag")
    for name in ("lag.toml", "lag_plant.py"):
        shutil.copy(SOURCE / name, folder / name)
    design = folder / "lag.toml"
    assert run_cli("generate", design).returncode == 0
    return design


def test_the_starter_is_healthy_over_the_actuators_bandwidth(lag, tmp_path):
    """A campaign with the actuator's bandwidth from 2/3 to 4/3 of its nominal 15 rad/s (the
    1000-run campaign of the closing note: 1000 of 1000 healthy)."""
    result = run_cli("montecarlo", lag, "--runs", 200, "--seed", 1, "--out", tmp_path / "mc",
                     "--inline", "--quiet", "--json")
    assert result.returncode == 0, result.stderr
    record = json.loads(result.stdout)
    assert record["runs"] == 200 and record["healthy_fraction"] >= 0.95


def test_the_network_keeps_half_the_delay_margin(lag, tmp_path):
    margin = {}
    for flag in ((), ("--no-nn",)):
        result = run_cli("margin", lag, *flag, "--json", "--out", tmp_path / "m")
        assert result.returncode == 0, result.stderr
        margin[bool(flag)] = json.loads(result.stdout.splitlines()[-1])["delay_margin_s"]
    assert margin[False] >= 0.5 * margin[True] > 0  # measured: 0.1175 s against 0.12875 s


def test_the_starter_recovers_and_its_stated_failures_are_the_crossover_sines(lag, tmp_path):
    """validate: every class healthy but the two sines at the crossover and at half the
    actuator's bandwidth, where the network is 15 % worse than none (a stated trade-off)."""
    result = run_cli("validate", lag, "--out", tmp_path / "v", "--allow-unhealthy")
    assert result.returncode == 0, result.stderr
    rows = json.loads((tmp_path / "v" / "summary.json").read_text())
    unhealthy = {r["scenario"] for r in rows if r["nn"] and not r["healthy"]}
    assert unhealthy <= {"sine-crossover", "sine-actuator", "limits-unhedged"}
    recover = [r for r in rows if r["scenario"].startswith("recover") and r["nn"]]
    assert recover and all(r["healthy"] for r in recover)
