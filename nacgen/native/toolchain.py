"""The C toolchain: finding a compiler, running it, and the one compile routine.

Every C build nacgen makes goes through :func:`compile_c`: the shared library
of a design (:mod:`nacgen.native.library`), the hardening builds (extra-strict,
sanitizers: :mod:`nacgen.verify.hardening`) and the benchmark's callgrind
program. It runs the compiler, checks its return code, and (by default) refuses
any output: a build that prints a warning ``-Werror`` does not cover, or a
linker note, fails like an error. A failure is a :class:`CompileError` that
carries the compiler's whole output.

Flags (:data:`STRICT_FLAGS`): C99, ``-O2 -fPIC -shared -Wall -Wextra -pedantic
-Werror``. The one accepted deviation is ``-Wno-unused-parameter``: CasADi's
generated functions take ``iw``, ``w`` and ``mem`` whether or not they use
them (CasADi's own tests build with the same flag). ``-ffast-math`` is never
used: it would delete the step's finiteness checks. ``-fno-semantic-interposition`` lets
the compiler inline CasADi's helpers (``casadi_sq``, ``casadi_fabs``: external functions
that ``-fPIC`` alone must call, in case another library interposes them), which changes no
result (measured on the committed r = 3 design's step loop: 11.6 instead of 12.8 million
executed instructions for 2000 steps, the same outputs bit for bit). ``-O3`` and
``-fno-math-errno`` were measured too and are not used (-O3: 2 % fewer instructions, larger code;
-fno-math-errno: 0.2 %).
"""

from __future__ import annotations

import ctypes
import os
import shutil
import signal
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

from nacgen.errors import BuildError, CompileError

#: Flags of the shared library that Python loads.
STRICT_FLAGS = ("-std=c99", "-O2", "-fPIC", "-fno-semantic-interposition", "-shared", "-Wall",
                "-Wextra", "-pedantic",
                "-Werror", "-Wno-unused-parameter")
#: Warnings of the hardened builds, all errors (:mod:`nacgen.verify.hardening`).
HARDENED_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-Wshadow",
                  "-Wdouble-promotion", "-Wno-unused-parameter")


def find_compiler(name: str | None = None) -> str:
    """The full path of compiler ``name``; by default ``$CC``, else ``cc``.

    Raises
    ------
    BuildError
        It is not installed.
    """
    name = name or os.environ.get("CC", "cc")
    path = shutil.which(name)
    if path is None:
        raise BuildError(f"C compiler {name!r} not found (set CC or install gcc/clang)")
    return path


def available_compilers(names: Sequence[str] = ("gcc", "clang")) -> tuple[str, ...]:
    """Those of ``names`` that are installed."""
    return tuple(n for n in names if shutil.which(n) is not None)


#: Causes outside the code that a tool reports in a line of its own (the linker's "final
#: link failed: No space left on device" comes before collect2's generic "error:" line).
SYSTEM_CAUSES = ("No space left on device", "Disk quota exceeded", "Read-only file system",
                 "Permission denied", "Cannot allocate memory")


def first_line(text: str, prefer: str = "error:") -> str:
    """The first line of ``text`` naming a system cause (:data:`SYSTEM_CAUSES`), else the
    first containing ``prefer``, else its first non-empty line."""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    system = [ln for ln in lines if any(cause in ln for cause in SYSTEM_CAUSES)]
    preferred = [ln for ln in lines if prefer in ln]
    return (system or preferred or lines or [""])[0]


def _prctl():
    """libc's ``prctl`` (Linux), or None."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        fn = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    fn.restype = ctypes.c_int
    return fn


_PRCTL = _prctl()
_PR_SET_PDEATHSIG = 1
#: The watchdog every tool runs under (Linux): a shell that leads the tool's process group
#: and, told by the kernel that nacgen's process died (PR_SET_PDEATHSIG), ends the whole
#: group: the compiler driver and the cc1, as and ld it started.
_WATCHDOG = 'trap "trap - TERM; kill 0" TERM; "$@" & wait $!'


def _die_with_parent() -> None:
    """In the watchdog shell before ``exec``: SIGTERM when nacgen's process dies. One C
    call, no Python state touched."""
    _PRCTL(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)


def _popen(cmd: list[str], env, cwd) -> subprocess.Popen:
    """``cmd`` started under the watchdog where there is one (else as it is)."""
    guarded = _PRCTL is not None and os.path.exists("/bin/sh")
    args = ["/bin/sh", "-c", _WATCHDOG, "nacgen", *cmd] if guarded else cmd
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env, cwd=cwd, start_new_session=guarded,
                            preexec_fn=_die_with_parent if guarded else None)


def _end(proc: subprocess.Popen) -> None:
    """Kill ``proc`` and, under the watchdog, every process of its group."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (OSError, AttributeError):
        proc.kill()
    proc.communicate()


def run_checked(cmd: Sequence[str], what: str, env: dict[str, str] | None = None,
                timeout: float | None = None, cwd: str | Path | None = None,
                error: type[BuildError] = BuildError) -> subprocess.CompletedProcess:
    """Run ``cmd``, capturing its output; raise unless it exits with 0.

    Raises
    ------
    BuildError
        (or ``error``) The program is missing, times out or exits non-zero; the
        message names ``what``, the exit code and the first error line of its
        output. The full output is the exception's ``output``.
    """
    cmd = [str(c) for c in cmd]
    path = (env or os.environ).get("PATH")
    if shutil.which(cmd[0], path=path) is None and not os.access(cmd[0], os.X_OK):
        raise error(f"{what}: cannot run {cmd[0]} (not found or not executable)")
    try:
        child = _popen(cmd, env, cwd)
    except OSError as exc:
        raise error(f"{what}: cannot run {cmd[0]} ({exc.strerror})") from None
    try:
        stdout, stderr = child.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        _end(child)
        raise error(f"{what}: {cmd[0]} timed out after {timeout} s") from None
    except BaseException:  # Ctrl-C: no tool left running
        _end(child)
        raise
    proc = subprocess.CompletedProcess(cmd, child.returncode, stdout, stderr)
    if proc.returncode != 0:
        first = first_line(proc.stderr) or first_line(proc.stdout)
        detail = f": {first}" if first else " and printed nothing"
        raise error(f"{what} failed (exit code {proc.returncode}){detail}",
                    output=proc.stderr + proc.stdout)
    return proc


def compiler_version(cc: str | None = None) -> str:
    """The first line of ``cc --version``."""
    path = find_compiler(cc)
    return first_line(run_checked([path, "--version"], f"{Path(path).name} --version").stdout,
                      prefer="version")


def compile_c(inputs: Sequence[str | Path], output: str | Path, flags: Sequence[str],
              what: str, cc: str | None = None, libs: Sequence[str] = ("-lm",),
              silent: bool = True, cwd: str | Path | None = None) -> Path:
    """Run ``cc flags -o output inputs libs``: the one compile routine of nacgen.

    Parameters
    ----------
    inputs : sequence of path
        C sources or objects.
    output : path
        The object, library or executable to write (``flags`` say which:
        ``-c``, ``-shared`` or neither).
    flags : sequence of str
        Language, warnings, optimisation, include folders.
    what : str
        What is being built, for the error message.
    cc : str, optional
        The compiler; :func:`find_compiler`'s default otherwise.
    libs : sequence of str
        Libraries, after the inputs (``-lm``; pass ``()`` with ``-c``).
    silent : bool
        Refuse any compiler output, not only a failure.
    cwd : path, optional
        The folder to run in (relative ``inputs`` and ``output`` are relative to it; the
        object files then name no folder of this machine).

    Raises
    ------
    CompileError
        The compiler is missing, fails, or (``silent``) prints anything; the
        message is one line, the whole compiler output is ``output``.
    """
    path = find_compiler(cc)
    cmd = [path, *flags, "-o", str(output), *map(str, inputs), *libs]
    proc = run_checked(cmd, what, error=CompileError, cwd=cwd)
    noise = (proc.stderr + proc.stdout).strip()
    if silent and noise:
        raise CompileError(f"{what} is not warning-free: {first_line(noise, prefer='warning:')}",
                           output=noise)
    return Path(output)
