"""Crash-safe writing: every file and folder nacgen writes goes through this module.

* :func:`write_file` writes one file: a temporary sibling, ``fsync``, then
  ``os.replace`` onto the target, so a reader sees the old or the new file.
* :func:`write_folder` writes a folder of files: a complete temporary sibling
  folder, then an atomic exchange with the old folder (Linux ``renameat2`` with
  ``RENAME_EXCHANGE``), then the old one is removed. A kill at any instant
  leaves the old or the new complete folder at the target, never neither.
  Where the exchange is not available, two renames are used, and the next run
  puts an orphaned old folder back before doing anything else.

Temporary and old entries are named ``.nacgen-tmp-<pid>-<name>`` and
``.nacgen-old-<pid>-<name>``; the next write to the same target removes those
whose process is gone (the litter of an interrupted run).

A folder written here holds a manifest, :data:`MANIFEST` (what kind of output it
is, the file names and their SHA-256). An existing target is replaced only when it
is a folder nacgen wrote for the same kind of output (generated code is never
replaced by results, nor results by generated code) holding no file nacgen did not
write there, is empty, or holds only files of the names about to be written (a
folder of an older nacgen); anything else (a file, a folder with files of the
user's) is refused before anything moves, unless the caller forces it. Files get the
mode the umask gives (``0o666 & ~umask``, folders ``0o777 & ~umask``).

One writer at a time: :func:`output_lock` holds an advisory lock (``flock``) on
``.nacgen-lock-<name>`` beside a target for as long as a command works towards it;
another nacgen process is refused with the holder's pid. The kernel drops the lock
when its process dies, so a killed run never blocks the next one.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import fcntl
import hashlib
import json
import math
import os
import shutil
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path

from nacgen.errors import GenerationError

#: The manifest of a folder nacgen wrote.
MANIFEST = ".nacgen-manifest.json"
TMP_PREFIX = ".nacgen-tmp-"
OLD_PREFIX = ".nacgen-old-"
LOCK_PREFIX = ".nacgen-lock-"
#: The kind of a folder nacgen's first versions wrote without one, by a file it holds.
LEGACY_KINDS = {"design_record.json": "generated"}
_RENAME_EXCHANGE = 2
_AT_FDCWD = -100

_before_operation: Callable[[str], None] | None = None


def set_operation_hook(hook: Callable[[str], None] | None) -> None:
    """Call ``hook(label)`` before every file operation of the writers (None: no hook).

    For tests of crash safety: a hook that raises or kills the process after the
    k-th operation interrupts a write at every point in turn.
    """
    global _before_operation
    _before_operation = hook


def checkpoint(label: str) -> None:
    """Mark a file operation (the hook of :func:`set_operation_hook` runs here)."""
    if _before_operation is not None:
        _before_operation(label)


_step = checkpoint


def umask() -> int:
    """The process's umask (read without changing it where /proc allows)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _owner_pid(entry: str, prefix: str, name: str) -> int | None:
    """The pid in ``<prefix><pid>-<name>``, or None if ``entry`` is not of that form."""
    if not entry.startswith(prefix) or not entry.endswith(f"-{name}"):
        return None
    pid = entry[len(prefix):-len(name) - 1]
    return int(pid) if pid.isdigit() else None


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        with contextlib.suppress(FileNotFoundError, NotADirectoryError):
            path.unlink()


def clean_litter(target: Path) -> None:
    """Remove what interrupted runs left beside ``target``; put an orphaned old folder back.

    An old folder whose process is gone and whose target is missing was moved
    aside by the two-rename fallback just before the process died: it is the
    last complete version and is renamed back.
    """
    parent, name = target.parent, target.name
    if not parent.is_dir():
        return
    for entry in sorted(os.listdir(parent)):
        for prefix in (TMP_PREFIX, OLD_PREFIX):
            pid = _owner_pid(entry, prefix, name)
            if pid is None or _pid_alive(pid):
                continue
            path = parent / entry
            if prefix == OLD_PREFIX and not target.exists():
                os.replace(path, target)
            else:
                _remove(path)


def sweep(folder: Path) -> None:
    """Remove every ``.nacgen-tmp-<pid>-...`` entry of ``folder`` whose process is gone and
    that this user owns (what a killed run left: scratch folders, half-built libraries)."""
    try:
        entries = os.listdir(folder)
    except OSError:
        return
    for entry in entries:
        pid = entry[len(TMP_PREFIX):].partition("-")[0] if entry.startswith(TMP_PREFIX) else ""
        if not pid.isdigit() or _pid_alive(int(pid)):
            continue
        path = folder / entry
        with contextlib.suppress(OSError):
            if path.lstat().st_uid == os.geteuid():
                _remove(path)


@contextlib.contextmanager
def scratch(purpose: str, root: str | Path | None = None) -> Iterator[Path]:
    """A private temporary folder ``.nacgen-tmp-<pid>-<purpose>-...`` in ``root`` (default
    the system's temporary folder), removed on exit; one a killed run left is removed by
    the next run's :func:`sweep`."""
    import tempfile

    root = Path(root or tempfile.gettempdir())
    sweep(root)
    with tempfile.TemporaryDirectory(prefix=f"{TMP_PREFIX}{os.getpid()}-{purpose}-",
                                     dir=root) as tmp:
        yield Path(tmp)


def _fsync_dir(folder: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _write_bytes(path: Path, data: bytes, mode: int) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, mode)
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view):]
        os.fsync(fd)
    finally:
        os.close(fd)
    os.chmod(path, mode)  # O_CREAT applied the umask already; be explicit for odd umasks


def _describe(exc: OSError) -> str:
    return exc.strerror or str(exc)


def write_file(path: str | Path, data: bytes | str) -> Path:
    """Write ``data`` to ``path`` atomically (temporary sibling, fsync, replace).

    Raises
    ------
    GenerationError
        The folder is not writable, or ``path`` is a folder.
    """
    path = Path(path)
    data = data.encode() if isinstance(data, str) else data
    if path.is_dir():
        raise GenerationError(f"cannot write {path}: it is a folder")
    tmp = path.parent / f"{TMP_PREFIX}{os.getpid()}-{path.name}"
    try:
        clean_litter(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        _step(f"write {path.name}")
        _remove(tmp)
        _write_bytes(tmp, data, 0o666 & ~umask())
        _step(f"replace {path.name}")
        os.replace(tmp, path)
        _fsync_dir(path.parent)
    except OSError as exc:
        _remove(tmp)
        raise GenerationError(f"cannot write {path} ({_describe(exc)})") from None
    return path


def remove_file(path: str | Path) -> None:
    """Remove the file ``path`` if it is there.

    Raises
    ------
    GenerationError
        It cannot be removed.
    """
    path = Path(path)
    try:
        _step(f"remove {path.name}")
        path.unlink(missing_ok=True)
        _fsync_dir(path.parent)
    except OSError as exc:
        raise GenerationError(f"cannot remove {path} ({_describe(exc)})") from None


def finite_or_none(obj):
    """``obj`` with every non-finite float replaced by None (strict JSON has no NaN)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite_or_none(v) for v in obj]
    return obj


def json_text(obj, indent: int | None = None) -> str:
    """Strict JSON of ``obj``: non-finite numbers as ``null``."""
    return json.dumps(finite_or_none(obj), indent=indent, allow_nan=False)


def digests(files: Mapping[str, bytes]) -> dict[str, str]:
    """``{name: SHA-256}`` of ``files``, sorted by name."""
    return {name: hashlib.sha256(data).hexdigest() for name, data in sorted(files.items())}


def manifest(files: Mapping[str, bytes], kind: str | None = None) -> bytes:
    """The manifest of a folder of ``files`` (an output of ``kind``): names and SHA-256."""
    record = {"written_by": "nacgen", **({"kind": kind} if kind else {}),
              "files": digests(files)}
    return (json.dumps(record, indent=1) + "\n").encode()


def read_manifest(folder: Path) -> dict | None:
    """The manifest of a folder nacgen wrote (None when it has none or it is unreadable)."""
    try:
        found = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(found, dict) or found.get("written_by") != "nacgen" \
            or not isinstance(found.get("files", {}), dict):
        return None
    return found


def folder_kind(found: dict) -> str | None:
    """The kind of output a manifest describes (older manifests: by a file they list)."""
    kind = found.get("kind")
    if isinstance(kind, str):
        return kind
    return next((k for name, k in LEGACY_KINDS.items() if name in found.get("files", {})), None)


def _kind_text(kind: str | None) -> str:
    return f"a {kind} folder" if kind else "a folder"


def replaceable(target: Path, names: set[str] | None, kind: str | None = None,
                force: bool = False) -> None:
    """Refuse a target that nacgen must not replace (see the module docstring).

    ``names``: the files about to be written (None: not known yet, then a folder
    without a manifest must be empty); ``kind``: what the new folder is (None: any
    folder nacgen wrote may be replaced); ``force``: replace whatever is there.

    Raises
    ------
    GenerationError
        ``target`` exists and is not a folder, is a nacgen folder of another kind,
        or holds files nacgen did not write.
    """
    if force or (not target.exists() and not target.is_symlink()):
        return
    retry = "choose another output folder, remove it, or pass --force to replace it"
    if target.is_symlink() or not target.is_dir():
        raise GenerationError(f"{target} exists and is not a folder: {retry}")
    entries = set(os.listdir(target)) - {MANIFEST}
    found = read_manifest(target) if MANIFEST in os.listdir(target) else None
    if found is not None:
        there = folder_kind(found)
        if kind is not None and there != kind and (there is not None or kind == "generated"):
            raise GenerationError(f"{target} is {_kind_text(there)} nacgen wrote, not "
                                  f"{_kind_text(kind)}: {retry}")
        added = sorted(entries - set(found.get("files", {})))
        if added:
            raise GenerationError(f"{target} holds files nacgen did not write there (e.g. "
                                  f"{added[0]!r}): {retry}")
        return
    foreign = sorted(entries - (names or set()))
    if foreign:
        raise GenerationError(f"{target} holds files nacgen did not write (e.g. {foreign[0]!r}): "
                              f"{retry}")


_held: dict[Path, list] = {}


def lock_path(target: Path) -> Path:
    """The lock file of ``target``: ``.nacgen-lock-<name>`` in its folder."""
    return target.parent / f"{LOCK_PREFIX}{target.name}"


def _holder(path: Path) -> str:
    try:
        pid = path.read_text(encoding="ascii").strip()
    except (OSError, UnicodeDecodeError):
        pid = ""
    return f"process {pid}" if pid.isdigit() else "another process"


@contextlib.contextmanager
def output_lock(target: str | Path) -> Iterator[None]:
    """Hold the lock of output ``target`` (re-entrant within this process).

    Raises
    ------
    GenerationError
        Another process holds it, or its folder cannot be written.
    """
    key = Path(os.path.abspath(target))
    if key in _held:
        _held[key][1] += 1
        try:
            yield
        finally:
            _held[key][1] -= 1
        return
    path = lock_path(key)
    fd = _acquire(path, key)
    _held[key] = [fd, 1]
    try:
        yield
    finally:
        del _held[key]
        with contextlib.suppress(OSError):
            os.unlink(path)  # while still holding it: a waiter re-checks the inode
        os.close(fd)


def _acquire(path: Path, target: Path) -> int:
    """An open, locked descriptor of the lock file ``path`` (the file it names now)."""
    while True:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666 & ~umask())
        except OSError as exc:
            raise GenerationError(f"cannot write {target} ({_describe(exc)})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise GenerationError(f"{target} is being written by {_holder(path)} (nacgen): "
                                  "wait for it, or choose another output") from None
        except OSError:  # a file system without locks: go on unlocked
            return fd
        try:
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
            return fd
        os.close(fd)  # the holder removed it as we opened it: lock the new one


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux renameat2); False where not supported."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EXDEV):
        return False
    raise OSError(err, os.strerror(err))


def _swap_in(tmp: Path, target: Path) -> None:
    """Put the complete folder ``tmp`` at ``target``; remove the old one."""
    if not target.exists():
        _step(f"rename {target.name}")
        os.replace(tmp, target)
        return
    _step(f"exchange {target.name}")
    if _exchange(tmp, target):
        _fsync_dir(target.parent)
        _step(f"remove old {target.name}")
        shutil.rmtree(tmp)
        return
    old = target.parent / f"{OLD_PREFIX}{os.getpid()}-{target.name}"
    _step(f"move old {target.name}")
    os.replace(target, old)
    _step(f"rename {target.name}")
    os.replace(tmp, target)
    _step(f"remove old {target.name}")
    shutil.rmtree(old)


def write_folder(target: str | Path, files: Mapping[str, bytes | str],
                 kind: str | None = None, force: bool = False) -> Path:
    """Replace the folder ``target`` by one holding exactly ``files`` (name -> content).

    Crash-safe: see the module docstring. The folder gets a :data:`MANIFEST` naming
    its ``kind`` (``"generated"``, ``"validation"``...); ``force`` replaces a target
    :func:`replaceable` refuses.

    Raises
    ------
    GenerationError
        ``target`` must not be replaced (:func:`replaceable`), another process is
        writing it, or a file operation fails; nothing is left half-written.
    """
    target = Path(target)
    data = {name: (c.encode() if isinstance(c, str) else c) for name, c in files.items()}
    for name in data:
        if name != Path(name).name or name in ("", ".", "..") or name.startswith(".nacgen"):
            raise GenerationError(f"cannot write {name!r} into a folder: not a plain file name")
    with output_lock(target):
        return _write_folder(target, data, kind, force)


def _write_folder(target: Path, data: dict[str, bytes], kind: str | None, force: bool) -> Path:
    tmp = target.parent / f"{TMP_PREFIX}{os.getpid()}-{target.name}"
    try:
        clean_litter(target)
        replaceable(target, set(data), kind, force)
        target.parent.mkdir(parents=True, exist_ok=True)
        _remove(tmp)
        _step(f"create {tmp.name}")
        os.mkdir(tmp, 0o777 & ~umask())
        mode = 0o666 & ~umask()
        for name, content in {**data, MANIFEST: manifest(data, kind)}.items():
            _step(f"write {name}")
            _write_bytes(tmp / name, content, mode)
        _fsync_dir(tmp)
        _swap_in(tmp, target)
    except OSError as exc:
        _remove(tmp)
        raise GenerationError(f"cannot write {target} ({_describe(exc)})") from None
    return target
