"""``nacgen report``: the HTML file opened in a real browser (headless Chromium, driven by
Playwright), its numbers against the result files it reports, its sections for a design
that has no Monte Carlo, MISRA or target results, and its refusals.

The R-50 report is of a fresh generation (tests/README.md) with the committed validation
and MISRA records copied beside it, and the committed Monte Carlo campaign
(docs/montecarlo/r50_pitch); the starter is ``nacgen new`` then ``nacgen generate``.
"""

from __future__ import annotations

import fnmatch
import hashlib
import io
import json
import math
import shutil

import numpy as np
import pytest

from nacgen.report import equations
from nacgen.report.validation import TABLE_COLUMNS
from tests.helpers import ROOT, FreshProject, assert_one_line_error, run_cli

CAMPAIGN = ROOT / "docs" / "montecarlo" / "r50_pitch"
#: Every section of a report, by anchor.
SECTIONS = ("identity", "plant", "linear", "equations", "validation", "margins", "montecarlo",
            "target", "misra", "limitations")


def _chromium() -> str:
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        pytest.skip("chromium not installed (CI installs it: apt-get install -y chromium)")
    return path


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    executable = _chromium()
    with sync_playwright() as p:
        launched = p.chromium.launch(executable_path=executable, args=["--no-sandbox"])
        yield launched
        launched.close()


class Opened:
    """A report loaded in a browser page: what went wrong while loading, and the page."""

    def __init__(self, browser, path, javascript: bool = True):
        self.page = browser.new_page(java_script_enabled=javascript,
                                     viewport={"width": 1280, "height": 900})
        self.errors: list[str] = []
        self.failed: list[str] = []
        self.requests: list[str] = []
        self.page.on("console", lambda m: self.errors.append(m.text)
                     if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.on("requestfailed", lambda r: self.failed.append(r.url[:100]))
        self.page.on("request", lambda r: self.requests.append(r.url))
        self.url = path.as_uri()
        self.page.goto(self.url, wait_until="load")

    def images(self) -> list[dict]:
        """Every <img>: decoded (complete, naturalWidth), its alt text."""
        return self.page.eval_on_selector_all(
            "img", "els => els.map(e => ({complete: e.complete, width: e.naturalWidth, "
                   "height: e.naturalHeight, alt: e.alt}))")

    def table(self, selector: str) -> list[dict]:
        """The rows of the table at ``selector`` as {header: cell text}."""
        return self.page.eval_on_selector(selector, """t => {
            const heads = [...t.querySelectorAll('thead th')].map(h => h.textContent);
            return [...t.querySelectorAll('tbody tr')].map(r => Object.fromEntries(
                [...r.querySelectorAll('th, td')].map((c, i) => [heads[i], c.textContent])));
        }""")


def _problems(opened: Opened) -> list[str]:
    """Console errors, failed or external requests, undecoded images, an empty screenshot."""
    out = [f"console: {e}" for e in opened.errors] + [f"failed: {u}" for u in opened.failed]
    out += [f"fetched: {u[:80]}" for u in opened.requests
            if u != opened.url and not u.startswith("data:")]
    images = opened.images()
    out += [f"image not decoded: {i['alt']!r}" for i in images
            if not (i["complete"] and i["width"] > 0 and i["height"] > 0)]
    out += [f"image without alt text #{n}" for n, i in enumerate(images) if not i["alt"]]
    headless = opened.page.eval_on_selector_all(
        "table", "ts => ts.filter(t => !t.querySelector('thead th')).length")
    out += [f"{headless} table(s) without a header row"] if headless else []
    from matplotlib.image import imread

    shot = imread(io.BytesIO(opened.page.screenshot(full_page=False)), format="png")
    if np.ptp(shot[..., :3]) == 0:
        out.append("empty screenshot: one colour")
    return out


def _differs(shown: str, value) -> bool:
    """Whether a cell's text is not the result file's value (numbers to the 4 significant
    digits shown)."""
    if value is None:
        return shown != "-"
    if isinstance(value, (bool, str)):
        return shown != str(value)
    if isinstance(value, list):
        return shown != "; ".join(value)
    if isinstance(value, int):
        return int(shown) != value
    return not math.isclose(float(shown), value, rel_tol=5e-4, abs_tol=0.0)


def validation_differences(opened: Opened, rows: list[dict]) -> list[str]:
    """Every cell of the report's validation table that is not summary.json's value."""
    shown = opened.table("#validation table")
    out = [] if len(shown) == len(rows) else [f"{len(shown)} rows, summary.json {len(rows)}"]
    for i, (cells, row) in enumerate(zip(shown, rows, strict=False)):
        for head, text in cells.items():
            column = head.split(" (")[0]
            if _differs(text, row.get(column)):
                out.append(f"row {i} {column}: report {text!r}, summary.json {row.get(column)!r}")
    return out


@pytest.fixture(scope="module")
def r50(tmp_path_factory):
    """``nacgen report design/r50_pitch.toml --montecarlo docs/montecarlo/r50_pitch`` in a
    fresh project with the committed validation and MISRA records."""
    root = tmp_path_factory.mktemp("report-r50")
    project = FreshProject(root)
    project.generated("r50_pitch")
    for part in ("validation/r50_pitch", "misra"):
        shutil.copytree(ROOT / "docs" / part, root / "docs" / part)
    out = root / "r50.html"
    result = run_cli("report", root / "design" / "r50_pitch.toml", "--montecarlo", CAMPAIGN,
                     "--out", out)
    assert result.returncode == 0, result.stderr
    return root, out


@pytest.fixture(scope="module")
def starter(tmp_path_factory):
    """The report of ``nacgen new mine`` (generated, nothing else)."""
    root = tmp_path_factory.mktemp("report-starter")
    assert run_cli("new", "mine", "--dir", root / "design").returncode == 0
    assert run_cli("generate", root / "design" / "mine.toml").returncode == 0
    out = root / "mine.html"
    result = run_cli("report", root / "design" / "mine.toml", "--out", out)
    assert result.returncode == 0, result.stderr
    return root, out


@pytest.fixture(scope="module")
def r50_page(browser, r50):
    """The R-50 report open in a page (JavaScript on, for the checks' own queries)."""
    return Opened(browser, r50[1])


def test_r50_report_loads_in_a_browser_with_every_section(r50_page, r50):
    opened = r50_page
    assert _problems(opened) == []
    images = opened.images()
    # summary.png and one figure per scenario, two margin figures, the campaign's two
    rows = json.loads((r50[0] / "docs/validation/r50_pitch/summary.json").read_text())
    assert len(images) == 1 + len({r["scenario"] for r in rows}) + 2 + 2
    for key in SECTIONS:
        assert opened.page.locator(f"section#{key} h2").count() == 1, key
    applies = opened.page.eval_on_selector_all(
        "section[data-applies=no]", "els => els.map(e => e.id)")
    assert applies == ["target"]


def test_r50_report_reads_the_same_without_javascript(browser, r50):
    opened = Opened(browser, r50[1], javascript=False)
    assert _problems(opened) == []
    assert opened.page.locator("section#validation tbody tr").count() > 0


def test_r50_validation_table_is_summary_json(browser, r50_page, r50):
    root, out = r50
    rows = json.loads((root / "docs/validation/r50_pitch/summary.json").read_text())
    opened = r50_page
    heads = opened.page.locator("#validation table").first.locator("thead th") \
        .all_text_contents()
    assert [h.split(" (")[0] for h in heads] == list(TABLE_COLUMNS)
    assert validation_differences(opened, rows) == []
    # a retyped number is caught (in a page of its own: the shared one stays as loaded)
    opened = Opened(browser, out)
    opened.page.eval_on_selector("#validation tbody tr td.num", "c => c.textContent = '9.99'")
    assert validation_differences(opened, rows)


def test_r50_montecarlo_table_is_the_campaign_summary(r50_page, r50):
    summary = json.loads((CAMPAIGN / "summary.json").read_text())
    opened = r50_page
    shown = opened.table("#montecarlo table >> nth=1")
    assert [r["metric"] for r in shown] == list(summary["metrics"])
    wrong = [f"{r['metric']} {k}" for r in shown for k, text in r.items() if k != "metric"
             and _differs(text, summary["metrics"][r["metric"]][k])]
    assert wrong == []
    head = {r["item"]: r["value"] for r in opened.table("#montecarlo table >> nth=0")}
    assert int(head["runs"]) == summary["runs"] and int(head["healthy"]) == summary["healthy"]


def test_r50_identity_lists_every_generated_file_by_digest(r50_page, r50):
    root, out = r50
    opened = r50_page
    listed = {r["file"]: r["SHA-256"] for r in opened.table("#identity table >> nth=0")}
    folder = root / "generated" / "r50_pitch"
    for path in folder.iterdir():
        if path.is_file() and not path.name.startswith(".nacgen-tmp"):
            assert listed[f"generated/r50_pitch/{path.name}"] == \
                hashlib.sha256(path.read_bytes()).hexdigest()
    assert listed["design/r50_pitch.toml"] == hashlib.sha256(
        (root / "design/r50_pitch.toml").read_bytes()).hexdigest()
    tools = {r["tool"] for r in opened.table("#identity table >> nth=1")}
    assert {"nacgen", "casadi", "python-control"} <= tools


def test_r50_equation_map_is_the_equations_page(r50_page, r50):
    opened = r50_page
    shown = opened.table("#equations table")
    page = equations.read_table()
    assert [r["eq."] for r in shown] == [row.equations for row in page] and page
    symbols = {r["eq."]: r["C symbols"] for r in shown}
    assert "R50_PITCH_DIAG_V_AD" in symbols["(21), (26)"]
    assert "R50_PITCH_STATE_X_RM_OFFSET" in symbols["(30)"]


def test_r50_known_limitations_name_every_unhealthy_run(r50_page, r50):
    root, out = r50
    rows = json.loads((root / "docs/validation/r50_pitch/summary.json").read_text())
    opened = r50_page
    shown = opened.table("#limitations table")
    stated = {(r["scenario"], r["network"]) for r in shown}
    unhealthy = {(r["scenario"], "on" if r["nn"] else "off") for r in rows if not r["healthy"]}
    assert unhealthy <= stated
    for row in shown:  # a known_unhealthy pattern stated names the scenario
        _, _, patterns = row["expectation"].partition("known_unhealthy: ")
        assert all(fnmatch.fnmatchcase(row["scenario"], p)
                   for p in patterns.rstrip(")").split(", ") if p), row


def test_starter_report_states_what_does_not_apply(browser, starter):
    root, out = starter
    opened = Opened(browser, out)
    assert _problems(opened) == []
    na = opened.page.eval_on_selector_all("section[data-applies=no]",
                                          "els => els.map(e => [e.id, e.textContent])")
    assert [key for key, _ in na] == ["montecarlo", "target", "misra"]
    assert all("No " in text for _, text in na)
    # no committed validation: the campaign ran for the report, every scenario NN on and off
    assert "ran for this report" in opened.page.inner_text("section#validation")
    assert opened.page.locator("section#validation table >> nth=0").locator(
        "tbody tr").count() % 2 == 0


def test_report_refuses_bad_input_and_writes_nothing(tmp_path, r50):
    root, _ = r50
    design = root / "design" / "r50_pitch.toml"
    out = tmp_path / "r.html"
    assert_one_line_error(run_cli("report", design, "--montecarlo", tmp_path / "none",
                                  "--out", out), "no such folder")
    assert_one_line_error(run_cli("report", design, "--target", tmp_path, "--out", out),
                          "no report.json")
    assert_one_line_error(run_cli("report", design, "--runs", 4, "--montecarlo", CAMPAIGN,
                                  "--out", out), "exclude each other")
    assert not out.exists()
    foreign = tmp_path / "mine.html"
    foreign.write_text("my notes")
    assert_one_line_error(run_cli("report", design, "--out", foreign), "nacgen did not write")
    assert foreign.read_text() == "my notes"
    assert list(tmp_path.iterdir()) == [foreign]


def test_runs_n_runs_a_small_campaign_for_the_report(starter):
    from nacgen import pipeline
    from nacgen.report.evidence import run_campaign

    root, _ = starter
    design = pipeline.prepare(root / "design" / "mine.toml", cache=True)
    campaign = run_campaign(design, pipeline.generated_dir(design), 4)
    assert campaign.summary["runs"] == 4 and campaign.source is None
    assert campaign.figures
    assert all(png.startswith(b"\x89PNG") for png in campaign.figures.values())
    assert 0 <= campaign.summary["healthy"] <= 4 and campaign.manifest["seed"] == 0


def test_r50_linear_design_is_the_design_record(r50_page, r50):
    record = json.loads((r50[0] / "generated/r50_pitch/design_record.json").read_text())
    tables = {name: r50_page.table(f"#linear table >> nth={i}")
              for i, name in enumerate(("poles", "Abar", "Cbar", "K", "P", "Q"))}
    for name in ("Abar", "Cbar", "K", "P", "Q"):
        shown = [[cells[str(j + 1)] for j in range(len(cells) - 1)] for cells in tables[name]]
        assert len(shown) == len(record[name])
        wrong = [(name, i, j) for i, row in enumerate(record[name]) for j, v in enumerate(row)
                 if _differs(shown[i][j], float(v))]
        assert wrong == []
