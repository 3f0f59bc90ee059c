"""Target results: ``report.json`` of a ``nacgen target --out`` folder (``--target DIR``)."""

from __future__ import annotations

from nacgen.report import html
from nacgen.report.evidence import Evidence
from nacgen.report.section import Section, not_applicable

KEY, TITLE = "target", "Target"
#: The rows shown: (label, key of report.json).
ROWS = (("MCU", "mcu"), ("board", "board"), ("precision", "precision"),
        ("text (B)", "text_bytes"), ("rodata (B)", "rodata_bytes"), ("data (B)", "data_bytes"),
        ("bss (B)", "bss_bytes"), ("worst-case stack (B)", "stack_bytes"),
        ("PIL samples", "pil_samples"), ("PIL within bound", "pil_within_bound"),
        ("PIL", "pil_explanation"), ("instructions per step", "instructions_per_step"))


def section(ev: Evidence) -> Section:
    t = ev.target
    if t is None:
        return not_applicable(KEY, TITLE, "No target results for this report: give the "
                              "folder of nacgen target (--target DIR).")
    from nacgen.target.report import failures

    rows = [(label, t.get(key)) for label, key in ROWS]
    rows += [(f"image {k} (B)", v) for k, v in t.get("image", {}).items()]
    rows += [(f"PIL max |target - host|, {k}", v)
             for k, v in t.get("pil_max_abs_diff_per_output", {}).items()]
    failed = failures(t)
    verdict = html.paragraph("Target checks failed: " + "; ".join(failed) if failed
                             else "Every target check passed.")
    return Section(KEY, TITLE, html.paragraph(f"Read from {ev.target_dir}/report.json "
                                              "(written by nacgen target).")
                   + html.definitions(rows) + verdict,
                   (f"nacgen target {ev.design_file} --mcu {t['mcu']} --precision "
                    f"{t['precision']} --scenario {t['scenario']}"
                    + (" --exact" if t.get("pil_exp") == "portable" else "")
                    + f" --out {ev.target_dir}",))
