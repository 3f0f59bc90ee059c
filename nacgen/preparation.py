"""The preparation cache: what preparing a design computes slowly, kept as data by content.

:func:`nacgen.pipeline.prepare` (``cache=True``, as every command runs it) always loads
the design file and runs the plant module, exactly as without the cache: its ``plant()``,
``model()`` and ``scenarios()`` are the loader's to call. What it may take from here
instead of computing is :class:`Derived`: the linear design (python-control's pole
placement, Lyapunov equation and discretisations, and the seconds of importing
python-control with scipy.signal and matplotlib), the model's input map, the sizing of
the scenario classes (the true plant's reach and the loop's critical crossover by the
margin analysis) and the reach of the health verdict. The step's Function is rebuilt
each time (0.3 s): deserialising a CasADi Function can load a shared library (an
``External``), which the loader never does.

An entry is keyed (:func:`key`) on everything those results depend on: the design spec,
the objects the plant module returned (their CasADi expressions, numbers and arrays), the
bytes of the module files (the referenced modules and every module loaded from the design
file's folder), nacgen's version and the digest of its own sources, and the versions of
Python, numpy, CasADi, python-control and scipy. An entry is JSON under
``$NACGEN_BUILD_DIR/prepared/`` (:func:`nacgen.native.library.build_dir`); it is used
only when its key equals the key computed now, and it is decoded into the dataclasses of
:class:`Derived`'s fields only (:func:`decode`): numbers, arrays, tuples and those
dataclasses, no pickle, nothing from the file chooses a class or runs code. An entry
that does not match or does not decode is ignored and replaced; one that cannot be
written costs only the next command its time.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import inspect
import json
import math
import os
import sys
import typing
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import numpy as np

import nacgen
from nacgen.design.linear import LinearDesign
from nacgen.errors import GenerationError
from nacgen.fileio import write_file
from nacgen.plant.checks import InputMap
from nacgen.simulation.health import Reach
from nacgen.simulation.operation import Sizing

#: The layout of an entry; another is ignored.
FORMAT = 1
#: Packages whose versions enter the key.
PACKAGES = ("numpy", "casadi", "control", "scipy")
#: Entries kept per design name (the most recent).
KEEP = 8


@dataclass(frozen=True)
class Derived:
    """The slow results of preparing a design, as data."""

    linear: LinearDesign
    input_map: InputMap | None
    sizing: Sizing
    reach: Reach


# ---------------------------------------------------------------------------- the key


def _feed(h, obj) -> None:
    """Feed ``obj`` into the hash ``h``: its type and content, recursively."""
    if isinstance(obj, np.ndarray):
        h.update(f"array{obj.dtype.str}{obj.shape}".encode())
        h.update(np.ascontiguousarray(obj).tobytes())
    elif dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        h.update(f"<{type(obj).__qualname__}".encode())
        for f in dataclasses.fields(obj):
            h.update(f.name.encode())
            _feed(h, getattr(obj, f.name))
        h.update(b">")
    elif isinstance(obj, dict):
        h.update(b"{")
        for k, v in obj.items():
            _feed(h, k)
            _feed(h, v)
        h.update(b"}")
    elif isinstance(obj, list | tuple):
        h.update(f"{type(obj).__name__}[".encode())
        for item in obj:
            _feed(h, item)
        h.update(b"]")
    elif isinstance(obj, float):
        h.update(f"f{obj!r}".encode())
    else:  # str, int, bool, None, CasADi expressions (their full text), enums
        h.update(f"{type(obj).__qualname__}:{obj}".encode())


def digest(*objects) -> str:
    """Hex SHA-256 of ``objects``' types and contents (dataclasses field by field, arrays
    by their bytes, floats exactly, CasADi expressions by their text)."""
    h = hashlib.sha256()
    for obj in objects:
        _feed(h, obj)
    return h.hexdigest()


@functools.lru_cache(maxsize=1)
def nacgen_digest() -> str:
    """The version of nacgen and the digest of its Python sources (a development checkout
    changes without a new version)."""
    root = Path(nacgen.__file__).parent
    h = hashlib.sha256(nacgen.__version__.encode())
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes())
    return h.hexdigest()


@functools.lru_cache(maxsize=1)
def versions() -> tuple[str, ...]:
    """Python's version and those of :data:`PACKAGES` (of the module when it is imported,
    else from the package's metadata: python-control and scipy are not imported for this)."""
    found = []
    for package in PACKAGES:
        try:
            version = getattr(sys.modules.get(package), "__version__", None) \
                or metadata.version(package)
        except metadata.PackageNotFoundError:
            version = "none"
        found.append(f"{package} {version}")
    return (sys.version, *found)


def module_files(functions, base: Path) -> list[Path]:
    """The files the plant module's ``functions`` come from, and every module loaded from
    the design file's folder ``base`` (what the plant module imports from it)."""
    files = set()
    for fn in functions:
        with contextlib.suppress(TypeError, OSError):  # no file: its results still count
            files.add(Path(inspect.getsourcefile(fn)).resolve())
    folders = {os.path.abspath(base), str(base.resolve())}
    for module in list(sys.modules.values()):
        name = getattr(module, "__file__", None)
        if isinstance(name, str) and name.endswith(".py") \
                and os.path.dirname(os.path.abspath(name)) in folders:
            files.add(Path(name).resolve())
    return sorted(f for f in files if f.is_file())


def key(spec, functions, base: Path, plant, model, scenarios) -> str:
    """The key of a design's entry (module docstring)."""
    files = [(str(p), p.read_bytes()) for p in module_files(functions, base)]
    return digest(FORMAT, nacgen_digest(), versions(), spec, files, plant, model, scenarios)


# ---------------------------------------------------------------------------- the codec


def _classes(root: type) -> dict[str, type]:
    """The dataclasses reachable from ``root``'s field types (the decoder's only classes)."""
    found: dict[str, type] = {}

    def visit(tp) -> None:
        if dataclasses.is_dataclass(tp) and isinstance(tp, type):
            if tp.__qualname__ in found:
                return
            found[tp.__qualname__] = tp
            for hint in typing.get_type_hints(tp).values():
                visit(hint)
        for arg in typing.get_args(tp):
            visit(arg)

    visit(root)
    return found


def _number(x):
    x = float(x)
    return x if math.isfinite(x) else {"float": repr(x)}


def encode(obj):
    """``obj`` as JSON-ready data (tagged arrays, tuples, dicts, complex and dataclasses).

    Raises
    ------
    TypeError
        A value of another type.
    """
    if obj is None or isinstance(obj, bool | int | str):
        return obj
    if isinstance(obj, float | np.floating):
        return _number(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, complex | np.complexfloating):
        return {"complex": [_number(obj.real), _number(obj.imag)]}
    if isinstance(obj, np.ndarray):
        values = obj.ravel()
        return {"array": obj.dtype.kind, "shape": list(obj.shape),
                "data": [encode(v.item()) for v in values]}
    if isinstance(obj, tuple):
        return {"tuple": [encode(v) for v in obj]}
    if isinstance(obj, list):
        return [encode(v) for v in obj]
    if isinstance(obj, dict):
        return {"dict": [[encode(k), encode(v)] for k, v in obj.items()]}
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {"dataclass": type(obj).__qualname__,
                "fields": {f.name: encode(getattr(obj, f.name))
                           for f in dataclasses.fields(obj) if f.init}}
    raise TypeError(f"the preparation cache holds no {type(obj).__name__}")


def decode(data, classes: dict[str, type]):
    """The value :func:`encode` wrote; dataclasses only of ``classes`` (by name).

    Raises
    ------
    ValueError
        Data :func:`encode` does not write, or a class not in ``classes``.
    """
    if data is None or isinstance(data, bool | int | float | str):
        return data
    if isinstance(data, list):
        return [decode(v, classes) for v in data]
    if not isinstance(data, dict) or len(data) not in (1, 2, 3):
        raise ValueError("not an entry of the preparation cache")
    if "float" in data:
        return float(data["float"])
    if "complex" in data:
        real, imag = (decode(v, classes) for v in data["complex"])
        return complex(real, imag)
    if "tuple" in data:
        return tuple(decode(v, classes) for v in data["tuple"])
    if "dict" in data:
        return {decode(k, classes): decode(v, classes) for k, v in data["dict"]}
    if "array" in data:
        kind = {"f": float, "c": complex, "i": int, "b": bool}[data["array"]]
        values = [decode(v, classes) for v in data["data"]]
        return np.array(values, dtype=kind).reshape(data["shape"])
    if "dataclass" in data:
        cls = classes.get(data["dataclass"])
        fields = {f.name for f in dataclasses.fields(cls) if f.init} if cls else set()
        if cls is None or set(data["fields"]) != fields:
            raise ValueError(f"not a class of the preparation cache: {data['dataclass']}")
        return cls(**{k: decode(v, classes) for k, v in data["fields"].items()})
    raise ValueError("not an entry of the preparation cache")


# ---------------------------------------------------------------------------- the store


def folder() -> Path:
    """Where entries are kept: ``<build dir>/prepared``."""
    from nacgen.native.library import build_dir

    return build_dir() / "prepared"


def entry_path(name: str, entry_key: str) -> Path:
    """The file of the entry ``entry_key`` of design ``name``."""
    return folder() / f"{name}-{entry_key[:24]}.json"


def load(name: str, entry_key: str) -> Derived | None:
    """The entry of ``entry_key``, or None (none, another key, another format, or data that
    does not decode)."""
    try:
        record = json.loads(entry_path(name, entry_key).read_text(encoding="utf-8"))
        if not (isinstance(record, dict) and record.get("format") == FORMAT
                and record.get("key") == entry_key):
            return None
        derived = decode(record["derived"], _classes(Derived))
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None
    return derived if isinstance(derived, Derived) else None


def store(name: str, entry_key: str, derived: Derived) -> Path | None:
    """Write the entry (atomically); keep the :data:`KEEP` most recent of ``name``. None when
    it cannot be written (the cache is an optimisation: the command goes on)."""
    path = entry_path(name, entry_key)
    text = json.dumps({"format": FORMAT, "key": entry_key, "nacgen": nacgen.__version__,
                       "derived": encode(derived)}, allow_nan=False)
    try:
        write_file(path, text + "\n")
        entries = sorted(path.parent.glob(f"{name}-*.json"), key=lambda p: p.stat().st_mtime)
        for old in entries[:-KEEP]:
            old.unlink()
    except (GenerationError, OSError):
        return None
    return path

