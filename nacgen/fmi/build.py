"""An FMU of a design's controller step or of its true plant: sources, binary, archive.

:func:`build` renders the design's generated C (the same files ``nacgen generate`` writes,
in the precision asked for), the wrapper (``templates/``: the model of the FMU kind, the
core, the FMI 2 or 3 interface) and the standard's headers, derives the instantiation
token from all of them, compiles the binary for this platform and packs the archive:

* ``modelDescription.xml`` (:mod:`nacgen.fmi.description`);
* ``binaries/<platform>/<identifier>.so`` (``-fvisibility=hidden``: only the FMI
  functions are exported, so two FMUs of one design in one process cannot bind each
  other's symbols);
* ``sources/``: every C file and header, and (FMI 3) ``buildDescription.xml``;
* ``documentation/README.txt`` (how it steps, how to rebuild) and
  ``documentation/licenses/fmi-headers.txt``.

The token is the SHA-256 of the design record, the sources and the model description (a
gain's default is a start value there), as a GUID: a different design gives a different
token, the same design the same. The archive is byte-identical for the same design,
precision, FMI version and compiler: fixed entry times and modes, sorted entries, the
sources compiled from their folder by relative name (no path of the machine in the binary).
A binary is cached in the library cache (:func:`nacgen.native.library.build_dir`) under the
digest of the compiler, the flags and the sources, verified as the libraries are.
"""

from __future__ import annotations

import hashlib
import io
import json
import platform
import string
import struct
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from nacgen import __version__, codegen
from nacgen.codegen.generate import RECORD_FILE, controller_sources, plant_sources
from nacgen.codegen.interface import DRIVER_ERRORS, RUN_SETTINGS_FIELDS, prefix
from nacgen.codegen.precision import c_literal, template_values
from nacgen.controller.status import UNHEALTHY, Status
from nacgen.errors import GenerationError
from nacgen.fileio import write_file
from nacgen.fmi import description
from nacgen.fmi.variables import (
    DERIVED_SETTINGS,
    NORMED_SEGMENTS,
    Interface,
    Variable,
    controller_variables,
    plant_variables,
)
from nacgen.native.library import build_dir, file_digest, record_path, verified
from nacgen.native.toolchain import STRICT_FLAGS, compile_c, find_compiler

#: The FMI versions and FMU kinds nacgen writes.
FMI_VERSIONS = (2, 3)
KINDS = ("controller", "plant")
#: Flags of the FMU's binary: the library's, exporting the FMI functions only.
FLAGS = (*STRICT_FLAGS, "-fvisibility=hidden")
#: The standard's headers the wrapper of each version includes.
FMI_HEADERS = {2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
               3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")}
#: The wrapper's files that are the same for every FMU.
CORE_FILES = ("fmu_core.h", "fmu_core.c")
#: The time of every archive entry (the zip format's earliest).
ZIP_TIME = (1980, 1, 1, 0, 0, 0)
#: Stands for the token while the token is computed (the same length: a GUID).
PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"
_ACCESS = {"independent": "FMU_INDEPENDENT", "input": "FMU_INPUT", "output": "FMU_OUTPUT",
           "tunable": "FMU_TUNABLE", "fixed": "FMU_FIXED"}


@dataclass(frozen=True)
class Fmu:
    """A built FMU: its identity and the archive's bytes."""

    kind: str
    version: int
    precision: str
    identifier: str
    token: str
    platform: str
    interface: Interface
    archive: bytes

    def summary(self, path: Path | None = None) -> dict:
        """What ``nacgen fmu --json`` prints of it."""
        def names(causality: str) -> list[str]:
            return [v.name for v in self.interface.variables if v.causality == causality]

        return {"kind": self.kind, "fmi_version": f"{self.version}.0",
                "precision": self.precision, "model_identifier": self.identifier,
                "token": self.token, "platform": self.platform,
                **({"path": str(path)} if path is not None else {}),
                "bytes": len(self.archive),
                "sha256": hashlib.sha256(self.archive).hexdigest(),
                "inputs": names("input"), "outputs": names("output"),
                "parameters": names("parameter")}


def identifier(design_name: str, kind: str) -> str:
    """The model identifier (and binary name) of an FMU: the design's name, ``NAME_plant``."""
    return design_name if kind == "controller" else f"{design_name}_plant"


def platform_folder(version: int) -> str:
    """The ``binaries/`` folder of this platform in FMI ``version``.

    Raises
    ------
    GenerationError
        A platform the version names no folder for.
    """
    machine = platform.machine().lower()
    bits = struct.calcsize("P") * 8
    system = {"linux": "linux", "darwin": "darwin", "win32": "windows"}.get(sys.platform)
    if version == 2:
        names = {"linux": "linux", "darwin": "darwin", "windows": "win"}
        if system is not None:
            return f"{names[system]}{bits}"
    else:
        arch = {"x86_64": "x86_64", "amd64": "x86_64", "aarch64": "aarch64",
                "arm64": "aarch64"}.get(machine, "x86" if machine in ("i386", "i686") else None)
        if system is not None and arch is not None:
            return f"{arch}-{system}"
    raise GenerationError(f"FMI {version} names no binaries folder for {sys.platform} "
                          f"{machine}: build from the FMU's sources/ there")


def _library_suffix() -> str:
    return {"darwin": ".dylib", "win32": ".dll"}.get(sys.platform, ".so")


def _c_string(text: str) -> str:
    return json.dumps(text, ensure_ascii=True)


def _render(template: str, values: dict[str, str]) -> bytes:
    text = (resources.files("nacgen.fmi") / "templates" / template).read_text(encoding="utf-8")
    banner = (f"/* Generated by nacgen {__version__} from template {template}: do not edit; "
              "rebuild the FMU with 'nacgen fmu'. */")
    return string.Template(text).substitute(values, banner=banner).encode()


def _access(v: Variable) -> str:
    if v.constant:
        return "FMU_CONSTANT"
    return _ACCESS[v.variability if v.causality == "parameter" else v.causality]


def _variable_table(interface: Interface) -> str:
    rows = []
    for vr, v in enumerate(interface.variables):
        kind = "FMU_INT32" if v.type == "Int32" else "FMU_FLOAT64"
        start = c_literal(v.start if v.start is not None else 0.0, "double")
        rows.append(f"  {{{_c_string(v.name)}, {kind}, {_access(v)}, {start}}}, /* {vr} */")
    return "\n".join(rows)


def _groups(interface: Interface) -> str:
    lines = []
    for group, (first, size) in interface.groups.items():
        key = group.upper()
        lines += [f"#define FMU_VR_{key} {first}", f"#define FMU_N_{key} {size}"]
    return "\n".join(lines)


def _controller_values(name: str, real: str) -> dict[str, str]:
    p = prefix(name)
    norms = [f"  s->value[FMU_VR_NORMS + {i}] = frobenius(&s->data.state[{p}_STATE_{seg.upper()}"
             f"_OFFSET], {p}_STATE_{seg.upper()}_SIZE);" for i, seg in enumerate(NORMED_SEGMENTS)]
    bits = [f"  {{{int(bit)}L, {_c_string(bit.meaning)}}}," for bit in Status if bit & UNHEALTHY]
    return {"header": f"{name}_controller.h", "norms": "\n".join(norms),
            "status_bits": "\n".join(bits),
            "data": f"  {real} state[{p}_NX]; /* the controller state */"}


def _plant_values(name: str, real: str) -> dict[str, str]:
    derived = {"sample_time": f"({real}) FMU_SAMPLE_TIME",
               "delay_substeps": "s->data.delay_substeps",
               "delay_fraction": f"({real}) s->data.delay_fraction"}
    fill = []
    for field, ctype, _ in RUN_SETTINGS_FIELDS:
        cast = f"({real}) " if ctype == "real" else f"({ctype}) "
        value = derived[field] if field in DERIVED_SETTINGS else \
            f"{cast}s->value[FMU_VR_{field.upper()}]"
        fill.append(f"  out->{field} = {value};")
    codes = [e.code for e in DRIVER_ERRORS]
    if codes != list(range(len(codes))):
        raise GenerationError("the drivers' status codes are not 0, 1, 2...: the plant FMU's "
                              "message table assumes so")
    errors = [f"  {_c_string(f'{e.name}: {e.message}')}," for e in DRIVER_ERRORS]
    return {"header": f"{name}_plant_loop.h", "settings": "\n".join(fill),
            "driver_errors": "\n".join(errors),
            "data": "\n".join([f"  {name}_plant_loop loop; /* plant, actuator, delay line */",
                               "  long long delay_substeps; /* the input delay: whole substeps */",
                               "  double delay_fraction; /* and a fraction of one */"])}


def _readme(ident: str, kind: str, version: int, folder: str, ts: float) -> bytes:
    other = ("win64, darwin64, linux64" if version == 2
             else "x86_64-windows, aarch64-darwin, x86_64-linux")
    build = ("sources/buildDescription.xml lists the files for an importer that builds "
             "FMUs." if version == 3 else "modelDescription.xml lists them (SourceFiles).")
    return "\n".join([
        f"{ident}.fmu: the {kind} of a nacgen design, FMI {version}.0 co-simulation.",
        "",
        f"Sample time {ts:g} s. A doStep of k sample times computes k samples, each from the",
        "inputs set before the doStep (held over it); a step that is not a whole number of",
        "sample times, or a call in the wrong state, returns an error and logs why. Outputs",
        "do not depend on inputs at the same communication point. For a closed loop of the",
        "controller and the plant FMU that reproduces nacgen's own closed loop (NAME_sim),",
        "step the controller first and give its delta_c to the plant before the plant's",
        "doStep (Gauss-Seidel); stepping both from the previous outputs (Jacobi) adds one",
        "sample of delay.",
        "",
        f"Built for {folder}. To rebuild on another platform ({other}...),",
        "from the unzipped FMU's folder, with any C99 compiler:",
        "",
        f"  cc -std=c99 -O2 -shared -fPIC -fvisibility=hidden -o {ident}{_library_suffix()} \\",
        "      sources/*.c -lm",
        "",
        f"and put the library into binaries/<platform>/ as {ident} with the platform's suffix",
        "(.so, .dylib, .dll), then zip the folder again. sources/ holds every file the build",
        "needs, the FMI headers included (their licence: documentation/licenses/",
        f"fmi-headers.txt); {build}", ""]).encode()


def _sources(prepared, kind: str, version: int, precision: str, interface: Interface
             ) -> tuple[dict[str, bytes], bytes]:
    """The files of ``sources/`` (with :data:`PLACEHOLDER` for the token) and the design
    record's bytes."""
    from nacgen import pipeline

    name = prepared.spec.name
    generated = codegen.render(pipeline.generation_inputs(prepared, precision))
    design_c = controller_sources(name) if kind == "controller" else plant_sources(name)
    design_files = [f for c in design_c for f in (c, c.removesuffix(".c") + ".h")]
    real = template_values(precision)
    common = {"name": name, "P": prefix(name), "kind": kind, **real,
              "identifier": identifier(name, kind), "token": PLACEHOLDER,
              "sample_time": c_literal(prepared.spec.sample_time, "double"),
              "n_variables": str(len(interface.variables)), "groups": _groups(interface),
              "variable_table": _variable_table(interface)}
    values = {**common, **(_controller_values(name, real["real"]) if kind == "controller"
                           else _plant_values(name, real["real"]))}
    if kind == "controller":
        values["groups"] += f"\n#define FMU_VR_STATUS (FMU_VR_DIAG + {prefix(name)}_DIAG_STATUS)"
    files = {f: generated[f] for f in design_files}
    files["fmu_model.h"] = _render("fmu_model.in.h", values)
    files["fmu_model.c"] = _render(f"fmu_{kind}.in.c", values)
    templates = resources.files("nacgen.fmi") / "templates"
    for core in (*CORE_FILES, f"fmu_fmi{version}.c"):
        files[core] = (templates / core).read_bytes()
    headers = resources.files("nacgen.fmi") / "headers"
    for header in FMI_HEADERS[version]:
        files[header] = (headers / header).read_bytes()
    return files, generated[RECORD_FILE]


def _token(parts: dict[str, bytes]) -> str:
    digest = hashlib.sha256()
    for key in sorted(parts):
        digest.update(key.encode() + b"\0" + parts[key] + b"\0")
    h = digest.hexdigest()
    return f"{{{h[0:8]}-{h[8:12]}-{h[12:16]}-{h[16:20]}-{h[20:32]}}}"


def _compile(files: dict[str, bytes], ident: str) -> bytes:
    """The binary of ``sources/``: compiled from their folder by relative name (no path of
    the machine in it), or the verified copy in the build cache of the same sources."""
    cc = find_compiler()
    digest = hashlib.sha256("\0".join((cc, *FLAGS)).encode())
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + files[name] + b"\0")
    key = digest.hexdigest()
    library = f"{ident}{_library_suffix()}"
    cached = build_dir() / f"fmu-{ident}_{key[:16]}{_library_suffix()}"
    if verified(cached, key):
        return cached.read_bytes()
    with tempfile.TemporaryDirectory(prefix="nacgen-fmu-") as tmp:
        folder = Path(tmp, "sources")
        folder.mkdir()
        for name, content in files.items():
            (folder / name).write_bytes(content)
        sources = sorted(n for n in files if n.endswith(".c"))
        compile_c(sources, Path("..", library), FLAGS, f"C compiler on the FMU {ident}",
                  cc=cc, cwd=folder)
        binary = Path(tmp, library).read_bytes()
    try:
        write_file(cached, binary)
        write_file(record_path(cached), json.dumps({"sources": key,
                                                    "library": file_digest(cached)}) + "\n")
    except GenerationError:
        pass  # an unwritable cache costs the next build its compile, nothing else
    return binary


def archive(files: dict[str, bytes]) -> bytes:
    """A zip of ``files`` (name -> bytes) that depends on nothing but them."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as zf:
        for name in sorted(files):
            info = zipfile.ZipInfo(name, date_time=ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = 3
            info.external_attr = (0o755 if name.startswith("binaries/") else 0o644) << 16
            zf.writestr(info, files[name], compresslevel=9)
    return buffer.getvalue()


def build(prepared, kind: str = "controller", version: int = 2,
          precision: str | None = None) -> Fmu:
    """The FMU of a :class:`~nacgen.pipeline.PreparedDesign`: its ``kind`` (``controller``
    or ``plant``) in FMI ``version`` (2 or 3), of the generated C in ``precision`` (default:
    the design's).

    Raises
    ------
    GenerationError
        An unknown kind or version, a platform without an FMI binaries folder, a variable
        name used twice.
    CompileError
        The compiler fails or warns.
    """
    if kind not in KINDS:
        raise GenerationError(f"FMU kind must be one of {', '.join(KINDS)}, got {kind!r}")
    if version not in FMI_VERSIONS:
        raise GenerationError(f"FMI version must be 2 or 3, got {version!r}")
    precision = precision or prepared.precision
    folder = platform_folder(version)
    interface = (controller_variables if kind == "controller" else plant_variables)(
        prepared, precision)
    name, ts = prepared.spec.name, prepared.spec.sample_time
    ident = identifier(name, kind)
    sources, record = _sources(prepared, kind, version, precision, interface)
    names = sorted(sources) + (["buildDescription.xml"] if version == 3 else [])
    what = (f"nacgen's neural-network augmented adaptive controller of design {name}, one "
            f"guarded step of the generated {precision} C per sample of {ts:g} s"
            if kind == "controller" else
            f"the true plant {prepared.plant.name} of nacgen design {name}: real actuator, "
            f"input delay, RK4 in the generated {precision} C, sampled every {ts:g} s")

    def model_description(token: str) -> bytes:
        return description.model_description(
            interface, version, ident, token, what, ts,
            prepared.scenarios["nominal"].duration, names)

    token = _token({**{f"sources/{k}": v for k, v in sources.items()},
                    RECORD_FILE: record, "modelDescription.xml": model_description(PLACEHOLDER),
                    "build": f"nacgen {__version__};fmi{version};{kind};{precision}".encode()})
    sources["fmu_model.h"] = sources["fmu_model.h"].replace(PLACEHOLDER.encode(), token.encode())
    entries = {f"sources/{k}": v for k, v in sources.items()}
    if version == 3:
        entries["sources/buildDescription.xml"] = description.build_description(ident, names)
    entries["modelDescription.xml"] = model_description(token)
    entries[f"binaries/{folder}/{ident}{_library_suffix()}"] = _compile(sources, ident)
    entries["documentation/README.txt"] = _readme(ident, kind, version, folder, ts)
    entries["documentation/licenses/fmi-headers.txt"] = (
        resources.files("nacgen.fmi") / "headers" / "LICENSE.txt").read_bytes()
    return Fmu(kind, version, precision, ident, token, folder, interface, archive(entries))


def write(fmu: Fmu, path: str | Path) -> Path:
    """Write the FMU's archive to ``path``, atomically."""
    return write_file(path, fmu.archive)
