"""Bad files and bad environments: one-line errors, no partial output, nothing lost."""

import shutil

import pytest

from nacgen import codegen, fileio, pipeline
from nacgen.errors import BuildError, GenerationError
from nacgen.native.library import compile_library
from nacgen.native.loader import CompiledFunction


def _sizes(fn):
    return ([fn.numel_in(i) for i in range(fn.n_in())],
            [fn.numel_out(i) for i in range(fn.n_out())])


def test_interrupted_generate_keeps_the_old_folder(r50, tmp_path):
    out = tmp_path / "gen"
    shutil.copytree(pipeline.generated_dir(r50), out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    writes = []

    def disk_full(label):
        if label.startswith("write "):
            writes.append(label)
            if len(writes) == 3:
                raise OSError(28, "No space left on device")

    fileio.set_operation_hook(disk_full)
    try:
        with pytest.raises(GenerationError, match="No space left on device"):
            pipeline.generate(r50, out)
    finally:
        fileio.set_operation_hook(None)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gen"]  # no temporary folder left


def test_generate_replaces_a_stale_folder_whole(r50, tmp_path):
    out = tmp_path / "gen"
    pipeline.generate(r50, out)
    files = {p.name: p.read_bytes() for p in out.iterdir() if p.name != fileio.MANIFEST}
    old = {**files, "leftover.c": b"/* from an older generation */\n"}
    (out / "leftover.c").write_bytes(old["leftover.c"])
    (out / fileio.MANIFEST).write_bytes(fileio.manifest(old, "generated"))  # as it wrote it
    pipeline.generate(r50, out)
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [*codegen.file_names(r50.spec.name), fileio.MANIFEST])


def test_generate_refuses_a_folder_of_the_users(r50, tmp_path):
    out = tmp_path / "gen"
    out.mkdir()
    (out / "notes.txt").write_text("mine\n")
    with pytest.raises(GenerationError, match="holds files nacgen did not write .*notes.txt"):
        pipeline.generate(r50, out)
    assert [p.name for p in out.iterdir()] == ["notes.txt"]


def test_generate_refuses_a_file_as_target(r50, tmp_path):
    out = tmp_path / "gen"
    out.write_text("a file of the user's\n")
    with pytest.raises(GenerationError, match="exists and is not a folder"):
        pipeline.generate(r50, out)
    assert out.read_text() == "a file of the user's\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gen"]


def test_corrupted_library_file(r50, tmp_path):
    bogus = tmp_path / "libr50_pitch_0000000000000000.so"
    bogus.write_bytes(b"\x7fELF this is not a library")
    with pytest.raises(BuildError, match="cannot load libr50_pitch_0000000000000000.so"):
        CompiledFunction(bogus, r50.step.name, *_sizes(r50.step.function))


def test_library_with_other_integer_size(r50, tmp_path):
    """A library built with casadi_int = int (4 bytes) is refused after loading."""
    src = pipeline.generated_dir(r50) / f"{r50.step.name}.c"
    lib = compile_library([src], "int32", out_dir=tmp_path, extra=("-Dcasadi_int=int",))
    with pytest.raises(BuildError, match="casadi_int is 4 bytes, expected 8"):
        CompiledFunction(lib, r50.step.name, *_sizes(r50.step.function))


def test_library_of_another_design(r50, tmp_path):
    other = pipeline.prepare(pipeline.generated_dir(r50).parents[1] / "design" / "roll_rate.toml")
    lib = compile_library([pipeline.generated_dir(other) / f"{other.step.name}.c"], "other",
                          out_dir=tmp_path)
    with pytest.raises(BuildError, match="lacks symbol"):
        CompiledFunction(lib, r50.step.name, *_sizes(r50.step.function))


def test_unwritable_build_folder(r50, tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("NACGEN_BUILD_DIR", str(blocker / "build"))
    src = pipeline.generated_dir(r50) / f"{r50.step.name}.c"
    with pytest.raises(BuildError, match="cannot write into build folder"):
        compile_library([src], "x")


def test_a_build_folder_others_can_write_to_is_refused(r50, tmp_path, monkeypatch):
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o777)
    src = pipeline.generated_dir(r50) / f"{r50.step.name}.c"
    with pytest.raises(BuildError, match="is writable by every user .* a library put there"):
        compile_library([src], "x", out_dir=shared)
    assert list(shared.iterdir()) == []
    fresh_dir = tmp_path / "new" / "build"
    monkeypatch.setenv("NACGEN_BUILD_DIR", str(fresh_dir))
    fresh_dir.parent.mkdir()
    compile_library([src], "x")
    assert fresh_dir.stat().st_mode & 0o777 == 0o700  # created for its user alone


def test_an_unwritable_build_folder_is_not_called_a_linker_failure(r50, monkeypatch):
    """A folder that exists but takes no file (/proc/self, even for root): the folder is
    named, before the compiler runs."""
    monkeypatch.setenv("NACGEN_BUILD_DIR", "/proc/self")
    src = pipeline.generated_dir(r50) / f"{r50.step.name}.c"
    with pytest.raises(BuildError, match="cannot write into build folder /proc/self") as err:
        compile_library([src], "x")
    assert "ld:" not in str(err.value) and "C compiler" not in str(err.value)
