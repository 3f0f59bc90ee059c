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
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from nacgen.fileio import MANIFEST as FOLDER_MANIFEST
from nacgen.fileio import write_file
from nacgen.montecarlo.errors import CampaignMismatchError, ChunkError
from nacgen.montecarlo.spec import CampaignSpec
from nacgen.montecarlo.task import ChunkResult, Scalar

MANIFEST = "manifest.json"
FORMAT = "nacgen-montecarlo/1"
#: What a campaign folder may hold besides the manifest.
OUTPUTS = {"chunks", "runs.csv", "summary.json", "summary.md", "figures", FOLDER_MANIFEST}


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
        raise CampaignMismatchError(f"cannot read {path} ({exc})") from None
    if not isinstance(found, dict) or found.get("format") != FORMAT:
        raise CampaignMismatchError(f"{path} is not a nacgen campaign manifest")
    return found


def write_manifest(out_dir: Path, spec: CampaignSpec, record: dict[str, Any]) -> None:
    """Start a campaign folder: its manifest (identity and ``record``'s readable facts)."""
    manifest = {"format": FORMAT, "campaign_id": spec.campaign_id(), **spec.identity(),
                "n_chunks": spec.n_chunks, **record}
    write_file(out_dir / MANIFEST, json.dumps(manifest, indent=2) + "\n")


def check_folder(out_dir: Path, spec: CampaignSpec, resume: bool) -> set[int] | None:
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

    Raises
    ------
    CampaignMismatchError
        ``out_dir`` holds another campaign, a campaign without ``resume``, or files
        that are no campaign's.
    """
    found = read_manifest(out_dir)
    if found is not None:
        if not resume:
            raise CampaignMismatchError(f"{out_dir} holds a campaign already: --resume "
                                        "finishes it, or choose another --out")
        for key, value in spec.identity().items():
            if found.get(key) != value:
                what = "the design, its library or its uncertainty model" \
                    if key == "task_sha256" else key
                raise CampaignMismatchError(f"cannot resume: {what} differs from the campaign "
                                            f"in {out_dir} ({key} {found.get(key)!r} there, "
                                            f"{value!r} now)")
    else:
        foreign = sorted(p.name for p in out_dir.iterdir()
                         if p.name not in OUTPUTS and not p.name.startswith(".nacgen-")) \
            if out_dir.is_dir() else []
        if foreign:
            raise CampaignMismatchError(f"{out_dir} holds files that are no campaign's (e.g. "
                                        f"{foreign[0]!r}): choose another --out")
        return None
    return {i for i in range(spec.n_chunks) if chunk_path(out_dir, i).is_file()
            and read_chunk(out_dir, spec, i) is not None}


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
        raise ChunkError(f"cannot read {path} ({exc})") from None
    chunk = spec.chunk(index)
    if record.get("campaign_id") != spec.campaign_id():
        raise CampaignMismatchError(f"{path} belongs to campaign {record.get('campaign_id')}, "
                                    f"not {spec.campaign_id()}")
    if (record.get("start"), record.get("count"), len(record.get("rows", ()))) != \
            (chunk.start, chunk.count, chunk.count):
        raise ChunkError(f"{path} does not hold runs {chunk.start}.."
                         f"{chunk.start + chunk.count - 1}")
    return tuple(record["columns"]), record["rows"], record.get("timing", {}).get("numpy")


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
    """Merge every chunk, in run order, into ``runs.csv``; the table's columns and rows.

    Raises
    ------
    ChunkError
        Chunks of different columns, or sampled by different NumPy versions
        (Generator streams are stable only within one version).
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
    write_file(out_dir / "runs.csv", csv_text(columns or (), rows))
    return columns or (), rows


def read_table(path: Path) -> tuple[list[str], list[list[str]]]:
    """The header and the rows (as text) of a ``runs.csv``."""
    with open(path, newline="", encoding="utf-8") as f:
        lines = list(csv.reader(f))
    return lines[0], lines[1:]
