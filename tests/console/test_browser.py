"""The console in a real browser at phone size (Debian's chromium through playwright): `run --console`
as the technician runs it; the page follows the session as it moves, shows the camera's view, and an
action tapped there is in the session's events."""

from __future__ import annotations

import asyncio
import sys
from collections.abc import AsyncIterator
from pathlib import Path

import pytest

from avantsatie.game.session import read_events
from tests.chromium import PHONE, assert_fits, browser, new_page, skip_without_chromium
from tests.conftest import FAST_GAME, SUBPROCESS_ENV, WriteConfig

__all__ = ["browser"]  # the fixture

# The shipped pieces (minutes of game), with a short start: the page must see the session move, and the
# session must outlast the browser's start on a busy machine.
LONG_GAME = {k: v for k, v in FAST_GAME.items() if k.startswith(("instruction_page_s", "level_transition_s"))}

skip_without_chromium()

from playwright.async_api import Browser, expect  # noqa: E402


class Program:
    def __init__(self, proc: asyncio.subprocess.Process, url: str, root: Path) -> None:
        self.proc, self.url, self.root = proc, url, root


@pytest.fixture
async def program(tmp_path: Path, write_config: WriteConfig) -> AsyncIterator[Program]:
    config = write_config(LONG_GAME)  # still playing when the test aborts it, however long the browser takes
    root = tmp_path / "sessions"
    proc = await asyncio.create_subprocess_exec(
        sys.executable,
        *("-m", "avantsatie", "run", "--sim", "--headless", "--autoplay", "perfect", "--seed", "1"),
        *("--config", str(config), "--speed", "2", "--console", "0", "--session-dir", str(root)),
        stdout=asyncio.subprocess.PIPE,
        stderr=asyncio.subprocess.DEVNULL,
        env=SUBPROCESS_ENV,
    )
    try:
        assert proc.stdout is not None
        url = ""
        while not url:
            line = (await asyncio.wait_for(proc.stdout.readline(), 60)).decode()
            assert line, "the program ended before its console line"
            url = line.removeprefix("console: ").strip() if line.startswith("console: ") else ""
        drain = asyncio.create_task(proc.stdout.read())  # keep its stdout flowing
        yield Program(proc, url, root)
        drain.cancel()
    finally:
        if proc.returncode is None:
            proc.terminate()
        await proc.wait()


async def test_the_console_at_phone_size_follows_the_session_and_steers_it(
    program: Program, browser: Browser, tmp_path: Path
) -> None:
    origin = program.url.split("/?", 1)[0]
    requests: list[str] = []
    page = await new_page(browser, PHONE, requests)
    response = await page.goto(program.url)
    assert response is not None and response.status == 200
    card = page.locator("#session-card")
    shown = await page.wait_for_function(
        "() => document.getElementById('session-card').dataset.screen || null", timeout=30_000
    )
    first = await shown.json_value()  # the screen the session was at when the page came (the start, or later)
    await expect(page.locator("#session")).to_contain_text("anon")
    await expect(page.locator("#dev-servos")).to_have_attribute("data-state", "ok", timeout=30_000)
    await expect(page.locator("#dev-servos .dot")).to_have_class("dot green")
    # The session moves on (the simulated player plays): the page follows, no reload.
    await page.wait_for_function(
        "(first) => document.getElementById('session-card').dataset.screen !== first",
        arg=first,
        timeout=60_000,
    )
    await page.wait_for_function("() => document.getElementById('camera').naturalWidth > 0", timeout=30_000)
    await assert_fits(page, tmp_path / "phone-console.png")

    await page.get_by_role("button", name="Pause").tap()
    await expect(page.locator("#result")).to_have_text("pause: paused", timeout=30_000)
    await expect(card).to_have_attribute("data-paused", "yes")
    await page.get_by_role("button", name="Pause").tap()
    await expect(page.locator("#result")).to_have_text("pause refused: already paused", timeout=30_000)
    await page.get_by_role("button", name="Resume").tap()
    await expect(page.locator("#result")).to_have_text("resume: resumed", timeout=30_000)
    await expect(card).to_have_attribute("data-paused", "no")
    await page.get_by_role("button", name="Abort session").tap()
    await expect(page.locator("#result")).to_have_text("abort: session aborted", timeout=30_000)
    assert await asyncio.wait_for(program.proc.wait(), 60) == 0
    await expect(page.locator("#link")).to_be_visible(timeout=10_000)  # the program is gone: the page says so

    (folder,) = [p.parent for p in program.root.glob("*/events.jsonl")]
    ops = [(e["action"], e["detail"], e["source"]) for e in read_events(folder) if e["type"] == "operator"]
    assert ops == [
        ("pause", "paused", "console"),
        ("pause", "already paused", "console"),
        ("resume", "resumed", "console"),
        ("abort", "session aborted", "console"),
    ]
    assert requests and all(r.startswith(origin + "/") for r in requests), [
        r for r in requests if not r.startswith(origin)
    ]
