"""Pages in a real browser: Debian's chromium at /usr/bin/chromium, driven by playwright (never
`playwright install`); shared by the questionnaire's and the console's browser tests.

A test module calls `skip_without_chromium()` first (before importing playwright), then uses the
`browser` fixture it imports from here.
"""

from __future__ import annotations

import os
from collections.abc import AsyncIterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest

if TYPE_CHECKING:
    from playwright.async_api import Browser, Page, ViewportSize

CHROMIUM = Path("/usr/bin/chromium")
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
TABLET: ViewportSize = {"width": 1024, "height": 768}
PHONE: ViewportSize = {"width": 360, "height": 640}

# What sticks out of the viewport sideways: the page's scroll width and up to five offending elements.
OVERFLOW_JS = """() => {
  const width = document.documentElement.clientWidth;
  const over = [...document.querySelectorAll('body *')].filter(e => {
    const r = e.getBoundingClientRect();
    return r.width > 0 && (r.right > width + 0.5 || r.left < -0.5);
  }).map(e => e.tagName + (e.id ? '#' + e.id : '') + '.' + e.className).slice(0, 5);
  return {scroll: document.documentElement.scrollWidth, width, over};
}"""


def skip_without_chromium() -> None:
    if not CHROMIUM.exists() and not os.environ.get("CI"):
        pytest.skip(
            f"{CHROMIUM} not installed (apt-get install -y chromium; .ci/run installs it in CI)",
            allow_module_level=True,
        )


@pytest.fixture
async def browser() -> AsyncIterator[Browser]:
    from playwright.async_api import async_playwright

    async with async_playwright() as pw:
        chromium = await pw.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        try:
            yield chromium
        finally:
            await chromium.close()


async def new_page(browser: Browser, viewport: ViewportSize, requests: list[str]) -> Page:
    """A touch page of `viewport` size that notes every URL it requests into `requests`."""
    context = await browser.new_context(viewport=viewport, has_touch=True)
    page = await context.new_page()
    page.on("request", lambda request: requests.append(request.url))
    return page


async def assert_fits(page: Page, shot: Path) -> None:
    """Nothing sticks out sideways (a screenshot of the whole page is kept at `shot`)."""
    await page.screenshot(path=str(shot), full_page=True)
    fit: dict[str, Any] = await page.evaluate(OVERFLOW_JS)
    assert fit["scroll"] <= fit["width"] and not fit["over"], (shot.name, fit)
