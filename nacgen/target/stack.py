"""Worst-case stack of an entry point over the whole call graph of a linked image.

GCC's ``-fcallgraph-info=su`` writes one VCG graph per translation unit: a node per
function (label: name, location, ``N bytes (static|dynamic|dynamic,bounded)`` as
``-fstack-usage`` has it), an edge per call, and an ellipse node without a size for a
function defined elsewhere. :func:`parse_ci` merges the graphs of the objects (global
functions by name, static ones by file and name).

The C library's functions (``expf``, ``sqrtf``, ``memcpy``, their callees) have no
``.ci``. Their frames are bounded from the linked image's disassembly
(:func:`library_frames`): every byte a function's body pushes (``push``, ``vpush``,
``stmdb sp!``, ``str ..., [sp, #-n]!``) plus every ``sub sp, #n``, and its direct callees
(``bl``, tail ``b``). Summing every push of a body over-counts a function with several
exits, never under-counts a straight prologue. A function that moves ``sp`` by a register
or calls through a pointer is reported as not bounded (``unbounded``); so is a function
found in neither. Aliases (``__aeabi_dadd`` = ``__adddf3``) are resolved by address.

:func:`worst_case` walks the graph from the entry (recursion is an error) and returns the
deepest path. Not included: the exception frame when the step runs in, or is preempted
by, an interrupt (26 words with the FP context, per level) and the preempting handler.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from nacgen.errors import BuildError

_NODE = re.compile(r'node:\s*\{\s*title:\s*"(?P<title>[^"]*)"\s*label:\s*"(?P<label>[^"]*)"')
_EDGE = re.compile(r'edge:\s*\{\s*sourcename:\s*"(?P<src>[^"]*)"\s*targetname:\s*"(?P<dst>[^"]*)"')
_BYTES = re.compile(r"(\d+) bytes \(([a-z,]+)\)")
_FUNC = re.compile(r"^[0-9a-f]+ <(?P<name>[^>]+)>:$")
_INSN = re.compile(r"^\s+[0-9a-f]+:\s+(?P<mnem>[a-z][a-z0-9.]*)\s*(?P<ops>.*)$")
_TARGET = re.compile(r"<(?P<name>[^>+]+)>")
_REG = re.compile(r"^(?P<kind>[rsd])(?P<num>\d+)$")
_REG_ALIAS = {"fp", "ip", "sp", "lr", "pc", "sl", "sb"}
_BRANCH = re.compile(r"^(bl|b|blx|b(eq|ne|cs|cc|mi|pl|hi|ls|ge|lt|gt|le))$")


@dataclass
class Frame:
    """One function's own stack frame and where the figure comes from."""

    name: str
    bytes: int | None  # None: unknown
    source: str  # "su" (GCC), "disassembly" (the image), "unknown"
    qualifier: str = ""  # GCC's static / dynamic / dynamic,bounded
    note: str = ""  # why the frame is not bounded


@dataclass
class CallGraph:
    """Frames by title and the callees of each title."""

    frames: dict[str, Frame] = field(default_factory=dict)
    calls: dict[str, set[str]] = field(default_factory=dict)


@dataclass(frozen=True)
class StackResult:
    """The deepest path from an entry."""

    entry: str
    bytes: int
    path: tuple[tuple[str, int, str], ...]  # (function, own bytes, source)
    unbounded: tuple[str, ...]  # functions whose frame is unknown or not bounded

    def to_record(self) -> dict:
        """JSON-ready."""
        return {"entry": self.entry, "bytes": self.bytes,
                "path": [{"function": f, "bytes": b, "source": s} for f, b, s in self.path],
                "unbounded": list(self.unbounded)}


def _function_name(title: str) -> str:
    """``/path/file.c:name.constprop.0`` -> ``name.constprop.0``; global names are bare."""
    return title.rsplit(":", 1)[-1]


def parse_ci(texts: list[str]) -> CallGraph:
    """Merge the ``.ci`` graphs ``texts``."""
    graph = CallGraph()
    for text in texts:
        for m in _NODE.finditer(text):
            title, label = m.group("title"), m.group("label")
            size = _BYTES.search(label)
            if size:
                graph.frames[title] = Frame(_function_name(title), int(size.group(1)), "su",
                                            size.group(2))
            elif title not in graph.frames:  # declared only: defined in another unit
                graph.frames[title] = Frame(title, None, "unknown", note="no .su")
        for m in _EDGE.finditer(text):
            graph.calls.setdefault(m.group("src"), set()).add(m.group("dst"))
    return graph


def register_list_bytes(ops: str) -> int:
    """Bytes pushed by a register list: ``{r4, r5-r7, lr}``, ``{s16-s21}``, ``{d8-d9}``."""
    inner = ops[ops.index("{") + 1:ops.index("}")]
    total = 0
    for item in (p.strip() for p in inner.split(",")):
        if item in _REG_ALIAS:
            total += 4
            continue
        low, _, high = item.partition("-")
        first, last = _REG.match(low), _REG.match(high or low)
        if not first or not last:
            raise BuildError(f"stack analysis: register list item {item!r} not understood")
        count = int(last.group("num")) - int(first.group("num")) + 1
        total += count * (8 if first.group("kind") == "d" else 4)
    return total


def frame_bytes(mnemonic: str, ops: str) -> tuple[int, str]:
    """Stack bytes one instruction allocates (0 if none), and a note when not bounded."""
    base = mnemonic.split(".")[0]
    if base in ("push", "vpush") or (base in ("stmdb", "stmfd") and ops.startswith("sp!")):
        return register_list_bytes(ops), ""
    if base in ("sub", "subw") and re.match(r"sp,\s*(sp,\s*)?#", ops):
        return int(re.search(r"#(\d+)", ops).group(1)), ""
    if base in ("sub", "subw") and re.match(r"sp,\s*(sp,\s*)?r", ops):
        return 0, "sp moved by a register"
    pre_index = re.search(r"\[sp,\s*#-(\d+)\]!", ops)
    if base.startswith("str") and pre_index:
        return int(pre_index.group(1)), ""
    return 0, ""


def library_frames(disassembly: str, symbols: str) -> tuple[dict[str, Frame], dict[str, set]]:
    """Frames and direct callees of every function of an image.

    Parameters
    ----------
    disassembly : str
        ``objdump -d --no-show-raw-insn`` of the image.
    symbols : str
        ``nm`` of the image (for the aliases of one address).
    """
    frames: dict[str, Frame] = {}
    calls: dict[str, set[str]] = {}
    current = None
    for line in disassembly.splitlines():
        m = _FUNC.match(line)
        if m:
            current = m.group("name")
            frames[current], calls[current] = Frame(current, 0, "disassembly"), set()
            continue
        insn = _INSN.match(line)
        if current is None or insn is None:
            continue
        mnemonic, ops = insn.group("mnem"), insn.group("ops")
        size, note = frame_bytes(mnemonic, ops)
        frame = frames[current]
        frame.bytes += size
        frame.note = note or frame.note
        base = mnemonic.split(".")[0]
        if _BRANCH.match(base):
            target = _TARGET.search(ops)
            if target and target.group("name") != current:
                calls[current].add(target.group("name"))
            elif base == "blx" and not target:
                frame.note = "indirect call"
    by_address: dict[str, list[str]] = {}
    for line in symbols.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[1] in "TtWw":
            by_address.setdefault(parts[0], []).append(parts[2])
    for names in by_address.values():
        known = next((n for n in names if n in frames), None)
        for name in names:
            if known is not None and name not in frames:
                frames[name], calls[name] = frames[known], calls[known]
    return frames, calls


def worst_case(graph: CallGraph, entry: str, library: tuple[dict, dict] = ({}, {})
               ) -> StackResult:
    """The deepest stack from ``entry``: GCC's frames, the image's for the library.

    Raises
    ------
    BuildError
        The graph is recursive from ``entry``.
    """
    lib_frames, lib_calls = library
    by_name = {f.name: t for t, f in graph.frames.items() if f.source == "su"}

    def resolve(title: str) -> tuple[Frame, set[str]]:
        frame = graph.frames.get(title)
        if frame is not None and frame.source == "su":
            return frame, graph.calls.get(title, set())
        name = _function_name(title)
        if name in by_name:
            return graph.frames[by_name[name]], graph.calls.get(by_name[name], set())
        if name in lib_frames:
            return lib_frames[name], lib_calls.get(name, set())
        return Frame(name, None, "unknown", note="no .su, not in the image"), set()

    memo: dict[str, tuple[int, tuple]] = {}
    unbounded: set[str] = set()

    def visit(title: str, active: tuple[str, ...]) -> tuple[int, tuple]:
        if title in active:
            raise BuildError(f"stack analysis: recursion {' -> '.join((*active, title))}")
        if title not in memo:
            frame, callees = resolve(title)
            dynamic = "dynamic" in frame.qualifier and "bounded" not in frame.qualifier
            if frame.bytes is None or frame.note or dynamic:
                unbounded.add(f"{frame.name} ({frame.note or frame.qualifier})")
            deepest = max((visit(c, (*active, title)) for c in sorted(callees)),
                          key=lambda depth: depth[0], default=(0, ()))
            own = frame.bytes or 0
            memo[title] = (own + deepest[0], ((frame.name, own, frame.source), *deepest[1]))
        return memo[title]

    total, path = visit(entry, ())
    return StackResult(entry, total, path, tuple(sorted(unbounded)))
