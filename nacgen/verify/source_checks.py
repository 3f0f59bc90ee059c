"""Checks that read a design's generated C: no heap, no recursion, no mutable static state.

:func:`check_sources` returns the findings of every check over a set of files;
:func:`require_clean_sources` raises :class:`~nacgen.errors.BuildError` on the
first. The checks read source text (comments and literals blanked, preprocessor
directives dropped): they do not expand macros and cannot see calls through
function pointers.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from nacgen.design.spec import C_KEYWORDS
from nacgen.errors import BuildError

HEAP_FUNCTIONS = ("malloc", "calloc", "realloc", "free")

_C_KEYWORDS = C_KEYWORDS


@dataclass(frozen=True)
class Finding:
    """One violation found by :func:`check_sources`."""

    path: Path
    line: int
    check: str
    message: str

    def __str__(self) -> str:
        return f"{self.path.name}:{self.line}: {self.check}: {self.message}"


# ---------------------------------------------------------------------------- source checks


def strip_c(text: str) -> str:
    """``text`` without comments, string/character contents and preprocessor lines.

    Newlines are kept, so offsets map to the original line numbers. Groups under
    ``#ifdef __cplusplus`` (or ``#if defined(__cplusplus)``) are removed (the C
    compiler never sees them); the ``#else`` part of such a group is kept.
    """
    return _drop_directives(_blank_comments_and_literals(text))


def _blank_comments_and_literals(text: str) -> str:
    out: list[str] = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("/*", i):
            end = text.find("*/", i + 2)
            end = n if end < 0 else end + 2
            out.append(re.sub(r"[^\n]", " ", text[i:end]))
            i = end
        elif text.startswith("//", i):
            end = text.find("\n", i)
            end = n if end < 0 else end
            out.append(" " * (end - i))
            i = end
        elif c in "\"'":
            j = i + 1
            while j < n and text[j] != c and text[j] != "\n":
                j += 2 if text[j] == "\\" else 1
            out.append(c + re.sub(r"[^\n]", " ", text[i + 1:j]) + (c if j < n else ""))
            i = j + 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def _drop_directives(text: str) -> str:
    lines = text.split("\n")
    stack: list[tuple[bool, bool]] = []  # (is a __cplusplus group, keeping the lines)
    continued = False
    for k, line in enumerate(lines):
        directive = continued or line.lstrip().startswith("#")
        if directive:
            if not continued:
                _track_conditional(line.strip().lstrip("#").strip(), stack)
            continued = line.rstrip().endswith("\\")
            lines[k] = ""
        elif not all(keep for _, keep in stack):
            lines[k] = ""
    return "\n".join(lines)


def _track_conditional(directive: str, stack: list[tuple[bool, bool]]) -> None:
    word = directive.split(None, 1)[0] if directive else ""
    rest = directive[len(word):].strip()
    cplusplus = "__cplusplus" in rest
    if word in ("if", "ifdef", "ifndef"):
        if cplusplus and (word == "ifdef" or re.fullmatch(r"defined\s*\(?\s*__cplusplus\s*\)?",
                                                           rest)):
            stack.append((True, False))
        elif cplusplus and word == "ifndef":
            stack.append((True, True))
        else:
            stack.append((False, True))
    elif word in ("else", "elif") and stack and stack[-1][0]:
        stack[-1] = (True, not stack[-1][1])
    elif word == "endif" and stack:
        stack.pop()


def _line(code: str, pos: int) -> int:
    return code.count("\n", 0, pos) + 1


def _matching(code: str, pos: int) -> int:
    """Index just past the bracket closing the one at ``pos``."""
    pairs = {"{": "}", "(": ")", "[": "]"}
    opening, depth = code[pos], 0
    for j in range(pos, len(code)):
        if code[j] == opening:
            depth += 1
        elif code[j] == pairs[opening]:
            depth -= 1
            if depth == 0:
                return j + 1
    return len(code)


def _outside_brackets(text: str) -> str:
    """``text`` with the contents of every (), [] and {} removed, brackets kept."""
    out, depth = [], 0
    for c in text:
        if c in "([{":
            if depth == 0:
                out.append(c)
            depth += 1
        elif c in ")]}":
            depth -= 1
            if depth == 0:
                out.append(c)
        elif depth == 0:
            out.append(c)
    return "".join(out)


@dataclass(frozen=True)
class FunctionDefinition:
    """A function definition found in (stripped) C code."""

    name: str
    line: int
    body: str
    body_offset: int
    is_static: bool


def _is_function_head(head: str) -> bool:
    """A declaration head ``... name(params)`` (no initializer, not a type definition)."""
    flat = _outside_brackets(head).strip()
    return (bool(re.search(r"[A-Za-z_]\w*\s*\(\)$", flat)) and "=" not in flat
            and not re.match(r"(typedef|struct|union|enum)\b", flat))


def _function_name(head: str) -> str:
    flat = _outside_brackets(head)
    return re.findall(r"([A-Za-z_]\w*)\s*\(\)", flat)[-1]


def _top_level(code: str) -> list[tuple[str, int, str | None]]:
    """File-scope items: ``(head, offset, body)``; ``body`` is None for a declaration."""
    items: list[tuple[str, int, str | None]] = []
    start = i = 0
    while i < len(code):
        c = code[i]
        if c == "{":
            end = _matching(code, i)
            head = code[start:i]
            if _is_function_head(head):
                items.append((head, start, code[i + 1:end - 1]))
                start = end
            i = end
            continue
        if c in "([":
            i = _matching(code, i)
            continue
        if c == ";":
            if code[start:i].strip():
                items.append((code[start:i], start, None))
            start = i + 1
        i += 1
    return items


def function_definitions(code: str) -> list[FunctionDefinition]:
    """The function definitions of stripped C code (see :func:`strip_c`), in order."""
    defs = []
    for head, offset, body in _top_level(code):
        if body is not None:
            lead = len(head) - len(head.lstrip())
            defs.append(FunctionDefinition(_function_name(head), _line(code, offset + lead), body,
                                           offset + len(head) + 1,
                                           bool(re.match(r"\s*static\b", head))))
    return defs


def called_names(body: str) -> set[str]:
    """Identifiers called (``name(``) in a function body, C keywords excluded."""
    return {m for m in re.findall(r"\b([A-Za-z_]\w*)\s*\(", body) if m not in _C_KEYWORDS}


def heap_findings(path: Path, code: str) -> list[Finding]:
    """Every use of a heap function (:data:`HEAP_FUNCTIONS`) in stripped code."""
    pattern = re.compile(r"\b(" + "|".join(HEAP_FUNCTIONS) + r")\b")
    return [Finding(path, _line(code, m.start()), "heap", f"uses {m.group(1)}")
            for m in pattern.finditer(code)]


def recursion_findings(codes: dict[Path, str]) -> list[Finding]:
    """Functions that can call themselves, directly or through other functions.

    The call graph spans all files: a call resolves to a ``static`` function of
    the same file, else to the external function of that name. Calls through
    function pointers are not seen.
    """
    defs = {}
    for path, code in codes.items():
        for fn in function_definitions(code):
            defs[(path if fn.is_static else None, fn.name)] = (path, fn)

    def resolve(path: Path, name: str):
        for key in ((path, name), (None, name)):
            if key in defs:
                return key
        return None

    graph = {key: {k for n in called_names(fn.body) if (k := resolve(path, n)) is not None}
             for key, (path, fn) in defs.items()}
    findings = []
    for key, (path, fn) in defs.items():
        seen, todo = set(), list(graph[key])
        while todo:
            node = todo.pop()
            if node == key:
                how = "itself" if key in graph[key] else "itself through other functions"
                findings.append(Finding(path, fn.line, "recursion", f"{fn.name} calls {how}"))
                break
            if node not in seen:
                seen.add(node)
                todo.extend(graph[node])
    return findings


def _const_object(declaration: str) -> bool:
    """Whether the declared object is const (``const`` after the last ``*`` of a pointer)."""
    text = _outside_brackets(declaration.split("=", 1)[0])
    if "*" in text:
        return bool(re.search(r"\bconst\b", text.rsplit("*", 1)[1]))
    return bool(re.search(r"\bconst\b", text))


def _object_declaration(head: str) -> bool:
    """A declaration of an object (not a prototype, typedef or bare type definition)."""
    flat = _outside_brackets(head.split("=", 1)[0]).strip()
    if re.match(r"(typedef)\b", flat) or re.search(r"[A-Za-z_]\w*\s*\(\)\s*$", flat):
        return False
    return not re.fullmatch(r"(struct|union|enum)\s*\w*\s*(\{\})?", flat)


def _summary(declaration: str) -> str:
    text = " ".join(declaration.split("=", 1)[0].split()).rstrip(";")
    return text if len(text) <= 80 else text[:77] + "..."


def static_state_findings(path: Path, code: str) -> list[Finding]:
    """Mutable objects of static storage duration: non-const file-scope objects, whether
    ``static``, external or ``extern``, and ``static`` objects inside functions."""
    findings = []
    for head, offset, body in _top_level(code):
        if body is None and _object_declaration(head) and not _const_object(head):
            lead = len(head) - len(head.lstrip())
            findings.append(Finding(path, _line(code, offset + lead), "static-state",
                                    f"mutable file-scope object: {_summary(head)}"))
    for fn in function_definitions(code):
        for m in re.finditer(r"\bstatic\b[^;]*;", fn.body):
            if not _const_object(m.group(0)):
                findings.append(Finding(path, _line(code, fn.body_offset + m.start()),
                                        "static-state",
                                        f"mutable static object in {fn.name}: "
                                        f"{_summary(m.group(0))}"))
    return findings


def check_sources(paths: Iterable[str | Path]) -> list[Finding]:
    """All findings of the heap, recursion and static-state checks on C files ``paths``.

    Raises
    ------
    BuildError
        A file cannot be read.
    """
    codes = {}
    for p in map(Path, paths):
        try:
            codes[p] = strip_c(p.read_text())
        except (OSError, UnicodeDecodeError) as exc:
            raise BuildError(f"cannot read {p} ({exc})") from None
    findings = []
    for path, code in codes.items():
        findings += heap_findings(path, code) + static_state_findings(path, code)
    return findings + recursion_findings(codes)


def require_clean_sources(paths: Iterable[str | Path]) -> None:
    """Raise unless :func:`check_sources` finds nothing.

    Raises
    ------
    BuildError
        The first finding and how many there are.
    """
    findings = check_sources(paths)
    if findings:
        raise BuildError(f"{len(findings)} source check finding(s), first: {findings[0]}")
