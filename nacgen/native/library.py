"""The shared library of a design: compiled once per content, cached, verified before use.

The library's file name contains a hash of the sources, flags and compiler, so a
regenerated library never shares a path with one already loaded in the
process (ctypes would silently return the old code). The cache does not trust
file names: beside every library it records (``<library>.json``) the sources'
hash and the SHA-256 of the library file it compiled, and a cached library is
used only when both match; a truncated, foreign or corrupted file is rebuilt
before it is ever loaded (so no constructor of it runs). After loading,
:func:`check_identity` compares the design name and the fingerprint of the
design record that the library carries (``NAME_nacgen_identity``) with the
design's own.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import stat
from collections.abc import Sequence
from pathlib import Path

from nacgen.codegen.generate import RECORD_FILE, c_sources
from nacgen.errors import BuildError, GenerationError
from nacgen.fileio import TMP_PREFIX, checkpoint, clean_litter, sweep, write_file
from nacgen.native.toolchain import STRICT_FLAGS, compile_c, find_compiler


def build_dir() -> Path:
    """Where libraries are cached: ``$NACGEN_BUILD_DIR``, else ``$XDG_CACHE_HOME/nacgen``."""
    if os.environ.get("NACGEN_BUILD_DIR"):
        return Path(os.environ["NACGEN_BUILD_DIR"])
    cache = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(cache) / "nacgen"


def _own_group(gid: int) -> bool:
    """Whether group ``gid`` is this user's private group (named as the user, no members)."""
    try:
        import grp
        import pwd

        user = pwd.getpwuid(os.geteuid()).pw_name
        group = grp.getgrgid(gid)
    except (ImportError, KeyError):
        return False
    return gid == os.getegid() and group.gr_name == user and set(group.gr_mem) <= {user}


def check_private(folder: Path) -> None:
    """Refuse a build folder another user can write to: whoever can put a library and its
    build record there runs code in every nacgen process that loads it.

    Raises
    ------
    BuildError
        ``folder`` is owned by another user, or writable by others (or by a group other
        than this user's private one).
    """
    try:
        st = folder.stat()
    except OSError as exc:
        raise BuildError(f"cannot use build folder {folder} ({exc.strerror})") from None
    why = None
    if st.st_uid != os.geteuid():
        why = "is owned by another user"
    elif st.st_mode & stat.S_IWOTH:
        why = f"is writable by every user (mode {stat.S_IMODE(st.st_mode):o})"
    elif st.st_mode & stat.S_IWGRP and not _own_group(st.st_gid):
        why = f"is writable by its group (mode {stat.S_IMODE(st.st_mode):o})"
    if why:
        raise BuildError(f"build folder {folder} {why}: a library put there would run in "
                         f"nacgen; use a folder only you can write (chmod go-w {folder}, or "
                         "NACGEN_BUILD_DIR)")


def source_digest(parts: Sequence[str], sources: Sequence[Path]) -> str:
    """Hex SHA-256 of ``parts`` (compiler, flags) and the bytes of ``sources``.

    Raises
    ------
    BuildError
        A source cannot be read.
    """
    digest = hashlib.sha256()
    for part in parts:
        digest.update(part.encode() + b"\0")
    for src in sources:
        try:
            digest.update(Path(src).read_bytes() + b"\0")
        except OSError as exc:
            raise BuildError(f"cannot read {src} ({exc.strerror})") from None
    return digest.hexdigest()


def file_digest(path: Path) -> str | None:
    """Hex SHA-256 of a file's bytes (None if it cannot be read)."""
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return None


def record_path(lib: Path) -> Path:
    """The build record beside a cached library."""
    return lib.with_name(lib.name + ".json")


def verified(lib: Path, sources_digest: str) -> bool:
    """Whether ``lib`` is the library the cache compiled from sources of this digest."""
    try:
        record = json.loads(record_path(lib).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return (isinstance(record, dict) and record.get("sources") == sources_digest
            and record.get("library") is not None and record.get("library") == file_digest(lib))


def _remove(*paths: Path) -> None:
    for path in paths:
        try:
            path.unlink()
        except FileNotFoundError:
            pass
        except OSError as exc:
            raise BuildError(f"cannot replace {path} in the build folder ({exc.strerror})"
                             ) from None


def compile_library(sources: Sequence[Path], stem: str, flags: Sequence[str] = STRICT_FLAGS,
                    out_dir: Path | None = None, extra: Sequence[str] = ()) -> Path:
    """Compile ``sources`` into ``<out_dir>/lib<stem>_<hash>.so``, reusing a verified build.

    A cached file that does not match its build record (or has none) is
    rebuilt, never loaded.

    Raises
    ------
    CompileError
        The compiler is missing, fails or warns.
    BuildError
        The build folder is not writable.
    """
    cc = find_compiler()
    out_dir = build_dir() if out_dir is None else Path(out_dir)
    digest = source_digest((cc, *flags, *extra), sources)
    lib = out_dir / f"lib{stem}_{digest[:16]}.so"
    try:
        out_dir.mkdir(mode=0o700, parents=True, exist_ok=True)
    except OSError as exc:
        raise BuildError(f"cannot write into build folder {out_dir} ({exc.strerror})") from None
    check_private(out_dir)
    if verified(lib, digest):
        return lib
    tmp = out_dir / f"{TMP_PREFIX}{os.getpid()}-{lib.name}"
    try:
        clean_litter(lib)
        sweep(out_dir)
        tmp.unlink(missing_ok=True)
        with open(tmp, "xb"):  # the folder is writable: the compiler's failure is its own
            pass
    except OSError as exc:
        raise BuildError(f"cannot write into build folder {out_dir} ({exc.strerror})") from None
    _remove(lib, record_path(lib))
    try:
        checkpoint(f"compile {lib.name}")
        compile_c(sources, tmp, (*flags, *extra), f"C compiler on {Path(sources[0]).name}",
                  cc=cc)
        checkpoint(f"replace {lib.name}")
        os.replace(tmp, lib)
    except OSError as exc:
        raise BuildError(f"cannot write into build folder {out_dir} ({exc.strerror})") from None
    finally:
        if tmp.exists():
            tmp.unlink()
    try:
        write_file(record_path(lib), json.dumps({"sources": digest,
                                                 "library": file_digest(lib)}) + "\n")
    except GenerationError as exc:
        raise BuildError(str(exc)) from None
    return lib


def build(design_name: str, generated_dir: str | Path) -> Path:
    """Compile the generated C of a design (cached by content hash); the library's path."""
    sources = [Path(generated_dir) / f for f in c_sources(design_name)]
    for source in sources:
        if not source.is_file():
            raise BuildError(f"{source} not found: run 'nacgen generate' first")
    return compile_library(sources, design_name)


def record_fingerprint(generated_dir: str | Path) -> str:
    """The fingerprint of a design record: the SHA-256 of ``design_record.json``.

    Raises
    ------
    BuildError
        The record cannot be read.
    """
    digest = file_digest(Path(generated_dir) / RECORD_FILE)
    if digest is None:
        raise BuildError(f"{Path(generated_dir) / RECORD_FILE} not found: run 'nacgen "
                         "generate' first")
    return digest


def check_identity(lib: ctypes.CDLL, library: Path, design_name: str, fingerprint: str) -> None:
    """The loaded library carries this design's name and record fingerprint.

    Raises
    ------
    BuildError
        It carries none (not a nacgen library) or another design's.
    """
    try:
        fn = getattr(lib, f"{design_name}_nacgen_identity")
    except AttributeError:
        raise BuildError(f"{library.name} is not a nacgen library of design "
                         f"{design_name!r} (no identity): refused") from None
    fn.restype = ctypes.c_char_p
    fn.argtypes = []
    expected = f"design={design_name};record={fingerprint}"
    found = (fn() or b"").decode(errors="replace")
    if found != expected:
        raise BuildError(f"{library.name} was built for {found!r}, not for this design "
                         f"record ({expected[:60]}...): refused; regenerate and rebuild")
