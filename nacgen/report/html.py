"""The few HTML pieces of the report: escaped text, tables with headers, embedded figures.

Everything is static HTML with one inline style sheet: no script, no external resource
(a figure is a ``data:image/png;base64`` URI), so the file reads the same in any browser,
offline, with JavaScript off.
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Iterable, Sequence

#: The style sheet, inline in the page's head.
STYLE = """
body { font-family: sans-serif; max-width: 75em; margin: 1em auto; padding: 0 1em;
       line-height: 1.4; color: #111; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #aaa; margin-top: 2em; }
table { border-collapse: collapse; margin: 0.5em 0; font-size: 0.85em; }
th, td { border: 1px solid #bbb; padding: 0.15em 0.4em; vertical-align: top; }
th { background: #eee; text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
tr.unhealthy td { background: #fde8e8; }
.wide { overflow-x: auto; }
figure { margin: 1em 0; } figure img { max-width: 100%; height: auto; }
figcaption { font-size: 0.85em; color: #444; }
pre, code { background: #f4f4f4; font-size: 0.85em; }
pre { padding: 0.4em; overflow-x: auto; }
p.na { font-style: italic; color: #555; }
nav ol { columns: 2; }
"""


def text(value) -> str:
    """``value`` as escaped HTML text."""
    return html.escape(str(value), quote=True)


def number(value) -> str:
    """A number as the report shows it (4 significant digits; ``-`` for None)."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return f"{value:.4g}"


def cell(value) -> str:
    """A ``<td>``: numbers right-aligned and formatted by :func:`number`."""
    if isinstance(value, (int, float)) and not isinstance(value, bool) or value is None:
        return f'<td class="num">{text(number(value))}</td>'
    return f"<td>{text(value)}</td>"


def table(headers: Sequence[str], rows: Iterable[Sequence], caption: str = "",
          row_classes: Sequence[str] | None = None, raw: bool = False) -> str:
    """A table with a header row; cells by :func:`cell` (``raw``: cells are HTML already)."""
    head = "".join(f'<th scope="col">{text(h)}</th>' for h in headers)
    body = []
    for i, row in enumerate(rows):
        cls = row_classes[i] if row_classes and row_classes[i] else ""
        cells = "".join(row) if raw else "".join(cell(v) for v in row)
        body.append(f'<tr class="{cls}">{cells}</tr>' if cls else f"<tr>{cells}</tr>")
    cap = f"<caption>{text(caption)}</caption>" if caption else ""
    return (f'<div class="wide"><table>{cap}<thead><tr>{head}</tr></thead>'
            f"<tbody>{''.join(body)}</tbody></table></div>")


def matrix(rows, caption: str) -> str:
    """A numeric matrix (or column) as a table: column numbers in the header, row numbers
    in the first column (from 1), entries by :func:`number`."""
    rows = [list(r) if isinstance(r, (list, tuple)) else [r] for r in rows]
    width = max((len(r) for r in rows), default=0)
    head = '<th scope="col">row</th>' + "".join(f'<th scope="col">{j + 1}</th>'
                                               for j in range(width))
    body = "".join(f'<tr><th scope="row">{i + 1}</th>' + "".join(cell(v) for v in r)
                   + "</tr>" for i, r in enumerate(rows))
    return (f'<div class="wide"><table class="matrix"><caption>{text(caption)}</caption>'
            f"<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table></div>")


def figure(png: bytes, alt: str, caption: str = "") -> str:
    """A PNG embedded as a data URI, with alt text and a caption."""
    if not png.startswith(b"\x89PNG\r\n\x1a\n"):
        raise ValueError(f"not a PNG: {alt}")
    data = base64.b64encode(png).decode("ascii")
    cap = f"<figcaption>{text(caption or alt)}</figcaption>"
    return (f'<figure><img src="data:image/png;base64,{data}" alt="{text(alt)}">'
            f"{cap}</figure>")


def paragraph(content: str) -> str:
    """A paragraph of plain text (escaped)."""
    return f"<p>{text(content)}</p>"


def not_applicable(sentence: str) -> str:
    """The body of a section that does not apply: one sentence saying why."""
    return f'<p class="na">{text(sentence)}</p>'


def commands(lines: Sequence[str]) -> str:
    """The commands that reproduce a section, as a code block."""
    if not lines:
        return ""
    return ("<p>Reproduce with:</p><pre><code>" + "\n".join(text(c) for c in lines)
            + "</code></pre>")


def definitions(items: Iterable[tuple[str, str]]) -> str:
    """A two-column table of names and values (with a header row)."""
    return table(("item", "value"), list(items))
