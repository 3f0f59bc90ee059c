"""The library cache verifies what it loads: foreign, truncated or random files under the
cached name are rebuilt, never loaded (no constructor of theirs runs); a library carries
its design's identity, checked after loading."""

import json
import os
import shutil

import numpy as np
import pytest

from nacgen import pipeline
from nacgen.errors import BuildError
from nacgen.native import library
from nacgen.native.loader import CompiledFunction
from nacgen.native.toolchain import STRICT_FLAGS, compile_c
from tests.helpers import run_cli_process, write_design


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A private, empty build folder."""
    folder = tmp_path / "cache"
    monkeypatch.setenv("NACGEN_BUILD_DIR", str(folder))
    return folder


@pytest.fixture(scope="module")
def prebuilt(r50, fresh, tmp_path_factory):
    """The R-50 library and its build record, compiled once (not loaded)."""
    folder = tmp_path_factory.mktemp("prebuilt")
    old = os.environ.get("NACGEN_BUILD_DIR")
    os.environ["NACGEN_BUILD_DIR"] = str(folder)
    try:
        lib = library.build(r50.spec.name, fresh.generated(r50.spec.name))
    finally:
        os.environ["NACGEN_BUILD_DIR"] = old or ""
    return lib, library.record_path(lib)


@pytest.fixture
def _cached(cache, prebuilt):
    """The cache holding the prebuilt library: its path."""
    cache.mkdir()
    for path in prebuilt:
        shutil.copy(path, cache / path.name)
    return cache / prebuilt[0].name


def _nominal_in_a_process(design, cache) -> dict:
    """``nacgen simulate --json`` of 2 s of nominal of ``design`` in a new process using
    ``cache``.

    A new process, as a later run would be: a library mapped into this process must
    not be rewritten under it.
    """
    proc = run_cli_process("simulate", design, "--duration", "2", "--json",
                           env={**os.environ, "NACGEN_BUILD_DIR": str(cache)})
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


@pytest.fixture(scope="module")
def reference(fresh, tmp_path_factory):
    return _nominal_in_a_process(fresh.design_file("r50_pitch"),
                                 tmp_path_factory.mktemp("reference-cache"))


def _constructor_library(tmp_path, marker):
    """A shared library whose constructor writes ``marker``."""
    src = tmp_path / "evil.c"
    src.write_text('#include <stdio.h>\n__attribute__((constructor)) static void hello(void) {\n'
                   f'  FILE* f = fopen("{marker}", "w"); if (f) {{ fputs("ran", f); '
                   'fclose(f); }\n}\nint evil(void) { return 0; }\n')
    return compile_c([src], tmp_path / "libevil.so", STRICT_FLAGS, "evil", cc="gcc")


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["foreign variant", "constructor", "truncated", "random"])
def test_a_bad_file_under_the_cached_name_is_rebuilt_not_loaded(r50, fresh, cache, tmp_path,
                                                                 kind, reference, _cached):
    lib = _cached  # compiled, not loaded into this process
    marker = tmp_path / "constructor-ran"
    if kind == "foreign variant":  # another R-50 (other compensator poles), same sizes
        path = write_design(tmp_path, {"observer_poles": "[-25.0, -45.0]"})
        other = pipeline.prepare(path)
        gen = pipeline.generate(other, tmp_path / "gen")
        shutil.copy(library.compile_library([gen / f for f in library.c_sources("r50_pitch")],
                                            "other", out_dir=tmp_path / "other"), lib)
    elif kind == "constructor":
        shutil.copy(_constructor_library(tmp_path, marker), lib)
    elif kind == "truncated":
        lib.write_bytes(lib.read_bytes()[:4096])
    else:
        lib.write_bytes(np.random.default_rng(0).bytes(20_000))
    summary = _nominal_in_a_process(fresh.design_file("r50_pitch"), cache)
    assert summary["rms_error"] == reference["rms_error"]
    assert not marker.exists(), "a refused library's constructor ran"
    assert library.verified(lib, library.source_digest(
        (library.find_compiler(), *STRICT_FLAGS),
        [fresh.generated("r50_pitch") / f for f in library.c_sources("r50_pitch")]))


def test_a_record_of_another_build_is_not_trusted(r50, fresh, cache, _cached):
    lib = _cached
    record = library.record_path(lib)
    wrong = record.read_text().replace('"library": "', '"library": "0')
    record.write_text(wrong)
    assert not library.verified(lib, json.loads(wrong)["sources"])
    assert library.build(r50.spec.name, fresh.generated(r50.spec.name)) == lib
    assert record.read_text() != wrong and library.verified(lib, json.loads(wrong)["sources"])


def test_identity_is_checked_after_loading(r50, prepared_designs, fresh, cache):
    roll = prepared_designs["roll_rate"]
    roll_lib = library.build("roll_rate", fresh.generated("roll_rate"))
    fn = roll.step.function
    loaded = CompiledFunction(roll_lib, fn.name(), [fn.numel_in(i) for i in range(5)],
                              [fn.numel_out(i) for i in range(3)])
    library.check_identity(loaded.lib, roll_lib, "roll_rate",
                           library.record_fingerprint(fresh.generated("roll_rate")))
    with pytest.raises(BuildError, match="not a nacgen library of design 'r50_pitch'"):
        library.check_identity(loaded.lib, roll_lib, "r50_pitch", "0" * 64)
    with pytest.raises(BuildError, match="was built for 'design=roll_rate;record="):
        library.check_identity(loaded.lib, roll_lib, "roll_rate", "0" * 64)


def test_litter_of_an_interrupted_build_is_cleaned(r50, fresh, cache, _cached):
    lib = _cached
    litter = lib.with_name(f".nacgen-tmp-999999999-{lib.name}")
    litter.write_bytes(b"half a library")
    library.record_path(lib).unlink()  # killed between the library and its record
    assert library.build(r50.spec.name, fresh.generated(r50.spec.name)) == lib
    assert not litter.exists() and library.record_path(lib).is_file()
