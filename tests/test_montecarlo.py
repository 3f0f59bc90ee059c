"""Monte Carlo campaigns: the same table whatever the workers, chunks, scheduler, resumption
or a killed worker; an exact replay of one run; the [uncertainty] section's errors; statistics."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from nacgen import pipeline
from nacgen.design.uncertainty import Distribution, RandomCommandSpec
from nacgen.montecarlo import ClusterOptions, campaign_spec, clopper_pearson, run_campaign
from nacgen.montecarlo.command_signals import random_profile
from nacgen.montecarlo.model import CampaignModel, run_rng, run_seed_sequence
from nacgen.montecarlo.store import format_value
from nacgen.montecarlo.task import with_options
from nacgen.simulation.health import ideal_response, ideal_responses
from nacgen.simulation.scenarios import PiecewiseCommand
from tests.helpers import R50, ROOT, assert_one_line_error, run_cli, short_r50, write_design

N, SEED = 24, 2024


@pytest.fixture(scope="module")
def design(tmp_path_factory):
    """The R-50 design with 1 s runs, its generated C in its own project folder."""
    return short_r50(tmp_path_factory.mktemp("mc"))


@pytest.fixture(scope="module")
def reference(design, tmp_path_factory):
    """The table of N runs computed in this process, in one chunk (no Dask)."""
    out = tmp_path_factory.mktemp("ref") / "ref"
    result = run_campaign(campaign_spec(design, N, SEED, N), design, out,
                          cluster=ClusterOptions(inline=True), progress=False)
    assert result.complete
    return (out / "runs.csv").read_bytes()


@pytest.fixture(scope="module")
def cluster():
    """A running 2-worker cluster, reached by address (an existing scheduler)."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as c:
        yield c.scheduler_address


def test_the_table_is_what_the_model_samples(design, reference):
    header, *rows = list(csv.reader(reference.decode().splitlines()))
    model = CampaignModel(design)
    assert header[:1 + len(model.columns)] == ["index", *model.columns]
    assert header[-2:] == ["healthy", "reasons"] and len(rows) == N
    for name in ("rms_error", "max_ideal_error", "rms_command_error", "max_abs_delta_c",
                 "max_norm_W", "max_norm_V", "time_at_weight_bound_s", "count_state_reset"):
        assert name in header
    for row in rows[:3]:
        draw = model.sample(SEED, int(row[0]))
        assert row[1:1 + len(model.columns)] == [format_value(v) for v in draw.values.values()]
    delays = [float(r[header.index("input_delay")]) for r in rows]
    assert all(0.02 <= d <= 0.06 for d in delays) and len(set(delays)) == N


def test_one_engine_started_worker_gives_the_same_table(design, reference, tmp_path):
    result = run_campaign(campaign_spec(design, N, SEED, 7), design, tmp_path / "w1",
                          cluster=ClusterOptions(workers=1), progress=False)
    assert result.workers == 1 and result.complete
    assert (tmp_path / "w1" / "runs.csv").read_bytes() == reference


def test_two_workers_by_address_with_upload_and_interrupted_then_resumed(
        design, reference, cluster, tmp_path):
    out, spec = tmp_path / "w2", campaign_spec(design, N, SEED, 4)
    options = ClusterOptions(scheduler=cluster, ship="upload")
    first = run_campaign(spec, design, out, cluster=options, max_chunks=2, progress=False)
    assert not first.complete and not (out / "runs.csv").exists()
    assert len(list((out / "chunks").iterdir())) == 2
    again = run_cli("montecarlo", design.source, "--out", out, "--resume", "--scheduler", cluster,
                    "--ship", "upload", "--json", "--quiet", "--figures")
    assert again.returncode == 0, again.stderr
    record = json.loads(again.stdout)
    assert record["runs_computed"] == N - 8 and record["workers"] == 2
    assert {"runs", "wall_s", "runs_per_s", "healthy_fraction", "overhead_s", "worker_s",
            "per_worker"} <= set(record) and record["per_worker"]
    assert (out / "runs.csv").read_bytes() == reference
    files = json.loads((out / "chunks" / "chunk-000003.json").read_text())["timing"]["files"]
    assert set(files) == {"d.toml", design.spec.plant.split(":")[0].split("/")[-1],
                          Path(spec.task.library).name}
    folders = {Path(f).parent for f in files.values()}  # the worker's folder of uploads
    assert len(folders) == 1 and folders.isdisjoint(
        {design.source.parent, Path(spec.task.library).parent, R50.parent})
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"] == N and (out / "figures" / "histograms.png").stat().st_size > 5000


def test_figures_only_on_request_and_without_matplotlib_otherwise(design, tmp_path):
    """``nacgen montecarlo`` without --figures: no figures/, none listed, and the process
    never imports matplotlib (its design prepared from the cache: a cold preparation's
    python-control imports it); --resume --figures of the finished campaign adds them."""
    pipeline.prepare(design.source, cache=True)  # the cache entry the child process reads
    out = tmp_path / "nofig"
    script = ("import sys; from nacgen import cli; code = cli.main(sys.argv[1:]); "
              "print('matplotlib' in sys.modules); sys.exit(code)")
    proc = subprocess.run([sys.executable, "-c", script, "montecarlo", str(design.source),
                           "--runs", "4", "--inline", "--quiet", "--out", str(out)],
                          capture_output=True, text=True, cwd=ROOT, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines()[-1] == "False"
    assert "(--figures renders figures/)" in proc.stdout
    assert not (out / "figures").exists()
    assert json.loads((out / "summary.json").read_text())["figures"] == []
    assert "## Figures" not in (out / "summary.md").read_text()
    again = run_cli("montecarlo", design.source, "--out", out, "--resume", "--inline",
                    "--quiet", "--figures")
    assert again.returncode == 0, again.stderr
    assert json.loads((out / "summary.json").read_text())["figures"] == [
        "figures/histograms.png", "figures/scatter.png"]
    assert (out / "figures" / "scatter.png").stat().st_size > 5000


def test_a_worker_killed_mid_campaign_costs_its_chunk_a_rerun(design, reference, tmp_path):
    marker = tmp_path / "killed"
    spec = campaign_spec(design, N, SEED, 5)
    spec = replace(spec, task=with_options(spec.task, "tests.mc_faults:KillOnce",
                                           marker=str(marker), chunk=2))
    result = run_campaign(spec, design, tmp_path / "k", cluster=ClusterOptions(workers=2),
                          progress=False)
    assert result.complete and marker.is_file()
    assert (tmp_path / "k" / "runs.csv").read_bytes() == reference
    chunk = json.loads((tmp_path / "k" / "chunks" / "chunk-000002.json").read_text())
    assert chunk["timing"]["worker"].split(":")[1] != marker.read_text().strip()


SLOW_CAMPAIGN = """
import sys
from dataclasses import replace
from nacgen import pipeline
from nacgen.montecarlo import ClusterOptions, campaign_spec, run_campaign
from nacgen.montecarlo.task import with_options
design = pipeline.prepare(sys.argv[1])
spec = campaign_spec(design, {n}, {seed}, 3)
spec = replace(spec, task=with_options(spec.task, "tests.mc_faults:Slow", seconds=0.15))
run_campaign(spec, design, sys.argv[2], cluster=ClusterOptions(inline=True), progress=False,
             resume=sys.argv[3] == "resume")
"""


def test_a_campaign_killed_at_any_moment_resumes_to_the_same_table(design, reference, tmp_path):
    out, script = tmp_path / "killed", SLOW_CAMPAIGN.format(n=N, seed=SEED)
    args = [sys.executable, "-c", script, str(design.source), str(out)]
    child = subprocess.Popen([*args, "new"], cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    chunks = out / "chunks"
    deadline = time.monotonic() + 60
    while not (chunks.is_dir() and len(list(chunks.glob("chunk-*.json"))) >= 2):
        assert child.poll() is None and time.monotonic() < deadline, "finished before the kill"
        time.sleep(0.01)
    child.send_signal(signal.SIGKILL)
    child.wait()
    assert not (out / "runs.csv").exists()
    subprocess.run([*args, "resume"], cwd=ROOT, check=True, env={**os.environ,
                                                                "PYTHONPATH": str(ROOT)})
    assert (out / "runs.csv").read_bytes() == reference


def test_a_replayed_case_equals_its_row_to_the_last_digit(design, tmp_path):
    out = tmp_path / "c"
    result = run_campaign(campaign_spec(design, 6, 11, 6), design, out,
                          cluster=ClusterOptions(inline=True), progress=False)
    rows = list(csv.DictReader((out / "runs.csv").read_text().splitlines()))
    for index in (0, 5):
        got = run_cli("simulate", design.source, "--case", f"{out}:{index}", "--json",
                      "--allow-unhealthy", "--plot", tmp_path / "case.png")
        assert got.returncode == 0, got.stderr
        case = json.loads(got.stdout)["case"]
        assert {k: format_value(v) for k, v in case.items()} == rows[index]
    assert result.summary["runs"] == 6 and (tmp_path / "case.png").stat().st_size > 10_000


def test_refusals_are_one_line(design, tmp_path):
    out = tmp_path / "r"
    run_campaign(campaign_spec(design, 3, 1, 3), design, out, cluster=ClusterOptions(inline=True),
                 progress=False)
    args = ("montecarlo", design.source, "--out", out, "--inline", "--quiet")
    assert_one_line_error(run_cli(*args, "--runs", 3), "holds a campaign already: --resume")
    assert_one_line_error(run_cli(*args, "--resume", "--seed", 2), "cannot resume: seed")
    assert_one_line_error(run_cli(*args), "--runs N is needed")
    assert_one_line_error(run_cli("simulate", design.source, "--case", f"{out}:3"),
                          "run 3 is not in the campaign")
    assert_one_line_error(run_cli("simulate", design.source, "--case", "nowhere"),
                          "--case takes DIR:INDEX")
    assert_one_line_error(run_cli(*args[:2], "--runs", 2, "--workers", 2, "--scheduler",
                                  "tcp://127.0.0.1:1"), "--workers sizes the local cluster")


@pytest.mark.parametrize("text,match", [
    ("input_dely = { uniform = [0.02, 0.06] }", "unknown quantity or key 'input_dely' (did you "
     "mean 'input_delay'?)"),
    ("input_delay = { uniform = [0.06, 0.02] }", "uniform needs low < high, got [0.06, 0.02]"),
    ("input_delay = { normal = [0.03, 0.01] }", "reaches -inf, but input_delay must be >= 0 "
     "(give within"),
    ("input_delay = { normal = [0.03, 0.01], within = [0.5, 0.6] }", "holds no probability"),
    ("input_delay = { normal = [0.03, 0.01], within = [0.01, 0.05], bound = 'clip' }",
     "unknown key 'bound' (did you mean 'bounds'?)"),
    ("input_delay = { uniform = [0.02, 0.06], factor = true }", "unknown key 'factor'"),
    ("input_delay = { uniform = [0.0, 5.0] }", "the C driver holds at most"),
    ("[uncertainty.plant]\nM_x = { uniform = [0.5, 1.5] }", "plant 'r50_pitch' has no "
     "parameter 'M_x'"),
    ("[uncertainty.params]\nM_q_ht = { uniform = [0.5, 1.5] }", "did you mean 'M_q_hat'?"),
    ("[uncertainty.command]\nlevel = [5.0, -5.0]\nhold = [1.0, 2.0]", "level: needs low < high"),
    ("[uncertainty.command]\nlevel = [-5.0, 5.0]", "missing key(s) hold"),
])
def test_uncertainty_errors_are_one_line(tmp_path, text, match):
    path = write_design(tmp_path, source=R50)
    lines = path.read_text().splitlines()
    starts = [i for i, line in enumerate(lines) if line.startswith(text.split("\n")[0])]
    if text.startswith("[") and starts:  # keys of a table the file has
        lines[starts[0] + 1:starts[0] + 1] = text.split("\n")[1:]
    elif text.startswith("["):  # a table of its own, before [inversion]
        at = [i for i, line in enumerate(lines) if line.startswith("[inversion]")][0]
        lines.insert(at, f"{text}\n")
    else:  # a line of [uncertainty], in place of the committed one of that key
        key = text.split("=")[0].strip()
        at = [i for i, line in enumerate(lines) if line.startswith(f"{key} =")]
        if at:
            lines[at[0]] = text
        else:
            lines.insert(lines.index("[uncertainty]") + 1, text)
    path.write_text("\n".join(lines) + "\n")
    result = run_cli("montecarlo", path, "--runs", 2, "--out", tmp_path / "o", "--inline")
    assert_one_line_error(result, match)
    assert not (tmp_path / "o").exists()


def test_a_design_without_uncertainty_is_refused(tmp_path):
    path = write_design(tmp_path, source=R50)
    text = path.read_text()
    start, end = text.index("[uncertainty]"), text.index("[inversion]")
    path.write_text(text[:start] + text[end:])
    assert_one_line_error(run_cli("montecarlo", path, "--runs", 2, "--out", tmp_path / "o"),
                          "no [uncertainty] section")


@pytest.mark.parametrize("k,n,lower,upper", [
    (5, 10, 0.187086, 0.812914), (1, 10, 0.002529, 0.445016), (0, 10, 0.0, 0.308497),
    (10, 10, 0.691503, 1.0), (95, 100, 0.887164, 0.983568), (50, 100, 0.398321, 0.601679)])
def test_clopper_pearson_against_tabulated_values(k, n, lower, upper):
    lo, hi = clopper_pearson(k, n)
    assert lo == pytest.approx(lower, abs=2e-6) and hi == pytest.approx(upper, abs=2e-6)
    assert clopper_pearson(0, n)[1] == pytest.approx(1 - 0.025 ** (1 / n), rel=1e-12)


def test_run_streams_depend_on_seed_and_index_only():
    children = np.random.SeedSequence(7).spawn(50)
    for i in (0, 13, 49):
        assert run_seed_sequence(7, i).spawn_key == children[i].spawn_key
        assert np.array_equal(run_seed_sequence(7, i).generate_state(4),
                              children[i].generate_state(4))
    assert run_rng(7, 3).random() != run_rng(8, 3).random() != run_rng(7, 4).random()


@pytest.mark.parametrize("dist,low,high,mean", [
    (Distribution("uniform", 0.7, 1.3), 0.7, 1.3, 1.0),
    (Distribution("normal", 1.0, 0.2, (0.9, 1.5), "truncate"), 0.9, 1.5, None),
    (Distribution("normal", 0.0, 1.0, (2.5, 3.0), "truncate"), 2.5, 3.0, None),
    (Distribution("normal", 1.0, 0.5, (0.5, 1.5), "clip"), 0.5, 1.5, 1.0),
    (Distribution("lognormal", 60.0, 0.35), 0.0, np.inf, 60.0 * np.exp(0.35 ** 2 / 2)),
])
def test_distributions_stay_in_bounds_and_use_one_number(dist, low, high, mean):
    rng = np.random.default_rng(3)
    x = np.array([dist.draw(rng) for _ in range(4000)])
    assert np.all((x >= low) & (x <= high))
    if mean is not None:
        assert x.mean() == pytest.approx(mean, rel=0.03)
    if dist.kind == "normal" and dist.bounds == "truncate":
        a, b = ((np.array(dist.within) - dist.a) / dist.b)
        assert stats.kstest(x, stats.truncnorm(a, b, dist.a, dist.b).cdf).pvalue > 1e-3
    if dist.bounds == "clip":
        assert np.mean(x == high) == pytest.approx(stats.norm.sf(1.0), abs=0.03)
    one, two = np.random.default_rng(5), np.random.default_rng(5)
    dist.draw(one)
    two.random()
    assert one.random() == two.random()


def test_random_profiles_stay_within_their_ranges():
    spec = RandomCommandSpec(level=(-10.0, 10.0), hold=(1.0, 2.0), ramp=(0.5, 1.0),
                             ramp_probability=0.5, start=1.0)
    command = random_profile(np.random.default_rng(1), spec, 20.0)
    t = np.arange(2000) * 0.01
    y = command.sample(t)
    assert np.all(y[t < 1.0] == 0.0) and np.all(np.abs(y) <= 10.0)
    assert command.times[-1] >= 20.0 and len(set(np.round(y, 9))) > 50  # ramps and levels
    jumps = np.abs(np.diff(y))
    assert jumps.max() > 1.0  # at least one step


def test_piecewise_command_steps_ramps_and_holds():
    command = PiecewiseCommand((0.0, 1.0, 1.0, 3.0, 4.0), (0.0, 0.0, 5.0, 5.0, -5.0))
    t = np.array([-1.0, 0.5, 0.999, 1.0, 2.0, 3.0, 3.5, 4.0, 9.0])
    assert command.sample(t).tolist() == [0.0, 0.0, 0.0, 5.0, 5.0, 5.0, 0.0, -5.0, -5.0]


def test_ideal_responses_of_a_batch_equal_one_run_bit_for_bit(r50):
    rm = r50.linear.reference_model
    rng = np.random.default_rng(0)
    y_c = np.repeat(rng.normal(size=(4, 300)), 2, axis=0)
    y0 = np.repeat(rng.normal(size=4), 2)
    batch = ideal_responses(rm, y_c, y0)
    for i in range(len(y_c)):
        assert np.array_equal(batch[i], ideal_response(rm, y_c[i], y0[i]))


def test_set_overrides_every_run_and_its_replay_and_resume(design, tmp_path):
    """--set as on simulate: every run of the campaign, its --case replay, its --resume."""
    args = ("montecarlo", design.source, "--runs", 4, "--seed", 3, "--inline", "--quiet")
    plain, fast = tmp_path / "plain", tmp_path / "fast"
    assert run_cli(*args, "--out", plain).returncode == 0
    result = run_cli(*args, "--out", fast, "--set", "gamma_w=1.5")
    assert result.returncode == 0, result.stderr
    assert (fast / "runs.csv").read_text() != (plain / "runs.csv").read_text()
    assert json.loads((fast / "manifest.json").read_text())["overrides"] == {"gamma_w": 1.5}
    assert "overrides" not in json.loads((plain / "manifest.json").read_text())
    rows = list(csv.DictReader((fast / "runs.csv").read_text().splitlines()))
    got = run_cli("simulate", design.source, "--case", f"{fast}:1", "--json",
                  "--allow-unhealthy")
    assert got.returncode == 0, got.stderr
    case = json.loads(got.stdout)["case"]
    assert {k: format_value(v) for k, v in case.items()} == rows[1]
    resume = ("montecarlo", design.source, "--out", fast, "--resume", "--inline", "--quiet")
    assert run_cli(*resume).returncode == 0  # the campaign's own --set
    assert_one_line_error(run_cli(*resume, "--set", "gamma_w=1"), "cannot resume")
    assert_one_line_error(run_cli(*args, "--out", tmp_path / "bad", "--set", "gama_w=1"),
                          "--set gama_w: no runtime parameter")


def test_the_old_module_of_the_command_signals_warns_and_is_the_new_one():
    """nacgen.montecarlo.commands (0.2's name, beside the command's module command.py)."""
    import importlib
    import sys

    from nacgen.errors import NacgenDeprecationWarning

    sys.modules.pop("nacgen.montecarlo.commands", None)
    with pytest.warns(NacgenDeprecationWarning, match="import nacgen.montecarlo.command_signals"):
        old = importlib.import_module("nacgen.montecarlo.commands")
    assert old.random_profile is random_profile


def test_the_progress_bar_counts_runs_and_a_closed_stream_never_stops_a_campaign():
    """One progress display (nacgen.progress, tqdm) for validate and montecarlo."""
    import io

    from nacgen.montecarlo.progress import ProgressBar

    log = io.StringIO()  # not a terminal
    bar = ProgressBar(10, done=4, stream=log)
    bar.restart()
    bar.update(6)
    bar.close()
    assert "10/10" in log.getvalue() and "runs" in log.getvalue()
    assert bar.done == 10 and "10/10" in bar.line()
    quiet = io.StringIO()
    silent = ProgressBar(5, stream=quiet, enabled=False)
    silent.update(5)
    silent.close()
    assert quiet.getvalue() == ""
    closed = io.StringIO()
    broken = ProgressBar(5, stream=closed)
    closed.close()
    broken.update(3)  # the write fails: the bar switches off, the campaign goes on
    broken.close()
    assert not broken.enabled and broken.done == 3
