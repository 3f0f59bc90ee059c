"""Compile generated C into a shared library whose file name carries a content hash.

Flags (:data:`STRICT_FLAGS`): C99, ``-O2 -fPIC -shared -Wall -Wextra -pedantic
-Werror``. The one accepted deviation is ``-Wno-unused-parameter``: CasADi's
generated functions take ``iw``, ``w`` and ``mem`` whether or not they use
them (CasADi's own tests build with the same flag). ``-ffast-math`` is never
used: it would delete the step's finiteness checks.

The library's name contains a hash of the sources, flags and compiler, so a
regenerated library never shares a path with one already loaded in the
process (ctypes would silently return the old code).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from nacgen.errors import BuildError

STRICT_FLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra", "-pedantic",
                "-Werror", "-Wno-unused-parameter")


def build_dir() -> Path:
    """Where libraries are cached: ``$NACGEN_BUILD_DIR``, else ``$XDG_CACHE_HOME/nacgen``."""
    if os.environ.get("NACGEN_BUILD_DIR"):
        return Path(os.environ["NACGEN_BUILD_DIR"])
    cache = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(cache) / "nacgen"


def compiler() -> str:
    """The C compiler: ``$CC`` or ``cc``, resolved on PATH."""
    name = os.environ.get("CC", "cc")
    path = shutil.which(name)
    if path is None:
        raise BuildError(f"C compiler {name!r} not found (set CC or install gcc/clang)")
    return path


def compile_library(sources: list[Path], stem: str, flags: tuple[str, ...] = STRICT_FLAGS,
                    out_dir: Path | None = None, extra: tuple[str, ...] = ()) -> Path:
    """Compile ``sources`` into ``<out_dir>/lib<stem>_<hash>.so``, reusing an existing build.

    Raises
    ------
    BuildError
        The compiler is missing or fails; the message carries its first error line.
    """
    cc = compiler()
    out_dir = build_dir() if out_dir is None else Path(out_dir)
    digest = hashlib.sha256()
    for part in (cc, *flags, *extra):
        digest.update(part.encode() + b"\0")
    for src in sources:
        try:
            digest.update(Path(src).read_bytes() + b"\0")
        except OSError as exc:
            raise BuildError(f"cannot read {src} ({exc.strerror})") from None
    lib = out_dir / f"lib{stem}_{digest.hexdigest()[:16]}.so"
    if lib.is_file():
        return lib
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{lib.name}.", dir=out_dir)
        os.close(fd)
    except OSError as exc:
        raise BuildError(f"cannot write into build folder {out_dir} ({exc.strerror})") from None
    cmd = [cc, *flags, *extra, "-o", tmp, *map(str, sources), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        os.unlink(tmp)
        lines = proc.stderr.splitlines()
        lines = [ln for ln in lines if "error:" in ln] or lines
        first = lines[0].strip() if lines else f"exit code {proc.returncode}"
        err = BuildError(f"C compiler failed on {Path(sources[0]).name}: {first}")
        err.compiler_output = proc.stderr
        raise err
    os.replace(tmp, lib)
    return lib
