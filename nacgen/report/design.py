"""The plant, the designer's model, the relative degree and the linear design (11)-(20),
(27), (30): as the generated code's design record (``design_record.json``) states them."""

from __future__ import annotations

from nacgen.report import html
from nacgen.report.evidence import Evidence
from nacgen.report.section import Section


def complex_text(pair) -> str:
    """An eigenvalue or pole of the record (``[re, im]``) as text."""
    re, im = pair
    if im == 0:
        return html.number(re)
    return f"{html.number(re)} {'+' if im > 0 else '-'} {html.number(abs(im))}j"


def _values(pairs) -> str:
    return ", ".join(complex_text(p) for p in pairs)


def plant_section(ev: Evidence) -> Section:
    plant, spec = ev.record["plant"], ev.record["spec"]
    out, inp = plant["output"], plant["input"]
    rows = [
        ("true plant", f"{spec['plant']} (n = {plant['n']}: {', '.join(plant['state_names'])})"),
        ("controlled output y", f"{out['name']} ({out['unit'] or 'no unit'} shown)"),
        ("input u", f"{inp['name']} ({inp['unit'] or 'no unit'})"),
        ("input delay", f"{html.number(plant['input_delay'])} s"),
        ("uncertain parameters", ", ".join(plant["parameter_names"]) or "none"),
        ("designer's model (3)", spec["model"]),
        ("relative degree r (2), (5)", str(spec["relative_degree"])),
        ("sample time", f"{html.number(spec['sample_time'])} s"),
        ("scenario library", spec["scenarios"]),
    ]
    return Section("plant", "Plant, model and relative degree", html.definitions(rows),
                   (f"nacgen generate {ev.design_file}",))


def linear_section(ev: Evidence) -> Section:
    r, spec = ev.record, ev.record["spec"]
    poles = html.table(
        ("what", "placed at", "result"),
        [("reference model (30)", _values(spec["reference_model"]["poles"]),
          _values(r["reference_model"]["eig"])),
         ("compensator feedback (17)", _values(spec["compensator"]["feedback_poles"]),
          "eigenvalues of Abar: " + _values(r["Abar_eig"])),
         ("compensator observer (17)", _values(spec["compensator"]["observer_poles"]), "-"),
         ("error observer (19)-(20)", _values(spec["observer"]["poles"]),
          "eigenvalues of Abar - K Cbar: " + _values(r["Abar_minus_KCbar_eig"])),
         ("P of (27), eigenvalues", "-", _values(r["P_eig"]))],
        caption="Poles and eigenvalues")
    target = r["g_d"]
    body = (poles
            + html.paragraph(f"Target G_d (12): numerator {target['num']}, denominator "
                             f"{target['den']}.")
            + "<h3>Abar (18)</h3>" + html.matrix(r["Abar"], "Abar, the error dynamics (18)")
            + "<h3>Cbar</h3>" + html.matrix(r["Cbar"], "Cbar, the measured error (19)")
            + "<h3>K, the observer gain (20)</h3>" + html.matrix(r["K"], "K (20)")
            + "<h3>P: Abar<sup>T</sup> P + P Abar = -Q (27)</h3>"
            + html.matrix(r["P"], "P, the Lyapunov solution of (27)")
            + "<h3>Q</h3>" + html.matrix(r["Q"], "Q of (27)"))
    return Section("linear", "Linear design", body, (f"nacgen generate {ev.design_file}",))
