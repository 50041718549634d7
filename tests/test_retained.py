"""A day of visitors in one process keeps nothing of the visitors who left: the objects alive after
the 6th session are those alive after the 2nd (counted with the garbage collector, not RSS).

The growth this guards against: every task the app ever spawned (one simulated visitor per session)
stayed in the run's task list, with the visitor, its learner and its cancelled frames."""

from __future__ import annotations

import collections
import gc
from pathlib import Path

import pytest

from avantsatie import day as day_module
from avantsatie.cli import main
from tests.conftest import FAST_GAME, SHORT_SCORES, WriteConfig

SESSIONS = 6
# One of these alive per visitor, per session, or per spawned task: none may pile up.
WATCHED = ("SimPlayer", "Leaver", "HintLearner", "SessionLog", "Game", "GameRunner", "SessionClock", "Task")


def alive() -> collections.Counter[str]:
    gc.collect()
    return collections.Counter(type(o).__name__ for o in gc.get_objects())


@pytest.mark.slow
def test_a_day_of_leavers_keeps_nothing_of_the_visitors_who_left(
    tmp_path: Path, write_config: WriteConfig, monkeypatch: pytest.MonkeyPatch
) -> None:
    config = write_config(
        {**FAST_GAME, "abandon_after_s = 120.0": "abandon_after_s = 4.0"}, scores=SHORT_SCORES
    )
    after: list[collections.Counter[str]] = []
    close = day_module.Day.close_session

    def counted_close(self: day_module.Day, current: day_module.Session, outcome: day_module.Outcome) -> None:
        close(self, current, outcome)
        after.append(alive())

    monkeypatch.setattr(day_module.Day, "close_session", counted_close)
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    code = main(
        [
            "run", "--config", str(config), "--sim", "--headless", "--autoplay", "leaver", "--seed", "4",
            "--speed", "8", "--sessions", str(SESSIONS), "--session-dir", str(tmp_path / "s"),
        ]
    )  # fmt: skip
    assert code == 0
    assert len(after) == SESSIONS
    second, last = after[1], after[-2]  # the last close runs after the robot stopped: the 5th is the day's
    # one more of a kind may be alive at the instant of a count (a timer task); a leak is one per session
    grown = {name: last[name] - second[name] for name in WATCHED if last[name] > second[name] + 1}
    assert grown == {}, f"alive after session {SESSIONS - 1} and not after session 2: {grown}"
    total = sum(last.values()) - sum(second.values())
    top = (last - second).most_common(5)
    assert total < 100 * (SESSIONS - 3), f"{total} more objects alive over {SESSIONS - 3} sessions: {top}"
