"""The questionnaire in a real browser: Debian's chromium, driven by playwright (never `playwright install`).

`questionnaire serve` runs as the researcher runs it; the browser opens the URL it prints first,
is refused an incomplete form, answers every item by touch (one by keyboard), submits, and the
stored JSON is read back. Pages are screenshotted at tablet and phone size, asserting that nothing
sticks out sideways and that no request leaves the server.
"""

from __future__ import annotations

import asyncio
import json
import sys
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

import pytest

from avantsatie.questionnaire import store
from avantsatie.questionnaire.items import ITEMS
from avantsatie.questionnaire.order import item_order
from tests.chromium import PHONE, TABLET, assert_fits, browser, new_page, skip_without_chromium

from .conftest import full_answers

__all__ = ["browser"]  # the fixture

skip_without_chromium()

from playwright.async_api import Browser, ViewportSize  # noqa: E402

# The smallest option box on the page, in CSS pixels.
SMALLEST_OPTION_JS = """() => {
  const boxes = [...document.querySelectorAll('label.opt span')].map(e => e.getBoundingClientRect());
  return [Math.min(...boxes.map(b => b.width)), Math.min(...boxes.map(b => b.height))];
}"""


CLICK_LABELS_JS = """(pairs) => pairs.forEach(([name, value]) =>
  document.querySelector(`input[name="${name}"][value="${value}"]`).closest('label').click())"""


@pytest.fixture
async def url(session_dir: Path) -> AsyncIterator[str]:
    proc = await asyncio.create_subprocess_exec(
        sys.executable,
        "-m",
        "avantsatie",
        "questionnaire",
        "serve",
        "--session",
        str(session_dir),
        "--port",
        "0",
        "--lang",
        "en",
        stdout=asyncio.subprocess.PIPE,
    )
    try:
        assert proc.stdout is not None
        line = await asyncio.wait_for(proc.stdout.readline(), 20)
        yield line.decode().strip()
    finally:
        proc.terminate()
        await proc.wait()


async def test_answer_everything_in_the_browser(
    url: str, browser: Browser, session_dir: Path, tmp_path: Path
) -> None:
    origin = url.split("/?", 1)[0]
    requests: list[str] = []
    page = await new_page(browser, TABLET, requests)
    response = await page.goto(url)
    assert response is not None and response.status == 200
    await assert_fits(page, tmp_path / "tablet-form.png")
    assert await page.locator("fieldset.q").count() == len(ITEMS)
    shown = await page.locator("fieldset.q").evaluate_all("fs => fs.map(f => f.id.slice(2))")
    assert shown == list(item_order("P07"))

    # Nothing answered: refused, every question listed, nothing stored.
    async with page.expect_navigation():
        await page.get_by_role("button", name="Submit answers").tap()
    assert await page.locator("#problems li").count() == len(ITEMS)
    assert not store.is_submitted(session_dir)

    answers = full_answers()
    keyboard_item = "TP1"
    for item in ITEMS:
        if item.id != keyboard_item:
            await page.locator(f'label.opt:has(input[name="{item.id}"][value="{answers[item.id]}"])').tap()
    # One item by keyboard: focus its first option, the arrow key moves the choice to 2.
    await page.locator(f'input[name="{keyboard_item}"][value="1"]').focus()
    await page.keyboard.press("Space")
    await page.keyboard.press("ArrowRight")
    assert await page.locator(f'input[name="{keyboard_item}"][value="2"]').is_checked()
    answers[keyboard_item] = "2"

    async with page.expect_navigation():
        await page.get_by_role("button", name="Submit answers").tap()
    assert "Your answers have been saved" in await page.content()
    stored = json.loads(store.answers_path(session_dir).read_text(encoding="utf-8"))
    assert {item.id: stored[item.id] for item in ITEMS} == {k: int(v) for k, v in answers.items()}
    assert stored["language"] == "en" and stored["order"] == list(item_order("P07"))
    assert all(r.startswith(origin + "/") for r in requests), [
        r for r in requests if not r.startswith(origin)
    ]

    # Opening the link again, or posting again, is refused.
    again = await page.goto(url)
    assert again is not None and again.status == 409
    assert "already been answered" in await page.content()
    repost = await page.request.post(url, form={k: "1" for k in answers})
    assert repost.status == 409
    assert json.loads(store.answers_path(session_dir).read_text(encoding="utf-8")) == stored


async def test_phone_fits_and_an_incomplete_form_is_refused(
    url: str, browser: Browser, session_dir: Path, tmp_path: Path
) -> None:
    requests: list[str] = []
    page = await new_page(browser, PHONE, requests)
    await page.goto(url)
    await assert_fits(page, tmp_path / "phone-form.png")
    width, height = await page.evaluate(SMALLEST_OPTION_JS)
    assert width >= 24 and height >= 44, (width, height)  # WCAG 2.5.8 target size; a finger's height

    answers = full_answers()
    skipped = {"RI4", "IOS", "RD2"}
    await page.locator(f'label.opt:has(input[name="TP1"][value="{answers["TP1"]}"])').tap()
    # The rest by clicking their labels from the page itself: the test above already taps every item.
    rest = [[i.id, answers[i.id]] for i in ITEMS if i.id not in skipped | {"TP1"}]
    await page.evaluate(CLICK_LABELS_JS, rest)
    async with page.expect_navigation() as navigation:
        await page.get_by_role("button", name="Submit answers").tap()
    assert (await navigation.value).status == 422
    listed = await page.locator("#problems a").evaluate_all("as => as.map(a => a.hash.slice(3))")
    assert sorted(listed) == sorted(skipped)
    assert not store.is_submitted(session_dir)
    assert await page.locator(f'input[name="TP1"][value="{answers["TP1"]}"]').is_checked()  # answers kept
    assert await page.locator("fieldset.missing").count() == len(skipped)
    await assert_fits(page, tmp_path / "phone-refused.png")


# Per IOS picture: does either circle's line (stroke included) pass through either label's box, do
# the labels overlap, and does a label leave the picture? In the picture's own units, with the
# browser's real font metrics (getBBox).
IOS_LABELS_JS = """() => [...document.querySelectorAll('.ios svg')].map(svg => {
  const circles = [...svg.querySelectorAll('circle')].map(c => ({
    x: c.cx.baseVal.value, y: c.cy.baseVal.value, r: c.r.baseVal.value,
    half: parseFloat(c.getAttribute('stroke-width')) / 2}));
  const boxes = [...svg.querySelectorAll('text')].map(t => t.getBBox());
  const vb = svg.viewBox.baseVal;
  const crossed = [];
  boxes.forEach((b, i) => circles.forEach((c, j) => {
    const nx = Math.max(b.x, Math.min(c.x, b.x + b.width)), ny = Math.max(b.y, Math.min(c.y, b.y + b.height));
    const near = Math.hypot(nx - c.x, ny - c.y);
    const far = Math.max(...[[b.x, b.y], [b.x + b.width, b.y], [b.x, b.y + b.height],
      [b.x + b.width, b.y + b.height]].map(([x, y]) => Math.hypot(x - c.x, y - c.y)));
    if (near <= c.r + c.half && far >= c.r - c.half) crossed.push([i, j]);
  }));
  const [a, b] = boxes;
  const overlap = a.x < b.x + b.width && b.x < a.x + a.width && a.y < b.y + b.height && b.y < a.y + a.height;
  const outside = boxes.some(b => b.x < vb.x || b.y < vb.y || b.x + b.width > vb.x + vb.width
    || b.y + b.height > vb.y + vb.height);
  const shown = svg.getBoundingClientRect();
  const label_px = Math.min(...boxes.map(b => b.height)) * shown.width / vb.width;
  return {crossed, overlap, outside, width: shown.width, label_px};
})"""
# RoSAS's anchors as the page shows them: the three texts under the first attribute item, the middle
# one's centre against the centre of option 5, and whether it is visible at all.
ROSAS_ANCHORS_JS = """() => {
  const fs = document.querySelector('#q-RC1');
  const ends = [...fs.querySelectorAll('.ends span')];
  const mid = fs.querySelector('.ends .mid').getBoundingClientRect();
  const five = fs.querySelector('input[value="5"]').closest('label').getBoundingClientRect();
  const style = getComputedStyle(fs.querySelector('.ends .mid'));
  return {texts: ends.map(e => e.textContent), mid_centre: mid.left + mid.width / 2,
          five_centre: five.left + five.width / 2, height: mid.height, visible: style.visibility,
          px: parseFloat(style.fontSize)};
}"""


@pytest.mark.parametrize("viewport", [TABLET, PHONE], ids=["tablet", "phone"])
async def test_ios_labels_clear_of_the_lines_and_rosas_neutral_visible(
    url: str, browser: Browser, tmp_path: Path, viewport: ViewportSize
) -> None:
    page = await new_page(browser, viewport, [])
    await page.goto(url)
    await page.locator("#q-IOS").screenshot(path=str(tmp_path / f"ios-{viewport['width']}.png"))
    pictures: list[dict[str, Any]] = await page.evaluate(IOS_LABELS_JS)
    assert len(pictures) == 7
    for step, picture in enumerate(pictures, start=1):
        assert not picture["crossed"] and not picture["overlap"] and not picture["outside"], (step, picture)
        assert picture["width"] >= 80, (step, picture)  # each picture large enough to tell apart
        assert picture["label_px"] >= 12, (step, picture)  # the labels as large as the page's small print
    await page.locator("#q-RC1").screenshot(path=str(tmp_path / f"rosas-{viewport['width']}.png"))
    anchors: dict[str, Any] = await page.evaluate(ROSAS_ANCHORS_JS)
    assert anchors["texts"] == ["1 Definitely not associated", "5 Neutral", "9 Definitely associated"]
    assert anchors["visible"] == "visible" and anchors["height"] > 0 and anchors["px"] >= 12
    assert abs(anchors["mid_centre"] - anchors["five_centre"]) < 2, anchors
