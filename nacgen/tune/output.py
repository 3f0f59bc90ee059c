"""The tuned design file (the original's text with the tuned values, comments kept) and the
before/after table."""

from __future__ import annotations

from pathlib import Path

import tomlkit

from nacgen.fileio import write_file
from nacgen.tune.objective import Evaluation
from nacgen.tune.space import rounded as _round


def toml_value(value):
    """A design value as the design file writes it: poles as numbers or ``[re, im]``."""
    if isinstance(value, tuple):
        if any(isinstance(v, complex) for v in value):
            out = []
            for p in value:
                if p.imag == 0:
                    out.append(_round(p.real))
                elif p.imag > 0:
                    out.append([_round(p.real), _round(p.imag)])
            return out
        return [toml_value(v) for v in value]
    if isinstance(value, float):
        return _round(value)
    return value


def tuned_text(original: str, values: dict) -> str:
    """``original`` (a design file's text) with ``values`` (``section.key -> value``) set;
    comments, order and every other key kept; a missing key is added to its section."""
    doc = tomlkit.parse(original)
    for key, value in values.items():
        section, _, name = key.rpartition(".")
        table = doc
        if section:
            if section not in doc:
                doc.add(section, tomlkit.table())
            table = doc[section]
        table[name] = toml_value(value)
    return tomlkit.dumps(doc)


def write_tuned(path: str | Path, original: str, values: dict) -> Path:
    """Write the tuned design file atomically (a failure leaves no partial file)."""
    return write_file(path, tuned_text(original, values))


TERMS = ("objective", "tracking", "unhealthy", "wrong_side", "rate_limited", "network_worse",
         "network_benefit", "drift", "delay_floor")


def table(before: Evaluation, after: Evaluation, values_before: dict, values_after: dict,
          unit: str) -> str:
    """The before/after table: the objective's terms, then every tuned value, then the
    error scored of each scenario with the network on
    (:func:`~nacgen.simulation.metrics.scored_error`)."""
    def num(v):
        return f"{v:.4g}" if isinstance(v, float) else str(v)
    lines = ["| | before | after |", "|---|---|---|"]
    for term in TERMS:
        b = before.objective if term == "objective" else before.terms.get(term)
        a = after.objective if term == "objective" else after.terms.get(term)
        lines.append(f"| {term} | {num(b)} | {num(a)} |")
    lines.append(f"| worst scenario | {before.terms.get('worst')} | {after.terms.get('worst')} |")
    for key in values_before:
        lines.append(f"| {key} | {num(toml_value(values_before[key]))} | "
                     f"{num(toml_value(values_after[key]))} |")
    suffix = f" ({unit})" if unit else ""
    for name, b in before.errors.items():
        if name in after.errors:
            lines.append(f"| {name}: error{suffix} | {num(b)} | {num(after.errors[name])} |")
    return "\n".join(lines) + "\n"
