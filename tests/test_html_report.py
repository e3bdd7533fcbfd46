"""report --html: one self-contained page, checked as a file and in a real (headless) Chromium.

The browser tests drive the system's Chromium (Debian's ``chromium``) with
Playwright; they are skipped, with the reason, only where no Chromium or no
Playwright is installed (CI installs both).  The page of ``specs/pih.yaml``
with simulated ``--data`` is the slow one (a simulation and 30 plots).
"""

from __future__ import annotations

import csv
import os
import re
import shutil
import time
from collections.abc import Iterator
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import pytest

from collabassess.analysis.study import assess_study
from collabassess.engine.check import load_spec
from collabassess.exception import ExportError
from collabassess.report.page import study_html, write_html_report
from collabassess.report.svg import diagram_figures, inline_svg
from tests.conftest import SPECS, run_cli

BROWSER = next(
    (p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None
)
try:
    import playwright.sync_api as playwright_api
except ImportError:  # pragma: no cover - CI installs the test extra
    playwright_api = None  # type: ignore[assignment]

NO_BROWSER = (
    "no Chromium on PATH (apt-get install chromium) or no playwright (pip install '.[test]'): "
    "the browser checks of the HTML report cannot run"
)
# Skipped on a developer's machine without a browser; in CI (CI=true) they must run.
needs_browser = pytest.mark.skipif(
    (BROWSER is None or playwright_api is None) and not os.environ.get("CI"), reason=NO_BROWSER
)

VOID = {"meta", "link", "br", "hr", "img", "input", "wbr", "source", "col", "area", "base"}


class _Structure(HTMLParser):
    """Tags must nest properly; records ids, links, tables and the order of elements."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.open: list[str] = []
        self.problems: list[str] = []
        self.ids: list[str] = []
        self.links: list[tuple[str, str, str]] = []
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.doctype = ""

    def handle_decl(self, decl: str) -> None:
        self.doctype = decl

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self._record(tag, attrs)
        if tag not in VOID:
            self.open.append(tag)

    def handle_startendtag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self._record(tag, attrs)

    def _record(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append((tag, dict(attrs)))
        for name, value in attrs:
            if name == "id" and value is not None:
                self.ids.append(value)
            if name in {"src", "href", "xlink:href", "action", "data"} and value is not None:
                self.links.append((tag, name, value))

    def handle_endtag(self, tag: str) -> None:
        if tag in VOID:
            return
        if not self.open or self.open[-1] != tag:
            self.problems.append(f"</{tag}> closes <{self.open[-1] if self.open else None}>")
            return
        self.open.pop()


def _parsed(text: str) -> _Structure:
    parser = _Structure()
    parser.feed(text)
    parser.close()
    return parser


def _report(tmp: Path, spec: str, *extra: str) -> Path:
    out = tmp / "report"
    done = run_cli("report", str(SPECS / spec), "--out", str(out), "--html", "-q", *extra)
    assert done.returncode == 0, done.stderr
    return out / "report.html"


@pytest.fixture(scope="module")
def nominal_page(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The page of a small spec with economics and no data (one plot, two diagrams)."""
    return _report(tmp_path_factory.mktemp("nominal"), "rrc-external.yaml")


@pytest.fixture(scope="module")
def pih_page(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The page of specs/pih.yaml with simulated data (a short study), a t-test and a what-if."""
    tmp = tmp_path_factory.mktemp("pih")
    simulated = run_cli(
        "simulate", "pih", "--replicates", "8", "--seed", "7", "--no-plots", "-q",
        "--out", str(tmp / "sim"),
    )  # fmt: skip
    assert simulated.returncode == 0, simulated.stderr
    runs = str(tmp / "sim" / "runs.csv")
    return _report(
        tmp, "pih.yaml", "--data", runs, "--ttest", "SP3:#12:#16", "--whatif", "#8:SP3:1"
    )


@pytest.fixture(params=["nominal", pytest.param("pih", marks=pytest.mark.slow)])
def page_file(request: pytest.FixtureRequest) -> Path:
    return Path(request.getfixturevalue(f"{request.param}_page"))


def test_the_page_is_self_contained(page_file: Path) -> None:
    text = page_file.read_text(encoding="utf-8")
    found = _parsed(text)
    outside = [link for link in found.links if not link[2].startswith(("#", "data:"))]
    assert not outside, f"the page refers to files or the network: {outside[:5]}"
    assert "<script" not in text and "@import" not in text
    assert not re.search(r"url\((?!#)", text), "a CSS url() that is not a fragment"
    policy = [a for t, a in found.tags if t == "meta" and a.get("http-equiv")]
    assert policy and "default-src 'none'" in str(policy[0].get("content"))


def test_the_page_is_well_formed(page_file: Path) -> None:
    text = page_file.read_text(encoding="utf-8")
    found = _parsed(text)
    assert found.doctype.lower() == "doctype html"
    assert not found.problems, found.problems[:5]
    assert not found.open, f"never closed: {found.open}"
    duplicates = {i for i in found.ids if found.ids.count(i) > 1}
    assert not duplicates, f"ids used twice: {sorted(duplicates)[:5]}"
    assert [t for t, _ in found.tags].count("h1") == 1
    assert ("html", {"lang": "en"}) in found.tags[:1]


def test_the_summary_comes_first_and_every_table_has_headers(page_file: Path) -> None:
    text = page_file.read_text(encoding="utf-8")
    main = text.index("<main>")
    assert text.index("<section", main) == text.index('<section id="summary"')
    assert "<h1>" in text[main : text.index("</section>", main)]
    for table in re.findall(r"<table>.*?</table>", text, re.DOTALL):
        head = re.search(r"<thead><tr>(.*?)</tr></thead>", table, re.DOTALL)
        assert head is not None, table[:200]
        columns = head[1].count("<th")
        assert columns > 0
        assert all(row.count("<td") == columns for row in re.findall(r"<td.*?</tr>", table))


def test_each_loss_row_shares_add_up_to_the_whole(nominal_page: Path) -> None:
    text = nominal_page.read_text(encoding="utf-8")
    section = text[text.index('<section id="losses"') :]
    table = section[: section.index("</table>")]
    rows = re.findall(r"<tr><td>.*?</tr>", table)
    assert rows
    for row in rows:
        cells = re.findall(r"<td[^>]*>([^<]*)</td>", row)
        shares = [float(c.rstrip(" %")) for c in cells[1:5]]
        assert sum(shares) == pytest.approx(100, abs=0.01 * len(shares))


def _summary(text: str) -> str:
    start = text.index('<section id="summary"')
    return text[start : text.index("</section>", start)]


def test_the_summary_leads_with_the_best_apr_of_evaluation_csv(nominal_page: Path) -> None:
    with (nominal_page.parent / "evaluation.csv").open() as handle:
        best = max(csv.DictReader(handle), key=lambda row: float(row["apr"]))
    summary = _summary(nominal_page.read_text(encoding="utf-8"))
    assert f"{best['task_plan']}: APR {float(best['apr']):.4g} 1/s" in summary
    # rrc-external's lanes have a semantics gap (its validate warns of it): the summary says so.
    assert "how sure" in summary and "exact answer of the thesis model" in summary


@pytest.mark.slow
def test_p_best_of_the_experiments_adds_up_and_leads_the_summary(pih_page: Path) -> None:
    text = pih_page.read_text(encoding="utf-8")
    start = text.index("<h3>Measured experiments</h3>")
    table = text[start : text.index("</table>", start)]
    chances = {
        cells[0]: float(cells[8].rstrip(" %"))
        for cells in (re.findall(r"<td[^>]*>([^<]*)</td>", row) for row in table.split("<tr>"))
        if cells
    }
    assert len(chances) == 24 and sum(chances.values()) == pytest.approx(100, abs=24 * 0.05)
    summary = _summary(text)
    assert "measured information" in summary.split("nominal information")[0]  # measured first
    best = re.search(r"<dt>best</dt><dd>(\S+) \(.*?P\(best\) ([0-9.]+)</dd>", summary)
    assert best is not None and "bootstrap interval" in summary
    assert chances[best[1]] == pytest.approx(100 * float(best[2]), abs=0.1)


def test_without_graphviz_the_page_says_so_instead_of_a_diagram(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    real_which = shutil.which
    monkeypatch.setattr(
        "collabassess.report.svg.shutil.which",
        lambda name, *a, **k: None if name == "dot" else real_which(name, *a, **k),
    )
    study = assess_study(load_spec(SPECS / "rrc-external.yaml"))
    (page,) = write_html_report(study, tmp_path, force=False, plots=False)
    text = page.read_text(encoding="utf-8")
    assert text.count("Graphviz is not installed") == 2  # the plan and its chain
    assert "apt-get install graphviz" in text and "digraph" in text  # the DOT source instead
    assert text.count("<svg") == 1  # only the loss breakdown's chart is left


def test_a_diagram_that_cannot_be_exported_leaves_its_reason(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def refused(*args: object, **kwargs: object) -> str:
        raise ExportError("the concurrent chain has 999 states, too many to draw")

    monkeypatch.setattr("collabassess.report.svg.export_selected", refused)
    figures = diagram_figures(assess_study(load_spec(SPECS / "rrc-external.yaml")))
    (plan,) = figures.values()
    assert [f.svg for f in plan] == [None, None]
    assert all("too many to draw" in f.note and not f.source for f in plan)


def test_levers_get_a_section_when_the_study_has_them(tmp_path: Path) -> None:
    study = assess_study(load_spec(SPECS / "rrc-external.yaml"))
    (found,) = [f for f in study.levers if f.levers]
    top = found.levers[0]
    text = study_html(study)
    section = text[text.index('<section id="levers"') :]
    assert '<a href="#levers">' in text and "<th" in section
    assert f"<td>{top.action}</td><td>{top.parameter}</td>" in section
    assert f"{top.gain:+.3g}" in section
    assert text.index('id="levers"') < text.index('id="appendix"')
    study.levers = []
    assert 'id="levers"' not in study_html(study)


def test_without_html_the_folder_has_no_page(tmp_path: Path) -> None:
    done = run_cli("report", str(SPECS / "rrc-external.yaml"), "-o", str(tmp_path / "r"), "-q")
    assert done.returncode == 0 and (tmp_path / "r" / "report.md").exists()
    assert not list((tmp_path / "r").glob("report.*htm*"))


def test_inline_svg_scopes_ids_and_their_references_only() -> None:
    svg = (
        '<?xml version="1.0"?>\n<!DOCTYPE svg>\n<svg id="g"><!-- c --><metadata>m</metadata>'
        '<clipPath id="c"/><g clip-path="url(#c)"><a href="#other"/></g></svg>'
    )
    assert inline_svg(svg, "s") == (
        '<svg id="s-g"><clipPath id="s-c"/><g clip-path="url(#s-c)"><a href="#other"/></g></svg>'
    )


def test_pdf_without_a_browser_fails_before_the_work(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("COLLABASSESS_BROWSER", "no-such-browser-here")
    out = tmp_path / "report"
    done = run_cli("report", str(SPECS / "rrc-external.yaml"), "--out", str(out), "--pdf")
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "COLLABASSESS_BROWSER='no-such-browser-here'" in done.stderr
    assert not out.exists()


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    assert playwright_api is not None and BROWSER is not None, NO_BROWSER
    with playwright_api.sync_playwright() as driver:
        launched = driver.chromium.launch(executable_path=BROWSER)
        yield launched
        launched.close()


def _open(browser: Any, path: Path) -> tuple[Any, list[str]]:
    page = browser.new_page(viewport={"width": 1200, "height": 900})
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("requestfailed", lambda r: errors.append(f"request {r.url}"))
    page.goto(path.resolve().as_uri(), wait_until="load")
    return page, errors


SIZES = """() => [...document.querySelectorAll('img, svg')]
  .filter(e => !e.parentElement.closest('svg'))
  .map(e => { const r = e.getBoundingClientRect();
    return [e.tagName, r.width, r.height, e.tagName !== 'IMG' || e.naturalWidth > 0]; })"""

FIRST = """() => { const s = document.getElementById('summary');
  const tops = [...document.querySelectorAll('main > *')].map(e => e.getBoundingClientRect().top);
  return [document.querySelector('main').firstElementChild.id,
          s.getBoundingClientRect().top <= Math.min(...tops),
          document.body.innerText.trim().startsWith(s.innerText.trim().slice(0, 40))]; }"""

HEADERS = """() => [...document.querySelectorAll('table')].map(t => [
  t.querySelectorAll('thead th').length,
  Math.max(0, ...[...t.querySelectorAll('tbody tr')].map(r => r.cells.length)),
  [...t.querySelectorAll('thead th')].every(h => h.innerText.trim().length > 0)])"""


@needs_browser
def test_the_page_in_a_real_browser(browser: Any, page_file: Path) -> None:
    started = time.perf_counter()
    page, errors = _open(browser, page_file)
    sizes = page.evaluate(SIZES)
    expected = page_file.read_text(encoding="utf-8").count("<svg")
    assert len(sizes) == expected >= 4  # plots, two diagrams per plan, the loss chart
    assert all(w > 0 and h > 0 and loaded for _, w, h, loaded in sizes), sizes
    assert page.evaluate(FIRST) == ["summary", True, True]
    tables = page.evaluate(HEADERS)
    assert tables and all(th > 0 and th == cells and named for th, cells, named in tables)
    page.emulate_media(media="print")
    assert page.evaluate("getComputedStyle(document.querySelector('nav')).display") == "none"
    pdf = page.pdf(format="A4", print_background=True)
    assert pdf.startswith(b"%PDF") and len(pdf) > 10_000
    assert len(re.findall(rb"/Type\s*/Page\b", pdf)) >= 2
    assert not errors, errors
    page.close()
    print(f"browser checks of {page_file.parent.name}: {time.perf_counter() - started:.1f} s")


@needs_browser
@pytest.mark.slow
def test_report_pdf_prints_the_page(tmp_path: Path) -> None:
    page = _report(tmp_path, "rrc-external.yaml", "--pdf", "--no-plots")
    pdf = page.with_name("report.pdf").read_bytes()
    assert pdf.startswith(b"%PDF") and len(pdf) > 10_000
    assert os.path.getsize(page) > 0


def test_the_variant_with_every_strategy_off_reads_none_as_in_report_md(tmp_path: Path) -> None:
    page = _report(tmp_path, "kitting.yaml", "--no-plots").read_text(encoding="utf-8")
    markdown = (tmp_path / "report" / "report.md").read_text(encoding="utf-8")
    assert "<td>kitting</td><td>none</td>" in page  # the ranking and money tables
    assert "<td>kitting</td><td>CAM2</td>" in page
    assert "<td>kitting</td><td>-</td>" not in page
    assert "| none |" in markdown or "[none]" in markdown
