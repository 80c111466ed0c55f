"""report.html in a real browser: headless Chromium through Selenium (issue 25, part 3).

Skipped, with the reason, where Selenium, Chromium or its driver is absent (Debian: ``apt-get
install chromium chromium-driver``; ``pip install selenium``).  Set ``ISOSTAT_REPORT_SCREENSHOT``
to a file path to keep the 1280-px screenshot for a person to look at.
"""

import os
import shutil
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest

from isostat.figures.runner import run_reproduce

#: Width of the screenshot (a laptop's browser window).
SCREENSHOT_WIDTH = 1280
#: Tallest screenshot taken (px): a full small report fits.
SCREENSHOT_MAX_HEIGHT = 16000


def _browser():
    webdriver = pytest.importorskip("selenium.webdriver",
                                    reason="Selenium is not installed (pip install selenium)")
    chrome = next((p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome"))
                   if p), None)
    driver = shutil.which("chromedriver")
    if chrome is None or driver is None:
        pytest.skip("headless Chromium and chromedriver are not installed "
                    "(Debian: apt-get install chromium chromium-driver)")
    opts = webdriver.ChromeOptions()
    opts.binary_location = chrome
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                f"--window-size={SCREENSHOT_WIDTH},900", "--allow-file-access-from-files"):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    service = webdriver.ChromeService(executable_path=driver)
    return webdriver.Chrome(options=opts, service=service)


@pytest.mark.slow
def test_report_html_loads_in_headless_chromium(tmp_path):
    browser = _browser()
    try:
        run_reproduce(tmp_path, figures=[3, 4], preset="test", workers=1)
        page = tmp_path / "report.html"
        browser.get(page.resolve().as_uri())
        browser.execute_script("return document.readyState")

        # every image loads (decoded, nonzero size)
        images = browser.execute_script(
            "return Array.from(document.images).map(i => [i.getAttribute('src'), i.complete, "
            "i.naturalWidth]);")
        assert images, "the report shows its figures"
        broken = [src for src, done, width in images if not (done and width > 0)]
        assert not broken, f"images that did not load: {broken}"

        # every internal link resolves: anchors to an element, relative links to a file
        links = browser.execute_script(
            "return Array.from(document.querySelectorAll('a[href]')).map(a => "
            "a.getAttribute('href'));")
        ids = set(browser.execute_script(
            "return Array.from(document.querySelectorAll('[id]')).map(e => e.id);"))
        dangling = []
        for href in links:
            url = urlparse(href)
            if url.scheme in ("http", "https", "mailto"):
                continue                   # external: not this test's business
            if href.startswith("#"):
                if unquote(href[1:]) not in ids:
                    dangling.append(href)
            elif not (page.parent / unquote(url.path)).is_file():
                dangling.append(href)
        assert links and not dangling, f"links that resolve to nothing: {dangling}"

        # no console errors (JavaScript, failed loads)
        errors = [e for e in browser.get_log("browser") if e.get("level") == "SEVERE"]
        assert not errors, f"console errors: {errors}"

        # a full-page screenshot at 1280 px width
        height = int(browser.execute_script(
            "return Math.max(document.body.scrollHeight, document.documentElement.scrollHeight);"))
        browser.set_window_size(SCREENSHOT_WIDTH, min(max(height, 600), SCREENSHOT_MAX_HEIGHT))
        shot = tmp_path / "report-1280.png"
        assert browser.save_screenshot(str(shot)) and shot.stat().st_size > 0
        width = browser.execute_script("return document.documentElement.clientWidth;")
        scroll = browser.execute_script("return document.documentElement.scrollWidth;")
        assert scroll <= width, f"the page scrolls sideways at {SCREENSHOT_WIDTH} px ({scroll} px)"
        keep = os.environ.get("ISOSTAT_REPORT_SCREENSHOT")
        if keep:
            Path(keep).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(shot, keep)
    finally:
        browser.quit()
