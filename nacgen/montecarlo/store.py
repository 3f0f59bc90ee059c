"""The campaign folder: manifest, one file per finished chunk, the merged ``runs.csv``.

::

    manifest.json               the campaign's identity (seed, N, chunk size, task digest)
    chunks/chunk-000012.json    one per finished chunk, written atomically as it completes
    runs.csv                    one row per run, in index order
    summary.json, summary.md, figures/

Every file goes through :mod:`nacgen.fileio` (temporary sibling, fsync, rename), so
a campaign killed at any instant leaves whole chunk files only, and ``--resume``
computes just the missing ones. Values are kept as JSON (floats round-trip
exactly) and the CSV is formatted from them by one function, so the merged table
is byte-identical however and whenever its chunks were computed.

The manifest and every chunk carry the SHA-256 of their content (``sha256``), and the
manifest's ``campaign_id`` is the hash of its identity: ``--resume`` and ``--case``
refuse, in one line naming the file, a file whose content does not match (edited or
corrupted), and one whose values are not of their kind. ``summary.json`` carries the
SHA-256 of the ``runs.csv`` it summarises, and is written last: a summary present is
the summary of the table beside it.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from nacgen import limits
from nacgen.fileio import MANIFEST as FOLDER_MANIFEST
from nacgen.fileio import write_file
from nacgen.montecarlo.errors import CampaignMismatchError, ChunkError
from nacgen.montecarlo.spec import CampaignSpec, campaign_id
from nacgen.montecarlo.task import ChunkResult, Scalar

MANIFEST = "manifest.json"
FORMAT = "nacgen-montecarlo/2"
#: Formats read: 1 (no digests; its campaign_id still checks its identity) and 2.
FORMATS = ("nacgen-montecarlo/1", FORMAT)
#: What a campaign folder may hold besides the manifest.
OUTPUTS = {"chunks", "runs.csv", "summary.json", "summary.md", "figures", FOLDER_MANIFEST}
#: The manifest's identity keys: (key, lowest value, highest value) of each integer.
_INTEGERS = (("seed", 0, None), ("n_runs", 1, limits.MAX_RUNS),
             ("chunk_size", 1, limits.MAX_CHUNK_SIZE))
_EDITED = "edited or corrupted: restore it, or start the campaign again in another --out"


def content_digest(record: dict[str, Any]) -> str:
    """SHA-256 of a record's JSON without its ``sha256`` key (NaN allowed, keys sorted)."""
    body = {k: v for k, v in record.items() if k != "sha256"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _verified(path: Path, record: dict[str, Any], required: bool) -> None:
    """``record``'s ``sha256`` matches its content (absent: only where not ``required``)."""
    found = record.get("sha256")
    if found is None and not required:
        return
    if found != content_digest(record):
        raise CampaignMismatchError(f"{path}: its content does not match its digest ({_EDITED})")


def chunk_path(out_dir: Path, index: int) -> Path:
    """The file of chunk ``index``."""
    return out_dir / "chunks" / f"chunk-{index:06d}.json"


def read_manifest(out_dir: Path) -> dict[str, Any] | None:
    """The manifest of the campaign in ``out_dir`` (None when there is none).

    Raises
    ------
    CampaignMismatchError
        It cannot be read or is not a campaign manifest.
    """
    path = out_dir / MANIFEST
    if not path.is_file():
        return None
    try:
        found = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise CampaignMismatchError(f"cannot read {path} ({str(exc).splitlines()[0]})"
                                    ) from None
    if not isinstance(found, dict) or found.get("format") not in FORMATS:
        raise CampaignMismatchError(f"{path} is not a nacgen campaign manifest")
    _verified(path, found, required=found["format"] == FORMAT)
    for key, low, high in _INTEGERS:
        value = found.get(key)
        if isinstance(value, bool) or not isinstance(value, int) or value < low \
                or (high is not None and value > high):
            raise CampaignMismatchError(f"{path}: {key} = {value!r} is not an integer in "
                                        f"{low}..{high if high is not None else ''} ({_EDITED})")
    for key in ("task_sha256", "model_sha256", "campaign_id"):
        if not isinstance(found.get(key), str):
            raise CampaignMismatchError(f"{path}: {key} = {found.get(key)!r} is not a digest "
                                        f"({_EDITED})")
    identity = {k: found[k] for k in ("seed", "n_runs", "chunk_size", "task_sha256")}
    if found["campaign_id"] != campaign_id(identity):
        raise CampaignMismatchError(f"{path}: its campaign_id does not match its seed, runs, "
                                    f"chunk size and task ({_EDITED})")
    return found


def write_manifest(out_dir: Path, spec: CampaignSpec, record: dict[str, Any]) -> None:
    """Start a campaign folder: its manifest (identity and ``record``'s readable facts)."""
    manifest = {"format": FORMAT, "campaign_id": spec.campaign_id(), **spec.identity(),
                "n_chunks": spec.n_chunks, **record}
    manifest["sha256"] = content_digest(manifest)
    write_file(out_dir / MANIFEST, json.dumps(manifest, indent=2) + "\n")


def check_folder(out_dir: Path, spec: CampaignSpec, resume: bool, force: bool = False
                 ) -> set[int] | None:
    """Check the campaign folder; the chunk numbers already done (None: a new campaign).

    Parameters
    ----------
    out_dir : Path
        The campaign folder.
    spec : CampaignSpec
        The campaign.
    resume : bool
        Finish the campaign found in ``out_dir``; without it a folder holding one
        is refused.
    force : bool
        Write a new campaign beside files that are no campaign's.

    Raises
    ------
    CampaignMismatchError
        ``out_dir`` holds another campaign, a campaign without ``resume``, or files
        that are no campaign's.
    """
    check_target(out_dir, resume, force)
    found = read_manifest(out_dir)
    if found is not None:
        for key, value in spec.identity().items():
            if found.get(key) != value:
                what = "the design, its library or its uncertainty model" \
                    if key == "task_sha256" else key
                raise CampaignMismatchError(f"cannot resume: {what} differs from the campaign "
                                            f"in {out_dir} ({key} {found.get(key)!r} there, "
                                            f"{value!r} now)")
    else:
        return None
    return {i for i in range(spec.n_chunks) if chunk_path(out_dir, i).is_file()
            and read_chunk(out_dir, spec, i) is not None}


def check_target(out_dir: Path, resume: bool, force: bool = False) -> None:
    """What a campaign folder must be before anything is computed: a folder (or nothing),
    holding this campaign only with ``resume``, no files of others unless ``force``.

    Raises
    ------
    CampaignMismatchError
        One line naming the folder (or its manifest).
    """
    if out_dir.is_symlink() or (out_dir.exists() and not out_dir.is_dir()):
        raise CampaignMismatchError(f"--out {out_dir} exists and is not a folder: choose "
                                    "another --out")
    found = read_manifest(out_dir)
    if found is not None and not resume:
        raise CampaignMismatchError(f"{out_dir} holds a campaign already: --resume "
                                    "finishes it, or choose another --out")
    if found is None:
        if resume and out_dir.is_dir() and (out_dir / "chunks").is_dir():
            raise CampaignMismatchError(f"cannot resume: {out_dir} holds chunks but no "
                                        f"{MANIFEST}")
        foreign = sorted(p.name for p in out_dir.iterdir()
                         if p.name not in OUTPUTS and not p.name.startswith(".nacgen-")) \
            if out_dir.is_dir() else []
        if foreign and not force:
            raise CampaignMismatchError(f"{out_dir} holds files that are no campaign's (e.g. "
                                        f"{foreign[0]!r}): choose another --out, or --force "
                                        "to write the campaign beside them")


def write_chunk(out_dir: Path, spec: CampaignSpec, result: ChunkResult) -> None:
    """Write one finished chunk atomically, after checking it holds its runs."""
    chunk = spec.chunk(result.index)
    indices = [row[0] for row in result.rows]
    if indices != list(chunk.indices):
        raise ChunkError(f"chunk {chunk.index}: rows of runs {indices[:3]}..., expected "
                         f"{chunk.start}..{chunk.start + chunk.count - 1}")
    record = {"campaign_id": spec.campaign_id(), "chunk": chunk.index, "start": chunk.start,
              "count": chunk.count, "columns": list(result.columns),
              "rows": [list(r) for r in result.rows], "timing": result.timing}
    record["sha256"] = content_digest(record)
    write_file(chunk_path(out_dir, chunk.index), json.dumps(record, separators=(",", ":")))


def read_chunk(out_dir: Path, spec: CampaignSpec, index: int
               ) -> tuple[tuple[str, ...], list[list[Scalar]], str | None]:
    """Columns, rows and the sampling NumPy version of chunk ``index``, checked.

    Raises
    ------
    ChunkError, CampaignMismatchError
        The file is unreadable, of another campaign, or holds other runs.
    """
    path = chunk_path(out_dir, index)
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ChunkError(f"cannot read {path} ({str(exc).splitlines()[0]})") from None
    if not isinstance(record, dict):
        raise ChunkError(f"{path} is not a chunk of a nacgen campaign ({_EDITED})")
    chunk = spec.chunk(index)
    if record.get("campaign_id") != spec.campaign_id():
        raise CampaignMismatchError(f"{path} belongs to campaign {record.get('campaign_id')!r}, "
                                    f"not {spec.campaign_id()}")
    _verified(path, record, required=True)
    rows, columns = record.get("rows"), record.get("columns")
    if (record.get("start"), record.get("count")) != (chunk.start, chunk.count) \
            or not isinstance(rows, list) or len(rows) != chunk.count:
        raise ChunkError(f"{path} does not hold runs {chunk.start}.."
                         f"{chunk.start + chunk.count - 1} ({_EDITED})")
    if not isinstance(columns, list) or not all(isinstance(c, str) for c in columns):
        raise ChunkError(f"{path}: its columns are not a list of names ({_EDITED})")
    for j, row in enumerate(rows):
        if not isinstance(row, list) or len(row) != len(columns) or row[0] != chunk.start + j \
                or not all(v is None or isinstance(v, (bool, int, float, str)) for v in row):
            raise ChunkError(f"{path}: row {j} is not run {chunk.start + j} with one value per "
                             f"column ({_EDITED})")
    timing = record.get("timing")
    return tuple(columns), rows, timing.get("numpy") if isinstance(timing, dict) else None


def format_value(value: Scalar) -> str:
    """The CSV text of one value: ``true``/``false``, ints, ``repr`` of floats, strings."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def csv_text(columns: Sequence[str], rows: Iterable[Sequence[Scalar]]) -> str:
    """The CSV text of a table (a header line, ``\\n`` line ends, minimal quoting)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow([format_value(v) for v in row])
    return buf.getvalue()


def merge(out_dir: Path, spec: CampaignSpec) -> tuple[tuple[str, ...], list[list[Scalar]]]:
    """Read every chunk, checked, in run order: the table's columns and rows (the text of
    ``runs.csv`` is :func:`csv_text` of them; nothing is written here).

    Raises
    ------
    ChunkError
        A chunk that does not check (:func:`read_chunk`), chunks of different columns,
        or sampled by different NumPy versions (Generator streams are stable only within
        one version).
    """
    columns: tuple[str, ...] | None = None
    rows: list[list[Scalar]] = []
    versions: dict[str | None, int] = {}
    for i in range(spec.n_chunks):
        cols, chunk_rows, version = read_chunk(out_dir, spec, i)
        if columns is None:
            columns = cols
        elif cols != columns:
            raise ChunkError(f"chunk {i} has other columns than chunk 0")
        versions.setdefault(version, i)
        rows.extend(chunk_rows)
    if len(versions) > 1:
        raise ChunkError(f"chunks were sampled by NumPy {', '.join(map(str, versions))}: the "
                         "table would not be reproducible; install one NumPy on every worker")
    return columns or (), rows
