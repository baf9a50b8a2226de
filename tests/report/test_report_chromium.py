"""The HTML report in headless Chromium: every figure loads, the threshold table is there.

Needs Debian's ``chromium`` and ``chromium-driver`` and the ``selenium`` package (marker
``browser``). Under CI=true the test runs or fails; elsewhere it is skipped when they are missing.
"""

from __future__ import annotations

import shutil
import tempfile

import pytest
from fixtures.capabilities import require

pytestmark = pytest.mark.browser

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRIVER = shutil.which("chromedriver")


def _browser():
    require("browser")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    profile = tempfile.mkdtemp(prefix="artmouth-chromium-")
    for arg in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--no-first-run",
                "--disable-dev-shm-usage", f"--user-data-dir={profile}", "--window-size=1280,1000"):
        opts.add_argument(arg)
    driver = webdriver.Chrome(service=Service(executable_path=DRIVER), options=opts)
    driver.set_page_load_timeout(60)
    return driver, profile


@pytest.fixture(scope="module")
def browser():
    driver, profile = _browser()
    yield driver
    driver.quit()
    shutil.rmtree(profile, ignore_errors=True)


_STATE = """
        const imgs = Array.from(document.images);
        return {
          ready: document.readyState,
          images: imgs.map(i => ({id: i.closest('figure') ? i.closest('figure').id : '',
                                  complete: i.complete, w: i.naturalWidth, h: i.naturalHeight,
                                  src: i.src.slice(0, 21)})),
          tableRows: Array.from(document.querySelectorAll('#thresholds tbody tr')).map(
              r => Array.from(r.cells).map(c => c.textContent)),
          headers: Array.from(document.querySelectorAll('#thresholds thead th')).map(c => c.textContent),
          external: Array.from(document.querySelectorAll('[src],[href]')).map(
              e => e.getAttribute('src') || e.getAttribute('href')).filter(u => !u.startsWith('data:')),
        };
"""


def test_report_in_headless_chromium(browser, report_html):
    browser.get(report_html.resolve().as_uri())
    state = browser.execute_script(_STATE)
    assert state["ready"] == "complete"
    figs = {i["id"] for i in state["images"]}
    assert figs == {"fig-transitions", "fig-spectrograms", "fig-regulation"}
    for img in state["images"]:
        assert img["complete"] and img["w"] > 0 and img["h"] > 0, img
        assert img["src"] == "data:image/png;base64"
    assert state["external"] == []  # self-contained: nothing to fetch
    assert state["headers"][:3] == ["run", "regimes", "θ up"]
    rc = [r for r in state["tableRows"] if "regime change" in r[1]]
    assert [r[0] for r in rc] == ["chamfered", "straight"]
    assert float(rc[0][2].split("±")[0]) == pytest.approx(10.6, abs=0.05)
    assert float(rc[1][6].split("±")[0]) == pytest.approx(0.5, abs=0.07)


def test_a_broken_figure_is_detected(browser, report_html, tmp_path):
    """The same check on a copy whose second figure is corrupt: naturalWidth is 0."""
    text = report_html.read_text()
    i = text.index("data:image/png;base64,", text.index('id="fig-spectrograms"')) + len("data:image/png;base64,")
    broken = tmp_path / "broken.html"
    broken.write_text(text[:i] + "AAAA" + text[i + 40:])
    browser.get(broken.resolve().as_uri())
    state = browser.execute_script(_STATE)
    widths = {img["id"]: img["w"] for img in state["images"]}
    assert widths["fig-spectrograms"] == 0 and widths["fig-transitions"] > 0
