"""Campaign folders are verified: the manifest and every chunk carry digests that --resume and
--case check (a mismatch is one line naming the file), their values are checked, two
campaigns on one --out do not mix, and a failed resume leaves runs.csv and summary.json
consistent."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import time
from dataclasses import replace

import pytest

from nacgen.montecarlo import ClusterOptions, campaign_spec, run_campaign
from nacgen.montecarlo.store import chunk_path
from tests.helpers import ROOT, assert_one_line_error, run_cli, short_r50

N, SEED, CHUNK = 6, 4, 3


@pytest.fixture(scope="module")
def design(tmp_path_factory):
    """The R-50 design with 1 s runs, its generated C in its own project folder."""
    return short_r50(tmp_path_factory.mktemp("cf"))


@pytest.fixture
def campaign(design, tmp_path):
    """A complete inline campaign of N runs in chunks of CHUNK; its folder."""
    out = tmp_path / "mc"
    result = run_campaign(campaign_spec(design, N, SEED, CHUNK), design, out,
                          cluster=ClusterOptions(inline=True), progress=False)
    assert result.complete
    return out


def _resume(design, out):
    return run_cli("montecarlo", design.source, "--out", out, "--resume", "--inline", "--quiet")


def _edit_json(path, change, compact=True):
    record = json.loads(path.read_text())
    change(record)
    path.write_text(json.dumps(record, separators=(",", ":")) if compact
                    else json.dumps(record, indent=2))


def test_an_edited_chunk_is_refused_naming_it(design, campaign):
    path = chunk_path(campaign, 1)
    header = json.loads(path.read_text())["columns"]

    def heal(record):  # one run made healthy with a better error, as a careless edit would
        row = record["rows"][0]
        row[header.index("healthy")] = True
        row[header.index("rms_error")] = 0.001
    _edit_json(path, heal)
    path.with_name("chunk-000000.json").unlink()  # a chunk to compute: the resume goes on
    before = (campaign / "runs.csv").read_bytes()
    assert_one_line_error(_resume(design, campaign), f"{path}: its content does not match its "
                          "digest")
    assert (campaign / "runs.csv").read_bytes() == before


@pytest.mark.parametrize("rows", [[[1, 2]], "rows", [None, None, None], []])
def test_corrupted_chunk_rows_are_one_line(design, campaign, rows):
    path = chunk_path(campaign, 0)

    def corrupt(record):
        record["rows"] = rows
        from nacgen.montecarlo.store import content_digest
        record["sha256"] = content_digest(record)  # a consistent file: its values are checked
    _edit_json(path, corrupt)
    assert_one_line_error(_resume(design, campaign), str(path))


def test_an_edited_manifest_seed_is_refused_by_case_and_resume(design, campaign):
    manifest = campaign / "manifest.json"
    _edit_json(manifest, lambda m: m.update(seed=SEED + 1), compact=False)
    for result in (run_cli("simulate", design.source, "--case", f"{campaign}:5"),
                   _resume(design, campaign)):
        assert_one_line_error(result, f"{manifest}: its content does not match its digest")


@pytest.mark.parametrize("seed", ["abc", None, -5, 1.5, True])
def test_a_manifest_seed_of_the_wrong_kind_is_one_line(design, campaign, seed):
    manifest = campaign / "manifest.json"

    def bad(m):
        from nacgen.montecarlo.store import content_digest
        m["seed"] = seed
        m["sha256"] = content_digest(m)
    _edit_json(manifest, bad, compact=False)
    assert_one_line_error(run_cli("simulate", design.source, "--case", f"{campaign}:2"),
                          f"{manifest}: seed = {seed!r} is not an integer")


def test_a_resume_that_fails_leaves_runs_csv_and_its_summary_consistent(design, campaign):
    summary = json.loads((campaign / "summary.json").read_text())
    table = (campaign / "runs.csv").read_bytes()
    assert summary["runs_csv_sha256"] == hashlib.sha256(table).hexdigest()
    path = chunk_path(campaign, 1)
    header = json.loads(path.read_text())["columns"]

    def poison(record):  # a value the summary cannot take, in a consistent file
        from nacgen.montecarlo.store import content_digest
        record["rows"][0][header.index("rms_error")] = "abc"
        record["sha256"] = content_digest(record)
    _edit_json(path, poison)
    assert_one_line_error(_resume(design, campaign), "do not summarise")
    assert (campaign / "runs.csv").read_bytes() == table
    assert json.loads((campaign / "summary.json").read_text()) == summary


SLOW_CAMPAIGN = """
import sys
from dataclasses import replace
from nacgen import pipeline
from nacgen.montecarlo import ClusterOptions, campaign_spec, run_campaign
from nacgen.montecarlo.task import with_options
design = pipeline.prepare(sys.argv[1])
spec = campaign_spec(design, 6, 2, 1)
spec = replace(spec, task=with_options(spec.task, "tests.mc_faults:Slow", seconds=1.0))
run_campaign(spec, design, sys.argv[2], cluster=ClusterOptions(inline=True), progress=False)
"""


def _running_campaign(design, out) -> subprocess.Popen:
    """A child running SLOW_CAMPAIGN into ``out``, returned once its manifest is written."""
    child = subprocess.Popen([sys.executable, "-c", SLOW_CAMPAIGN, str(design.source),
                              str(out)], cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    deadline = time.monotonic() + 300  # preparing the design takes a while on a busy machine
    while not (out / "manifest.json").is_file():
        if child.poll() is not None or time.monotonic() > deadline:
            child.kill()
            pytest.fail("the slow campaign did not start")
        time.sleep(0.05)
    return child


def test_two_campaigns_on_one_out_do_not_overwrite_each_other(design, tmp_path):
    out = tmp_path / "shared"
    child = _running_campaign(design, out)
    try:
        other = run_cli("montecarlo", design.source, "--runs", 4, "--seed", 9, "--out", out,
                        "--inline", "--quiet")
        assert_one_line_error(other, f"is being written by process {child.pid}")
        assert child.wait(timeout=120) == 0
    finally:
        child.kill()
    manifest = json.loads((out / "manifest.json").read_text())
    assert (manifest["seed"], manifest["n_runs"]) == (2, 6)
    assert len(list((out / "chunks").glob("chunk-*.json"))) == 6


def test_a_resume_while_the_campaign_runs_is_refused(design, tmp_path):
    """A second writer of a running campaign's folder (a resume of the same campaign) is
    refused, not run beside the first, both writing the same chunks."""
    from nacgen.errors import NacgenError
    from nacgen.montecarlo.task import with_options

    out = tmp_path / "running"
    child = _running_campaign(design, out)
    spec = campaign_spec(design, 6, 2, 1)  # SLOW_CAMPAIGN's
    spec = replace(spec, task=with_options(spec.task, "tests.mc_faults:Slow", seconds=1.0))
    try:
        with pytest.raises(NacgenError, match=f"is being written by process {child.pid}"):
            run_campaign(spec, design, out, cluster=ClusterOptions(inline=True),
                         resume=True, progress=False)
        assert child.poll() is None  # refused while the campaign ran, not after it
        assert child.wait(timeout=120) == 0
    finally:
        child.kill()
    assert len(list((out / "chunks").glob("chunk-*.json"))) == 6
