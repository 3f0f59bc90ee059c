"""The shared library of a design: compiled once per content, cached by a content hash.

The library's file name contains a hash of the sources, flags and compiler, so a
regenerated library never shares a path with one already loaded in the
process (ctypes would silently return the old code).
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

from nacgen.codegen.generate import c_sources
from nacgen.errors import BuildError
from nacgen.native.toolchain import STRICT_FLAGS, compile_c, find_compiler


def build_dir() -> Path:
    """Where libraries are cached: ``$NACGEN_BUILD_DIR``, else ``$XDG_CACHE_HOME/nacgen``."""
    if os.environ.get("NACGEN_BUILD_DIR"):
        return Path(os.environ["NACGEN_BUILD_DIR"])
    cache = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(cache) / "nacgen"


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


def compile_library(sources: Sequence[Path], stem: str, flags: Sequence[str] = STRICT_FLAGS,
                    out_dir: Path | None = None, extra: Sequence[str] = ()) -> Path:
    """Compile ``sources`` into ``<out_dir>/lib<stem>_<hash>.so``, reusing an existing build.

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
    if lib.is_file():
        return lib
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{lib.name}.", dir=out_dir)
        os.close(fd)
    except OSError as exc:
        raise BuildError(f"cannot write into build folder {out_dir} ({exc.strerror})") from None
    try:
        compile_c(sources, tmp, (*flags, *extra), f"C compiler on {Path(sources[0]).name}",
                  cc=cc)
        os.replace(tmp, lib)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return lib


def build(design_name: str, generated_dir: str | Path) -> Path:
    """Compile the generated C of a design (cached by content hash); the library's path."""
    sources = [Path(generated_dir) / f for f in c_sources(design_name)]
    for source in sources:
        if not source.is_file():
            raise BuildError(f"{source} not found: run 'nacgen generate' first")
    return compile_library(sources, design_name)
