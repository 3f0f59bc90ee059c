"""Reaching a Dask cluster: a private local cluster, or a running scheduler by its address.

* :func:`local_cluster` starts a ``LocalCluster`` on 127.0.0.1 whose every connection
  (client, scheduler, nannies, workers) is TLS with credentials made for it alone
  (``distributed.security.Security.temporary()``: a self-signed certificate and key held
  in this process's memory, both ends verified). A process without them, of another user
  or of this one, is refused at the handshake, so it cannot run code in the scheduler or
  the workers (a plain ``tcp://`` Dask cluster on 127.0.0.1 runs code for any local
  process that connects).
* :func:`scheduler_address` checks a ``--scheduler`` address before anything is started:
  ``tcp://HOST:PORT`` or ``tls://HOST:PORT`` (HOST a name, an IPv4 address or an IPv6
  address in brackets; PORT 1..65535); a ``tls://`` scheduler needs the certificate
  options (:class:`TLSFiles`).
* :func:`connect` reaches a running scheduler (10 s at most), :func:`check_workers` caps
  the local workers at the usable cores.

Every refusal is a one-line :class:`~nacgen.montecarlo.errors.CampaignError`.
"""

from __future__ import annotations

import ipaddress
import os
import re
from dataclasses import dataclass
from pathlib import Path

from nacgen.montecarlo.errors import CampaignError

#: The schemes ``--scheduler`` takes.
SCHEMES = ("tcp", "tls")
#: How long :func:`connect` waits for a scheduler.
CONNECT_TIMEOUT_S = 10
_HOSTNAME = re.compile(r"(?=.{1,253}$)[A-Za-z0-9]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?"
                       r"(\.[A-Za-z0-9]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?)*\.?")
_FORMS = "tcp://HOST:PORT or tls://HOST:PORT"


def usable_cores() -> int:
    """CPUs this process may run on: ``len(os.sched_getaffinity(0))`` (else ``cpu_count``)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def check_workers(workers: int | None, scheduler: str | None) -> None:
    """Refuse a local cluster of more worker processes than usable cores.

    Raises
    ------
    CampaignError
        ``workers`` below 1, or (no ``scheduler``) above :func:`usable_cores`.
    """
    if workers is None:
        return
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise CampaignError(f"--workers must be >= 1, got {workers!r}")
    cores = usable_cores()
    if scheduler is None and workers > cores:
        raise CampaignError(f"--workers {workers}: this machine gives nacgen {cores} usable "
                            f"core(s), so at most {cores} local worker processes (more runs "
                            "no faster); for more, start a cluster and pass --scheduler")


@dataclass(frozen=True)
class TLSFiles:
    """The certificate options of a ``tls://`` scheduler (PEM files, as Dask takes them).

    Attributes
    ----------
    ca_file : str
        The certificate authority the scheduler's certificate is signed by.
    cert : str
        This client's certificate (with its key, unless ``key`` is given).
    key : str or None
        This client's private key.
    """

    ca_file: str
    cert: str
    key: str | None = None

    def check(self) -> None:
        """Each file readable.

        Raises
        ------
        CampaignError
            One is missing or unreadable (named).
        """
        for option, path in (("--tls-ca-file", self.ca_file), ("--tls-cert", self.cert),
                             ("--tls-key", self.key)):
            if path is None:
                continue
            try:
                with open(path, "rb") as f:
                    f.read(1)
            except OSError as exc:
                raise CampaignError(f"{option} {path}: cannot read it ({exc.strerror})"
                                    ) from None

    def security(self):
        """The ``distributed.security.Security`` of a client of this cluster."""
        from distributed.security import Security

        return Security(tls_ca_file=self.ca_file, tls_client_cert=self.cert,
                        tls_client_key=self.key, require_encryption=True)


def tls_files(ca_file: str | None, cert: str | None, key: str | None) -> TLSFiles | None:
    """The certificate options as :class:`TLSFiles` (None when none is given).

    Raises
    ------
    CampaignError
        Some but not ``--tls-ca-file`` and ``--tls-cert`` both.
    """
    if ca_file is None and cert is None and key is None:
        return None
    if ca_file is None or cert is None:
        raise CampaignError("a tls:// scheduler needs --tls-ca-file and --tls-cert (and "
                            "--tls-key unless the certificate file holds the key)")
    return TLSFiles(str(ca_file), str(cert), None if key is None else str(key))


def _host(text: str, address: str) -> str:
    if text.startswith("["):
        inner = text[1:-1] if text.endswith("]") else ""
        try:
            ipaddress.IPv6Address(inner)
        except ValueError:
            raise CampaignError(f"--scheduler {address!r}: {text!r} is not an IPv6 address in "
                                f"brackets ({_FORMS})") from None
        return text
    if ":" in text:
        raise CampaignError(f"--scheduler {address!r}: write an IPv6 host in brackets, "
                            f"tcp://[::1]:8786 ({_FORMS})")
    if not text or not _HOSTNAME.fullmatch(text):
        raise CampaignError(f"--scheduler {address!r}: {text!r} is not a host name or address "
                            f"({_FORMS})")
    return text


def scheduler_address(address: str, tls: TLSFiles | None = None) -> str:
    """``address`` when it is a scheduler address nacgen can use with ``tls``.

    Raises
    ------
    CampaignError
        Not of the form ``tcp://HOST:PORT`` or ``tls://HOST:PORT``, a port outside
        1..65535, a ``tls://`` address without certificate options or certificate
        options for a ``tcp://`` one.
    """
    if not isinstance(address, str):
        raise CampaignError(f"--scheduler takes {_FORMS}, got {address!r}")
    scheme, sep, rest = address.partition("://")
    if not sep or scheme not in SCHEMES:
        raise CampaignError(f"--scheduler takes {_FORMS}, got {address!r}")
    if any(c in rest for c in "/?#@ ") or rest.count("]") > 1:
        raise CampaignError(f"--scheduler {address!r}: only HOST:PORT may follow "
                            f"{scheme}:// ({_FORMS})")
    host, colon, port = rest.rpartition(":")
    if not colon or (host.startswith("[") and not host.endswith("]")):
        raise CampaignError(f"--scheduler {address!r}: no port ({_FORMS})")
    _host(host, address)
    if not port.isdigit() or not 1 <= int(port) <= 65535:
        raise CampaignError(f"--scheduler {address!r}: the port must be 1..65535, got "
                            f"{port!r}")
    if scheme == "tls" and tls is None:
        raise CampaignError(f"--scheduler {address}: a tls:// scheduler needs the cluster's "
                            "credentials: --tls-ca-file CA.pem --tls-cert CERT.pem "
                            "[--tls-key KEY.pem]")
    if scheme == "tcp" and tls is not None:
        raise CampaignError(f"--scheduler {address}: --tls-ca-file, --tls-cert and --tls-key "
                            "are for a tls:// scheduler")
    if tls is not None:
        tls.check()
    return address


def one_line(exc: BaseException) -> str:
    """``Type: first line`` of an exception (a Dask error's traceback text dropped)."""
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def connect(address: str, tls: TLSFiles | None = None):
    """A ``distributed.Client`` of the running scheduler at ``address``.

    Raises
    ------
    CampaignError
        A bad address (:func:`scheduler_address`), or no scheduler answers within
        :data:`CONNECT_TIMEOUT_S`, or it refuses the credentials.
    """
    from distributed import Client

    scheduler_address(address, tls)
    kwargs = {"security": tls.security()} if tls is not None else {}
    try:
        return Client(address, set_as_default=False, timeout=f"{CONNECT_TIMEOUT_S}s", **kwargs)
    except Exception as exc:  # noqa: BLE001 - OSError, TimeoutError, a refused handshake
        raise CampaignError(f"cannot reach the scheduler {address}: {one_line(exc)}"
                            ) from None


def local_cluster(n_workers: int, env: dict[str, str], *, dashboard: bool = False,
                  local_directory: str | Path | None = None, **kwargs):
    """A private ``LocalCluster`` on 127.0.0.1 (TLS, temporary credentials) and its client.

    One single-threaded worker process per requested worker, each with ``env``; the
    profiler off (it samples every thread's stack every 10 ms).

    Raises
    ------
    CampaignError
        The cluster does not start (its first line).
    """
    import dask
    from distributed import Client, LocalCluster
    from distributed.security import Security

    try:
        security = Security.temporary()
    except ImportError as exc:  # the cryptography package
        raise CampaignError(f"a private local cluster needs {exc}") from None
    cluster = None
    try:
        with dask.config.set({"distributed.worker.profile.enabled": False}):
            cluster = LocalCluster(
                n_workers=n_workers, threads_per_worker=1, processes=True,
                host="127.0.0.1", protocol="tls://", security=security,
                dashboard_address=":0" if dashboard else None, env=dict(env),
                local_directory=None if local_directory is None else str(local_directory),
                **kwargs)
        return cluster, Client(cluster, set_as_default=False)
    except (OSError, TimeoutError, RuntimeError) as exc:
        if cluster is not None:
            cluster.close()
        raise CampaignError(f"cannot start a local cluster: {one_line(exc)}") from None
