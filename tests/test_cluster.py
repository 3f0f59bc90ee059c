"""The Dask clusters nacgen runs on: a local cluster no other process can enter, a tls://
scheduler reached with its certificates, scheduler addresses and worker counts checked
before anything starts (nacgen.montecarlo.connect)."""

from __future__ import annotations

import io
import os
import subprocess
import sys
from dataclasses import replace

import pytest

from nacgen.montecarlo import ClusterOptions, campaign_spec, usable_cores
from nacgen.montecarlo.cluster import open_executor
from nacgen.montecarlo.task import with_options
from tests.helpers import ROOT, assert_one_line_error, run_cli, short_r50

#: A process of the same machine without the campaign's credentials: it tries a Dask
#: client as given, one with credentials of its own, a TLS connection that presents no
#: certificate and a plain TCP one, and if any gets in, runs code in the scheduler.
FOREIGN = """
import asyncio, ssl, sys
from distributed import Client
from distributed.comm import connect
from distributed.security import Security
address, marker = sys.argv[1], sys.argv[2]

def attack():
    with open(marker, "w") as f:
        f.write("ran in the scheduler")

def client(a, **kw):
    c = Client(a, timeout="4s", set_as_default=False, **kw)
    c.run_on_scheduler(attack)
    return "connected"

async def bare(a):
    ctx = ssl.create_default_context()
    ctx.check_hostname, ctx.verify_mode = False, ssl.CERT_NONE
    comm = await connect(a, timeout=4, ssl_context=ctx)
    await comm.write({"op": "identity"})
    await comm.read()
    return "connected"

tries = {"as given": lambda: client(address),
         "own credentials": lambda: client(address, security=Security.temporary()),
         "tls without a certificate": lambda: asyncio.run(bare(address)),
         "plain tcp": lambda: client(address.replace("tls://", "tcp://"))}
for label, attempt in tries.items():
    try:
        print(label, attempt())
    except Exception as exc:
        print(label, "refused", type(exc).__name__)
"""


@pytest.fixture(scope="module")
def design(tmp_path_factory):
    """The R-50 design with 1 s runs, its generated C in its own project folder."""
    return short_r50(tmp_path_factory.mktemp("cl"))


def test_a_foreign_client_cannot_enter_a_running_campaigns_scheduler(design, tmp_path):
    spec = campaign_spec(design, 8, 3, 2)
    spec = replace(spec, task=with_options(spec.task, "tests.mc_faults:Slow", seconds=1.0))
    marker = tmp_path / "entered"
    with open_executor(ClusterOptions(workers=1), io.StringIO()) as executor:
        executor.prepare(spec.task)
        results = executor.run(spec.task, [spec.chunk(i) for i in range(spec.n_chunks)])
        first = next(results)  # the campaign is running
        foreign = subprocess.run([sys.executable, "-c", FOREIGN, executor.address, str(marker)],
                                 capture_output=True, text=True, timeout=120, cwd=ROOT,
                                 env={**os.environ, "PYTHONPATH": str(ROOT)})
        rest = list(results)
    assert executor.address.startswith("tls://127.0.0.1:"), executor.address
    lines = foreign.stdout.strip().splitlines()
    assert len(lines) == 4, foreign.stdout + foreign.stderr
    assert all(" refused " in line for line in lines), foreign.stdout
    assert not marker.exists()
    assert len(rest) + 1 == spec.n_chunks and first.rows  # the campaign itself went on


@pytest.fixture(scope="module")
def tls_cluster(tmp_path_factory):
    """A running TLS cluster of its own credentials; the PEM files a client needs."""
    from distributed import LocalCluster
    from distributed.security import Security

    security = Security.temporary()
    folder = tmp_path_factory.mktemp("certs")
    files = {}
    for name, text in (("ca", security.tls_ca_file), ("cert", security.tls_client_cert),
                       ("key", security.tls_client_key)):
        files[name] = folder / f"{name}.pem"
        files[name].write_text(text)
        files[name].chmod(0o600)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      protocol="tls://", security=security, dashboard_address=None) as c:
        yield c.scheduler_address, files


def test_a_tls_scheduler_is_reached_with_its_certificates(design, tls_cluster, tmp_path):
    address, files = tls_cluster
    args = ("montecarlo", design.source, "--runs", 4, "--chunk-size", 2, "--quiet",
            "--scheduler", address)
    done = run_cli(*args, "--out", tmp_path / "ok", "--tls-ca-file", files["ca"],
                   "--tls-cert", files["cert"], "--tls-key", files["key"])
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "ok" / "summary.json").is_file()
    assert_one_line_error(run_cli(*args, "--out", tmp_path / "no"), "needs the cluster's "
                          "credentials: --tls-ca-file")
    assert_one_line_error(run_cli(*args, "--out", tmp_path / "key", "--tls-key", files["key"]),
                          "needs --tls-ca-file and --tls-cert")
    assert_one_line_error(run_cli(*args, "--out", tmp_path / "gone", "--tls-ca-file",
                                  tmp_path / "missing.pem", "--tls-cert", files["cert"]),
                          "--tls-ca-file")
    assert not any((tmp_path / d).exists() for d in ("no", "key", "gone"))


@pytest.mark.parametrize("address, match", [
    ("foo://127.0.0.1:8786", "--scheduler takes tcp://HOST:PORT or tls://HOST:PORT"),
    ("tcp://:::", "write an IPv6 host in brackets"),
    ("garbage", "--scheduler takes tcp://HOST:PORT or tls://HOST:PORT, got 'garbage'"),
    ("tcp://127.0.0.1:99999", "the port must be 1..65535"),
    ("tcp://127.0.0.1:0", "the port must be 1..65535"),
    ("tcp://127.0.0.1", "no port"),
    ("tcp://bad_host!:8786", "is not a host name or address"),
    ("tcp://127.0.0.1:8786/path", "only HOST:PORT may follow"),
    ("tls://127.0.0.1:8786", "needs the cluster's credentials"),
])
@pytest.mark.parametrize("command", ["montecarlo", "tune"])
def test_scheduler_addresses_are_checked_before_anything_starts(design, tmp_path, command,
                                                                address, match):
    args = (("--runs", 2) if command == "montecarlo" else ("--budget", 2))
    result = run_cli(command, design.source, *args, "--scheduler", address, "--out",
                     tmp_path / ("o" if command == "montecarlo" else "o.toml"))
    assert_one_line_error(result, match)
    assert not (tmp_path / "o").exists() and not (tmp_path / "o.toml").exists()


def test_an_unreachable_scheduler_is_one_line(design, tmp_path):
    result = run_cli("montecarlo", design.source, "--runs", 2, "--quiet", "--out",
                     tmp_path / "o", "--scheduler", "tcp://127.0.0.1:1")
    assert_one_line_error(result, "cannot reach the scheduler tcp://127.0.0.1:1")


@pytest.mark.parametrize("command", ["montecarlo", "tune"])
def test_local_workers_beyond_the_usable_cores_are_refused(design, tmp_path, command):
    args = (("--runs", 2) if command == "montecarlo" else ("--budget", 2))
    many = usable_cores() + 1
    result = run_cli(command, design.source, *args, "--workers", many, "--out",
                     tmp_path / ("o" if command == "montecarlo" else "o.toml"))
    assert_one_line_error(result, f"--workers {many}: this machine gives nacgen")
    with pytest.raises(Exception, match="at most"):
        ClusterOptions(workers=1000)
