"""Crash safety: a SIGKILL at any file operation of a writer leaves the old or the new
complete folder (never neither), and the next run cleans what the killed one left.

Each writer runs in a forked child whose operation hook (``fileio.set_operation_hook``)
kills it with SIGKILL before its k-th file operation, for every k.
"""

import os
import shutil
import signal
from pathlib import Path

import pytest

from nacgen import fileio, pipeline
from nacgen.native import library
from nacgen.starter import write_starter
from tests.helpers import prepared


def _contents(folder) -> dict[str, bytes] | None:
    if not folder.is_dir():
        return None
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def _killed_at(k: int, write) -> bool:
    """Run ``write()`` in a child killed before its k-th operation; whether it was killed."""
    pid = os.fork()
    if pid == 0:  # the child: never returns to pytest
        seen = [0]

        def kill(label):
            seen[0] += 1
            if seen[0] == k:
                os.kill(os.getpid(), signal.SIGKILL)
        fileio.set_operation_hook(kill)
        try:
            write()
        finally:
            os._exit(0)
    _, status = os.waitpid(pid, 0)
    return os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL


def _operations(write) -> int:
    labels = []
    fileio.set_operation_hook(labels.append)
    try:
        write()
    finally:
        fileio.set_operation_hook(None)
    return len(labels)


def _litter(parent) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if p.name.startswith(".nacgen-"))


def _sweep(write, target, old: dict | None, new: dict) -> int:
    """Kill ``write`` at every operation; check old-or-new and the clean-up. Returns the count."""
    def start():
        if old is None:
            shutil.rmtree(target, ignore_errors=True)
        else:
            fileio.write_folder(target, old)

    start()
    count = _operations(write)
    assert count >= 3
    for k in range(1, count + 1):
        start()
        assert _killed_at(k, write), f"the child was not killed at operation {k}"
        found = _contents(target)
        allowed = [None if old is None else {**old, fileio.MANIFEST: fileio.manifest(old)},
                   {**new, fileio.MANIFEST: fileio.manifest(new)}]
        assert found in allowed, f"killed at operation {k} of {count}: neither old nor new"
        write()  # the next run: completes, and cleans what the killed one left
        assert _contents(target) == allowed[1]
        assert _litter(target.parent) == [], f"litter after operation {k}"
    return count


def test_write_folder_survives_a_kill_at_every_operation(tmp_path):
    target = tmp_path / "out"
    old = {"a.txt": b"old a", "b.txt": b"old b"}
    new = {"a.txt": b"new a", "c.txt": b"new c" * 1000}
    assert _sweep(lambda: fileio.write_folder(target, new), target, old, new) >= 6


def test_write_folder_from_nothing(tmp_path):
    target = tmp_path / "out"
    new = {"x.txt": b"x"}
    _sweep(lambda: fileio.write_folder(target, new), target, None, new)


@pytest.mark.slow
def test_generate_survives_a_kill_at_every_operation(r50, tmp_path):
    """``nacgen generate``'s writer: the committed folder is the old, a fresh render the new."""
    target = tmp_path / "gen"
    committed = pipeline.generated_dir(r50)
    old = {p.name: p.read_bytes() for p in committed.iterdir() if p.name != fileio.MANIFEST}
    old["r50_pitch_step.c"] += b"/* an older generation */\n"
    inputs = r50.generation_inputs
    from nacgen.codegen.generate import render
    new = render(inputs)
    _sweep(lambda: fileio.write_folder(target, new), target, old, new)


def test_the_two_rename_fallback_is_repaired_by_the_next_run(tmp_path, monkeypatch):
    """Without RENAME_EXCHANGE: a kill between the two renames leaves the old folder aside;
    the next run puts it back before anything else, then writes the new one."""
    target = tmp_path / "out"
    old, new = {"a": b"old"}, {"a": b"new"}
    fileio.write_folder(target, old)
    monkeypatch.setattr(fileio, "_exchange", lambda a, b: False)
    labels = []
    fileio.set_operation_hook(labels.append)
    try:
        fileio.write_folder(target, new)
    finally:
        fileio.set_operation_hook(None)
    k = labels.index("rename out") + 1
    fileio.write_folder(target, old)
    assert _killed_at(k, lambda: fileio.write_folder(target, new))
    assert not target.exists() and _litter(tmp_path)  # only the window of the fallback
    fileio.clean_litter(target)
    assert _contents(target) == {"a": b"old", fileio.MANIFEST: fileio.manifest(old)}
    fileio.write_folder(target, new)
    assert _contents(target)["a"] == b"new" and _litter(tmp_path) == []


def test_nacgen_new_survives_a_kill_at_every_operation(tmp_path):
    folder = tmp_path / "design"
    write = lambda: write_starter("p", folder)  # noqa: E731
    count = _operations(write)
    for path in folder.iterdir():
        path.unlink()
    for k in range(1, count + 1):
        assert _killed_at(k, write)
        assert _litter(folder) == [] or all(n.startswith(".nacgen-tmp-") for n in _litter(folder))
        write()  # the next run finishes the job (a file identical to the starter is no conflict)
        assert sorted(p.name for p in folder.iterdir()) == ["p.toml", "p_plant.py"]
        for path in folder.iterdir():
            path.unlink()


def test_the_cache_survives_a_kill_at_every_operation(tmp_path, monkeypatch):
    """The library cache's writer (the same for every design: the smallest one's C, r = 1,
    compiles fastest, and the sweep compiles it twice an operation)."""
    monkeypatch.setenv("NACGEN_BUILD_DIR", str(tmp_path / "cache"))
    design = prepared("roll_rate")
    gen = pipeline.generated_dir(design)
    write = lambda: library.build(design.spec.name, gen)  # noqa: E731
    count = _operations(write)
    lib = write()
    for k in range(1, count + 1):
        for path in (lib, library.record_path(lib)):
            path.unlink()
        assert _killed_at(k, write)
        assert write() == lib  # rebuilt when the kill left it unverified
        assert library.verified(lib, library.source_digest(
            (library.find_compiler(), *library.STRICT_FLAGS),
            [gen / f for f in library.c_sources(design.spec.name)]))
        assert _litter(lib.parent) == []


def _descendants(pid: int) -> dict[int, str]:
    """``{pid: command name}`` of every live descendant of process ``pid`` (from /proc)."""
    parents, names = {}, {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            name_end = stat.rindex(")")
            names[int(entry)] = stat[stat.index("(") + 1:name_end]
            parents[int(entry)] = int(stat[name_end + 2:].split()[1])
    found, frontier = {}, [pid]
    while frontier:
        parent = frontier.pop()
        for child, ppid in parents.items():
            if ppid == parent and child not in found:
                found[child] = names[child]
                frontier.append(child)
    return found


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] != "Z"
    except OSError:
        return False


@pytest.mark.slow
def test_a_killed_tune_leaves_no_compiler_running_and_no_scratch(tmp_path):
    import subprocess
    import sys
    import time

    root = Path(__file__).resolve().parents[1]
    build, scratch = tmp_path / "build", tmp_path / "tmp"
    build.mkdir(mode=0o700)
    scratch.mkdir()
    env = {**os.environ, "NACGEN_BUILD_DIR": str(build), "TMPDIR": str(scratch),
           "PYTHONPATH": str(root)}
    design = root / "design" / "roll_rate.toml"
    child = subprocess.Popen([sys.executable, "-m", "nacgen.cli", "tune", str(design),
                              "--budget", "2", "--out", str(tmp_path / "t.toml")], cwd=root,
                             env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline, tools = time.monotonic() + 300, {}
    while "cc1" not in tools.values():  # the compiler proper, two levels below tune
        assert child.poll() is None and time.monotonic() < deadline, "no compiler seen"
        tools = _descendants(child.pid)
        time.sleep(0.02)
    child.send_signal(signal.SIGKILL)
    child.wait()
    deadline = time.monotonic() + 10
    while any(_alive(p) for p in tools) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [name for p, name in tools.items() if _alive(p)], tools
    # the next run removes what the killed one left: its scratch and half-built library
    subprocess.run([sys.executable, "-m", "nacgen.cli", "simulate", str(design), "--duration",
                    "0.1", "--generated", str(tmp_path / "g")], cwd=root, env=env, check=False,
                   capture_output=True)
    subprocess.run([sys.executable, "-m", "nacgen.cli", "generate", str(design), "--generated",
                    str(tmp_path / "g")], cwd=root, env=env, check=True, capture_output=True)
    subprocess.run([sys.executable, "-m", "nacgen.cli", "simulate", str(design), "--duration",
                    "0.1", "--generated", str(tmp_path / "g")], cwd=root, env=env, check=True,
                   capture_output=True)
    left = [p.name for folder in (build, scratch) for p in folder.iterdir()
            if p.name.startswith(f".nacgen-tmp-{child.pid}-")]
    assert left == []
