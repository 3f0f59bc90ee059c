"""What a command may write where: every output checked and locked before the work.

A command claims its outputs first (:func:`claim_folder`, :func:`claim_file`,
:func:`claim_into`), before it prepares, generates, compiles or simulates anything,
and keeps the claim (the lock of :func:`nacgen.fileio.output_lock`) until it has
written them. A claim refuses, in one line, a target that nacgen did not write:

* a folder output (``generate``, ``validate``, ``simulate --out``, ``target --out``)
  replaces a folder only when nacgen wrote it for the same kind of output: never a
  file, a folder with other content, or a generated folder given as a results folder
  (nor results given as a generated folder);
* a folder of figures that accumulates (``margin --out``, ``demo --out``) takes new files
  beside whatever is there, and replaces a file only when nacgen wrote it there and it is
  unchanged since (its digest in the folder's manifest);
* a file output (``tune --out``, ``simulate --plot``) replaces no existing file, except a
  figure nacgen wrote (a PNG carrying :data:`PNG_SOFTWARE`).

``force=True`` (``--force``) writes anyway. Nothing is removed beyond what a folder
output replaces as a whole.
"""

from __future__ import annotations

import contextlib
import io
import json
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path

from nacgen import __version__
from nacgen.errors import GenerationError
from nacgen.fileio import (
    MANIFEST,
    digests,
    folder_kind,
    output_lock,
    read_manifest,
    replaceable,
    write_file,
)

#: The kinds of output folder (the ``kind`` of their manifest).
GENERATED, VALIDATION, SIMULATION, TARGET, MARGINS, DEMO, FIGURES = (
    "generated", "validation", "simulation", "target", "margins", "demo", "figures")
#: The ``Software`` text of every PNG nacgen writes (how it knows its own figures).
PNG_SOFTWARE = f"nacgen {__version__}"
#: Metadata for ``Figure.savefig(..., metadata=PNG_METADATA)``.
PNG_METADATA = {"Software": PNG_SOFTWARE}
_PNG = b"\x89PNG\r\n\x1a\n"
_FORCE = "or pass --force"


@contextlib.contextmanager
def claim_folder(target: str | Path, kind: str, force: bool = False,
                 names: set[str] | None = None) -> Iterator[Path]:
    """Lock folder output ``target`` and check that it may be replaced by a ``kind``
    folder (of the files ``names``, when known).

    Raises
    ------
    GenerationError
        It must not be replaced (:func:`nacgen.fileio.replaceable`), or another
        process is writing it.
    """
    target = Path(target)
    with output_lock(target):
        replaceable(target, names, kind, force)
        yield target


def png_bytes(fig, dpi: int) -> bytes:
    """A matplotlib figure as PNG bytes, marked as nacgen's (:data:`PNG_SOFTWARE`)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, metadata=PNG_METADATA)
    return buffer.getvalue()


def written_png(path: Path) -> bool:
    """Whether ``path`` is a PNG nacgen wrote (its ``Software`` text chunk)."""
    try:
        with open(path, "rb") as f:
            head = f.read(1 << 16)
    except OSError:
        return False
    return head.startswith(_PNG) and b"tEXtSoftware\x00nacgen " in head


@contextlib.contextmanager
def claim_file(path: str | Path, force: bool = False,
               ours: Callable[[Path], bool] | None = None, option: str = "--out"
               ) -> Iterator[Path]:
    """Lock file output ``path``; refuse it if it exists (a folder, or a file ``ours``
    does not recognise as nacgen's), unless ``force``.

    Raises
    ------
    GenerationError
        One line naming the file.
    """
    path = Path(path)
    with output_lock(path):
        if path.is_dir():
            raise GenerationError(f"{option} {path} is a folder: name a file")
        if path.exists() and not force and not (ours is not None and ours(path)):
            raise GenerationError(f"{option} {path} exists and nacgen did not write it: choose "
                                  f"another file, remove it, {_FORCE} to replace it")
        if not path.parent.is_dir() and path.parent.exists():
            raise GenerationError(f"{option} {path}: {path.parent} is not a folder")
        yield path


def _into_refusal(folder: Path, kind: str, names: set[str]) -> str | None:
    """Why files ``names`` must not be written into the ``kind`` folder ``folder``."""
    if not folder.exists() and not folder.is_symlink():
        return None
    if folder.is_symlink() or not folder.is_dir():
        return f"{folder} exists and is not a folder"
    found = read_manifest(folder)
    there = folder_kind(found) if found else None
    if found is not None and there not in (None, kind):
        return f"{folder} is a {there} folder nacgen wrote, not a {kind} folder"
    listed = found.get("files", {}) if found else {}
    for name in sorted(names):
        path = folder / name
        if path.exists() and (name not in listed or not path.is_file()
                              or digests({name: path.read_bytes()})[name] != listed[name]):
            return f"{path} exists and nacgen did not write it there (or it changed since)"
    return None


@contextlib.contextmanager
def claim_into(folder: str | Path, kind: str, names: set[str], force: bool = False
               ) -> Iterator[Path]:
    """Lock the accumulating ``kind`` folder ``folder`` and check that ``names`` may be
    written into it (:func:`write_into`).

    Raises
    ------
    GenerationError
        One line: the folder is a file or another kind of nacgen folder, or a file of
        ``names`` is there and nacgen did not write it.
    """
    folder = Path(folder)
    with output_lock(folder):
        why = None if force else _into_refusal(folder, kind, names)
        if why:
            raise GenerationError(f"{why}: choose another --out, remove it, {_FORCE}")
        yield folder


def write_into(folder: str | Path, files: Mapping[str, bytes], kind: str,
               force: bool = False) -> list[Path]:
    """Write ``files`` into the accumulating ``kind`` folder ``folder`` (each file
    atomically), keeping what else is there; the manifest lists what nacgen wrote.

    Raises
    ------
    GenerationError
        :func:`claim_into` refuses, or a file cannot be written.
    """
    folder = Path(folder)
    with claim_into(folder, kind, set(files), force):
        found = read_manifest(folder) or {}
        listed = {k: v for k, v in found.get("files", {}).items() if (folder / k).is_file()}
        written = [write_file(folder / name, data) for name, data in files.items()]
        record = {"written_by": "nacgen", "kind": kind, "files": {**listed, **digests(files)}}
        write_file(folder / MANIFEST, json.dumps(record, indent=1) + "\n")
    return written
