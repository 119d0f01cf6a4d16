"""The HTML book, opened in a real browser (headless Chromium through Playwright).

Builds the book (``docs/book.py``, as ``python3 tasks.py book`` does), serves
it on a free port of 127.0.0.1 and checks, page by page: every page loads;
every image has a non-zero natural width; every internal link resolves (the
file exists, and so does the ``#anchor`` on it); nothing is fetched from
anywhere but the local server; the landing page's ledger has one row per
row of ``figures/claims.csv``; each figure named in the figure map appears
on its page. It saves a screenshot of the landing page in ``build/``
(``WCME_UPDATE_SCREENSHOT=1`` also copies it to ``docs/book-landing.png``,
the one README shows).

Chromium is Debian's ``chromium`` package (``/usr/bin/chromium``); when it is
missing and the tests run as root, it is installed with apt-get (as
``.ci/run`` does before the tests); otherwise the tests skip, saying why.
"""

from __future__ import annotations

import csv
import functools
import http.server
import importlib.util
import os
import re
import shutil
import subprocess
import threading
from pathlib import Path
from urllib.parse import unquote, urldefrag, urlparse

import pytest

# Sphinx extensions announce API changes of future Sphinx versions while building; not ours to fix.
pytestmark = pytest.mark.filterwarnings("ignore:.*deprecated:Warning")

ROOT = Path(__file__).resolve().parents[1]
SCREENSHOT = ROOT / "build" / "book-landing.png"
README_SCREENSHOT = ROOT / "docs" / "book-landing.png"
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


def _chromium() -> str:
    """Path of Debian's Chromium, installing it when missing and allowed; skips otherwise."""
    found = shutil.which("chromium") or ("/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None)
    if found:
        return found
    if not hasattr(os, "geteuid") or os.geteuid() != 0 or not shutil.which("apt-get"):
        pytest.skip(
            "Chromium is not installed and cannot be installed here (needs root and apt-get); "
            "install Debian's chromium package to run the browser tests"
        )
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    for command in (["apt-get", "update", "-qq"], ["apt-get", "install", "-y", "-qq", "chromium"]):
        done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=900)
        if done.returncode != 0:
            pytest.skip(
                f"Chromium is not installed and `{' '.join(command)}` failed "
                f"({done.stderr.strip().splitlines()[-1:] or 'no message'}); install chromium"
            )
    found = shutil.which("chromium")
    if not found:
        pytest.skip("apt-get installed chromium but no chromium command appeared; install it by hand")
    return found


def _load_book_module():
    spec = importlib.util.spec_from_file_location("wcme_book", ROOT / "docs" / "book.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format, *args):  # noqa: A002 - the base class's name
        pass


@pytest.fixture(scope="module")
def site():
    """The freshly built book's folder."""
    pytest.importorskip("sphinx")
    pytest.importorskip("myst_nb")
    if not (ROOT / "figures" / "claims.csv").exists():
        pytest.skip("figures/claims.csv has not been written yet (run python3 tasks.py figures)")
    index = _load_book_module().build()
    return index.parent


@pytest.fixture(scope="module")
def server(site):
    """Base URL of the book served over HTTP on a free port of 127.0.0.1."""
    handler = functools.partial(_QuietHandler, directory=str(site))
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}/"
    httpd.shutdown()
    httpd.server_close()


@pytest.fixture(scope="module")
def browser():
    sync_api = pytest.importorskip("playwright.sync_api")
    executable = _chromium()
    with sync_api.sync_playwright() as playwright:
        launched = playwright.chromium.launch(executable_path=executable, args=CHROMIUM_ARGS)
        yield launched
        launched.close()


@pytest.fixture(scope="module")
def visited(site, server, browser):
    """Every HTML page of the site, visited once: ``{relative path: facts gathered in the browser}``."""
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    page = context.new_page()
    foreign = []
    page.on(
        "request",
        lambda request: (
            foreign.append(request.url)
            if not request.url.startswith(server) and not request.url.startswith("data:")
            else None
        ),
    )
    facts = {}
    for path in sorted(site.rglob("*.html")):
        relative = path.relative_to(site).as_posix()
        response = page.goto(server + relative, wait_until="load")
        page.wait_for_function("Array.from(document.images).every(i => i.complete)")
        facts[relative] = {
            "status": response.status if response else None,
            "title": page.title(),
            "images": page.evaluate(
                "Array.from(document.images).map(i => [i.currentSrc || i.src, i.naturalWidth])"
            ),
            "links": page.evaluate("Array.from(document.querySelectorAll('a[href]')).map(a => a.href)"),
            "ids": set(
                page.evaluate(
                    "Array.from(document.querySelectorAll('[id], a[name]'))"
                    ".map(e => e.id || e.getAttribute('name'))"
                )
            ),
        }
        if relative == "index.html":
            facts[relative]["ledger_rows"] = page.locator("table.ledger tbody tr").count()
            facts[relative]["figure_map"] = page.evaluate(
                "Array.from(document.querySelectorAll('table.figure-map tbody tr')).map(row => ["
                "row.querySelector('a.page-link').href,"
                "Array.from(row.querySelectorAll('a.figure-file')).map(a => a.textContent)])"
            )
            SCREENSHOT.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(
                path=str(SCREENSHOT), full_page=True, clip={"x": 0, "y": 0, "width": 1280, "height": 1500}
            )
            if os.environ.get("WCME_UPDATE_SCREENSHOT"):
                shutil.copyfile(SCREENSHOT, README_SCREENSHOT)
    context.close()
    return {"pages": facts, "foreign": foreign, "page": None}


def test_every_page_loads(visited):
    pages = visited["pages"]
    assert "index.html" in pages and len(pages) >= 4, f"the book has too few pages: {sorted(pages)}"
    failed = {path: facts["status"] for path, facts in pages.items() if facts["status"] != 200}
    assert not failed, f"pages that did not load: {failed}"
    assert all(facts["title"] for facts in pages.values()), "a page has no title"


def test_every_image_has_a_natural_width(visited):
    broken = [
        (path, src)
        for path, facts in visited["pages"].items()
        for src, width in facts["images"]
        if not width > 0
    ]
    assert not broken, f"images that did not load: {broken[:10]}"
    assert sum(len(facts["images"]) for facts in visited["pages"].values()) >= 10, (
        "the book shows almost no images"
    )


def test_every_internal_link_resolves(visited, site, server):
    pages, bad = visited["pages"], []
    for path, facts in pages.items():
        for link in facts["links"]:
            if not link.startswith(server):
                continue
            target, fragment = urldefrag(link)
            relative = unquote(urlparse(target).path).lstrip("/") or "index.html"
            if relative.endswith("/"):
                relative += "index.html"
            if not (site / relative).is_file():
                bad.append(f"{path} -> {relative} (no such file)")
            elif fragment and relative in pages and unquote(fragment) not in pages[relative]["ids"]:
                bad.append(f"{path} -> {relative}#{fragment} (no such anchor)")
    assert not bad, f"{len(bad)} broken internal links: {bad[:10]}"


def test_nothing_is_fetched_from_outside(visited):
    assert not visited["foreign"], f"pages fetched remote assets: {sorted(set(visited['foreign']))[:10]}"


def test_no_page_links_a_remote_asset(site):
    import re

    remote = re.compile(r"<(?:script|link|img)\b[^>]*\b(?:src|href)=[\"'](?:https?:)?//", re.IGNORECASE)
    bad = [
        path.relative_to(site).as_posix() for path in site.rglob("*.html") if remote.search(path.read_text())
    ]
    assert not bad, f"pages referring to remote scripts, styles or images: {bad}"


def test_landing_ledger_has_one_row_per_claim(visited):
    with (ROOT / "figures" / "claims.csv").open(encoding="utf-8", newline="") as handle:
        claims = list(csv.DictReader(handle))
    assert visited["pages"]["index.html"]["ledger_rows"] == len(claims) > 0


def test_each_mapped_figure_appears_on_its_page(visited, server, browser):
    rows = visited["pages"]["index.html"]["figure_map"]
    assert rows, "the landing page has no figure map"
    page = browser.new_page()
    missing = []
    for page_url, files in rows:
        assert page_url.startswith(server), f"the figure map links outside the book: {page_url}"
        page.goto(page_url, wait_until="load")
        page.wait_for_function("Array.from(document.images).every(i => i.complete)")
        for name in (f for f in files if f.endswith(".png")):
            # The notebook cell that saved the figure shows it: its output names the file and holds the image.
            shown = page.evaluate(
                "text => Array.from(document.querySelectorAll('div.cell')).some(cell =>"
                " cell.textContent.includes(text) &&"
                " Array.from(cell.querySelectorAll('img')).some(i => i.naturalWidth > 0))",
                f"saved figures/{name}",
            )
            if not shown:
                missing.append(f"{name} on {page_url[len(server) :]}")
    page.close()
    assert not missing, f"figures of the map not shown on their pages: {missing}"
    assert SCREENSHOT.stat().st_size > 10_000, "the landing page's screenshot is empty"


_SHOWN_IMAGE = """slider => {
    let node = slider;
    while (node && !node.querySelector('img')) node = node.parentElement;
    return node ? node.querySelector('img').src : null;
}"""


def test_sliders_and_play_buttons_change_the_frame(site, server, browser):
    """Every slider of the book (animations and pickers over precomputed runs) changes the picture shown.

    For each ``input[type=range]``: note the picture of the output it belongs to
    (the nearest enclosing element holding an image), move the slider to its
    other end as a reader would (value set, ``input`` event dispatched), and
    check that the picture is another one. Each animation's Play button must
    also move it on from its first frame.
    """
    playable = [p for p in sorted(site.rglob("*.html")) if 'type="range"' in p.read_text(encoding="utf-8")]
    assert any(p.stem == "wcme_step_by_step" for p in playable), "the step-by-step page has no slider"
    page = browser.new_page()
    frozen, sliders_seen, plays_seen = [], 0, 0
    for path in playable:
        relative = path.relative_to(site).as_posix()
        page.goto(server + relative, wait_until="load")
        sliders = page.locator("input[type=range]")
        for number in range(sliders.count()):
            slider = sliders.nth(number)
            slider.scroll_into_view_if_needed()
            before = slider.evaluate(_SHOWN_IMAGE)
            end = "min" if slider.evaluate("s => s.value === s.max") else "max"
            slider.evaluate(
                f"s => {{ s.value = s.{end}; s.dispatchEvent(new Event('input', {{bubbles: true}})); }}"
            )
            after = slider.evaluate(_SHOWN_IMAGE)
            sliders_seen += 1
            if not before or before == after:
                frozen.append(f"{relative}: slider {number} did not change the picture")
        for number in range(page.locator("button[title='Play']").count()):
            play = page.locator("button[title='Play']").nth(number)
            slider = play.locator("xpath=ancestor::div[.//input[@type='range']][1]//input[@type='range']")
            page.locator("button[title='First frame']").nth(number).click()
            first = slider.evaluate(_SHOWN_IMAGE)
            play.click()
            page.wait_for_timeout(2500)
            page.locator("button[title='Pause']").nth(number).click()
            plays_seen += 1
            if slider.evaluate(_SHOWN_IMAGE) == first:
                frozen.append(f"{relative}: Play of animation {number} did not move it on")
    page.close()
    assert sliders_seen >= 3 and plays_seen >= 1, (sliders_seen, plays_seen)
    assert not frozen, frozen


def test_landing_page_starts_with_the_result(visited, site):
    text = (site / "index.html").read_text(encoding="utf-8")
    order = [text.find(marker) for marker in ('class="result"', 'class="figure-grid"', 'class="figure-map"')]
    assert -1 not in order and order == sorted(order), (
        "the result and the figure grid come before the file lists"
    )
    tiles = re.findall(r'<a class="figure-tile" href="([^"]+)"><img src="([^"]+)"', text)
    pages = {
        stem
        for stem in (p.stem for p in (ROOT / "notebooks").glob("*.ipynb"))
        if stem.startswith(("fig", "table"))
    }
    linked = {Path(href).stem for href, _ in tiles}
    assert pages <= linked, f"reproduced figures without a thumbnail: {sorted(pages - linked)}"
    assert "wcme_step_by_step" in linked
