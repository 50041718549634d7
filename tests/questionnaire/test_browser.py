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

import pytest

from avantsatie.questionnaire import store
from avantsatie.questionnaire.items import ITEMS
from avantsatie.questionnaire.order import item_order
from tests.chromium import PHONE, TABLET, assert_fits, browser, new_page, skip_without_chromium

from .conftest import full_answers

__all__ = ["browser"]  # the fixture

skip_without_chromium()

from playwright.async_api import Browser  # noqa: E402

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
