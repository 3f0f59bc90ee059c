"""Hardening of a design's generated C: extra-strict builds, sanitizers, source checks.

* :func:`build_strict` compiles the library (step, plant, drivers) and the
  stand-alone ``NAME_main.c`` with :data:`HARDENED_FLAGS` (gcc, or clang), and
  refuses any diagnostic output;
* :func:`build_sanitized` builds the same two with AddressSanitizer and
  UndefinedBehaviorSanitizer (:func:`sanitizer_flags`); :func:`sanitizer_runtime`
  finds the runtime libraries a non-instrumented host (Python) must preload;
* the source checks (no heap, no recursion, no mutable static state) are in
  :mod:`nacgen.verify.source_checks`.

Every compiler run is checked; a failure raises :class:`~nacgen.errors.BuildError`
with a one-line message. Builds go to ``$NACGEN_BUILD_DIR/hardening/`` under a
name that hashes the compiler (path and version), the flags and every source,
so an existing build is reused only for identical inputs.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from nacgen.codegen.generate import c_sources, file_names
from nacgen.errors import BuildError
from nacgen.native.library import build_dir, source_digest
from nacgen.native.toolchain import (
    HARDENED_FLAGS,
    available_compilers,
    compile_c,
    compiler_version,
    find_compiler,
    run_checked,
)

#: Optimisation of the strict build (the level the library is used at).
STRICT_OPT = ("-O2",)
#: The sanitizers of :func:`build_sanitized`.
SANITIZERS = "address,undefined,float-divide-by-zero"
#: Runtime libraries of gcc's sanitizers, ASan first (it must be loaded first).
SANITIZER_RUNTIMES = ("libasan.so", "libubsan.so")
#: Text by which the sanitizers report an error on stderr.
SANITIZER_MARKERS = ("runtime error", "AddressSanitizer", "UndefinedBehaviorSanitizer",
                     "LeakSanitizer")


@dataclass(frozen=True)
class DesignSources:
    """The generated C of one design.

    Attributes
    ----------
    name : str
        The design name, prefix of every file.
    library : tuple of Path
        Sources of the shared library: step, plant, drivers.
    main : Path
        The stand-alone closed-loop program.
    headers : tuple of Path
        The generated headers.
    """

    name: str
    library: tuple[Path, ...]
    main: Path
    headers: tuple[Path, ...]

    @property
    def folder(self) -> Path:
        """The folder holding the sources."""
        return self.main.parent

    @property
    def all_files(self) -> tuple[Path, ...]:
        """Every generated C source and header."""
        return (*self.library, self.main, *self.headers)


@dataclass(frozen=True)
class HardenedBuild:
    """A shared library and an executable built from one design with one set of flags."""

    library: Path
    executable: Path
    flags: tuple[str, ...]


# ---------------------------------------------------------------------------- sources


def design_sources(folder: str | Path, name: str | None = None) -> DesignSources:
    """The generated C of the design in ``folder`` (named like the folder by default).

    Raises
    ------
    BuildError
        A generated C file is missing.
    """
    folder = Path(folder)
    name = folder.name if name is None else name
    headers = tuple(folder / f for f in file_names(name) if f.endswith(".h"))
    sources = DesignSources(name, tuple(folder / f for f in c_sources(name)),
                            folder / f"{name}_main.c", headers)
    for path in sources.all_files:
        if not path.is_file():
            raise BuildError(f"{path} not found: run 'nacgen generate' first")
    return sources


def _digest(cc: str, flags: Sequence[str], files: Sequence[Path]) -> str:
    parts = (find_compiler(cc), compiler_version(cc), *flags, *(p.name for p in files))
    return source_digest(parts, files)[:16]


def build_design(sources: DesignSources, cc: str, flags: Sequence[str], variant: str,
                 out_dir: str | Path | None = None) -> HardenedBuild:
    """Compile ``lib<name>.so`` and the executable ``<name>_main`` with ``flags``.

    Each source is compiled once (position-independent) into an object; the
    library links the step, plant and drivers, the executable adds ``main``.
    Outputs appear only once everything succeeded; identical inputs reuse them.

    Parameters
    ----------
    sources : DesignSources
        The generated C.
    cc : str
        The compiler (``gcc``, ``clang``).
    flags : sequence of str
        Flags of every compile and link (language, warnings, optimisation...).
    variant : str
        Name of the build folder's kind (``strict``, ``sanitized``).
    out_dir : path, optional
        Parent folder of the build; ``$NACGEN_BUILD_DIR/hardening`` by default.

    Raises
    ------
    BuildError
        A compile or link fails or is not silent.
    """
    flags = tuple(flags)
    parent = Path(out_dir) if out_dir is not None else build_dir() / "hardening"
    folder = parent / f"{sources.name}-{cc}-{variant}-{_digest(cc, flags, sources.all_files)}"
    result = HardenedBuild(folder / f"lib{sources.name}.so", folder / f"{sources.name}_main",
                           flags)
    if result.library.is_file() and result.executable.is_file():
        return result
    try:
        parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", dir=parent))
    except OSError as exc:
        raise BuildError(f"cannot write into build folder {parent} ({exc.strerror})") from None
    try:
        objects = {}
        for src in (*sources.library, sources.main):
            objects[src] = compile_c(
                [src], tmp / f"{src.stem}.o", (*flags, "-fPIC", "-I", str(sources.folder), "-c"),
                f"{cc} ({variant}) on {src.name}", cc=cc, libs=())
        lib_objects = [objects[s] for s in sources.library]
        compile_c(lib_objects, tmp / result.library.name, (*flags, "-shared"),
                  f"{cc} ({variant}) linking the library", cc=cc)
        compile_c([objects[sources.main], *lib_objects], tmp / result.executable.name, flags,
                  f"{cc} ({variant}) linking {sources.main.name}", cc=cc)
        for obj in objects.values():
            obj.unlink()
        if folder.exists():
            shutil.rmtree(folder)
        os.replace(tmp, folder)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return result


def build_strict(sources: DesignSources, cc: str = "gcc",
                 out_dir: str | Path | None = None) -> HardenedBuild:
    """The library and executable with :data:`HARDENED_FLAGS` and ``-O2``, warning-free."""
    return build_design(sources, cc, (*HARDENED_FLAGS, *STRICT_OPT), "strict", out_dir)


def build_strict_all(sources: DesignSources, compilers: Sequence[str] = ("gcc", "clang"),
                     out_dir: str | Path | None = None) -> dict[str, HardenedBuild]:
    """:func:`build_strict` with gcc, and with each other of ``compilers`` that is installed.

    Raises
    ------
    BuildError
        gcc is missing, or a build fails or is not warning-free.
    """
    find_compiler("gcc")
    return {cc: build_strict(sources, cc, out_dir)
            for cc in ("gcc", *(c for c in available_compilers(compilers) if c != "gcc"))}


# ---------------------------------------------------------------------------- sanitizers


def sanitizer_flags(sanitizers: str = SANITIZERS) -> tuple[str, ...]:
    """Flags of a sanitizer build: every report fatal, debug information, ``-O1``."""
    return (f"-fsanitize={sanitizers}", "-fno-sanitize-recover=all", "-g", "-O1")


def build_sanitized(sources: DesignSources, cc: str = "gcc", sanitizers: str = SANITIZERS,
                    out_dir: str | Path | None = None,
                    extra: Sequence[str] = ()) -> HardenedBuild:
    """The library and executable with :data:`HARDENED_FLAGS` and :func:`sanitizer_flags`.

    ``extra`` flags come last (e.g. ``-fsanitize-recover=float-divide-by-zero`` to
    collect every report of one kind instead of stopping at the first).
    """
    flags = (*HARDENED_FLAGS, *sanitizer_flags(sanitizers), *extra)
    return build_design(sources, cc, flags, "sanitized", out_dir)


def sanitizer_runtime(cc: str = "gcc",
                      names: Sequence[str] = SANITIZER_RUNTIMES) -> tuple[Path, ...]:
    """The sanitizer runtime libraries of ``cc``, as ``cc -print-file-name=NAME`` finds them.

    Raises
    ------
    BuildError
        The compiler does not know a library (it then prints the bare name back).
    """
    found = []
    for name in names:
        proc = run_checked([find_compiler(cc), f"-print-file-name={name}"],
                           f"{cc} -print-file-name={name}")
        path = Path(proc.stdout.strip())
        if not path.is_absolute() or not path.exists():
            raise BuildError(f"{cc} has no sanitizer runtime {name} (install its libasan/"
                             f"libubsan package)")
        found.append(path.resolve())
    return tuple(found)


def sanitizer_env(runtimes: Sequence[Path], base: dict[str, str] | None = None
                  ) -> dict[str, str]:
    """An environment that preloads ``runtimes`` into a non-instrumented program (Python).

    Leak detection is off: the Python interpreter itself does not free everything
    at exit. Reports go to stderr, with a stack trace; whether one stops the program
    is the build's choice (``-fno-sanitize-recover``).
    """
    env = dict(os.environ if base is None else base)
    env["LD_PRELOAD"] = " ".join(str(p) for p in runtimes)
    env["ASAN_OPTIONS"] = "detect_leaks=0"
    env["UBSAN_OPTIONS"] = "print_stacktrace=1"
    return env


def sanitizer_reports(stderr: str) -> list[str]:
    """The lines of ``stderr`` in which a sanitizer reports an error."""
    return [ln.strip() for ln in stderr.splitlines()
            if any(marker in ln for marker in SANITIZER_MARKERS)]
