"""The game task on a real clock, fed by a scripted piano through the real piano input path."""

from __future__ import annotations

import asyncio
from pathlib import Path

from avantsatie.clock import MonotonicClock
from avantsatie.config import load_config
from avantsatie.devices.piano.factory import open_piano
from avantsatie.game.runner import GameRunner
from avantsatie.game.session import SessionLog, read_events
from avantsatie.game.state import Game
from avantsatie.latest import Latest
from avantsatie.messages import RobotIntent, ScreenKind, ScreenState
from avantsatie.music.scores import load_pieces
from avantsatie.notes import parse_note
from avantsatie.sim.scripted import ScriptedNote, play_script


async def test_a_scripted_piano_drives_the_game_through_the_real_input(tmp_path: Path) -> None:
    config = load_config()
    config = config.model_copy(update={"piano": config.piano.model_copy(update={"reconnect_poll_s": 0.02})})
    clock = MonotonicClock(speed=10)
    session = SessionLog.create(tmp_path, "script", "erik", None, config.digest)
    screen: Latest[ScreenState] = Latest(ScreenState(ScreenKind.START))
    intent: Latest[RobotIntent] = Latest(RobotIntent())
    played: list[int] = []
    runner = GameRunner(
        Game(load_pieces(config), config.game, config.piano, config.study.condition, echo_player_notes=True),
        clock,
        session,
        screen,
        intent,
        lambda note, duration: played.append(note),
    )
    piano = open_piano(config.piano, clock, runner.note, lambda connected, detail: None)
    tasks = [asyncio.create_task(piano.run()), asyncio.create_task(runner.run())]
    script = [ScriptedNote(1.0, parse_note("E4")), ScriptedNote(2.0, parse_note("D4"))]
    try:
        assert await play_script(clock, script) == 2
        await clock.sleep(config.game.feedback_delay_s + 0.3)
        assert screen.get().kind is ScreenKind.INSTRUCTIONS
        assert intent.get().nod_seq == 1
    finally:
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
        session.close()
    events = read_events(session.folder)
    ignored = [e for e in events if e["type"] == "note_ignored"]
    assert ignored[0]["name"] == "E4" and "waiting for a D" in ignored[0]["reason"]
    assert [e["name"] for e in events if e["type"] == "start_key"] == ["D4"]
    assert played == [parse_note("E4"), parse_note("D4")]  # the echo of each step


async def test_notes_are_judged_at_their_arrival_stamps_not_when_the_loop_drains_them(tmp_path: Path) -> None:
    from avantsatie.clock import ManualClock
    from avantsatie.game.session_clock import SessionClock
    from avantsatie.messages import NoteEvent

    config = load_config()
    base = ManualClock()
    clock = SessionClock(base)
    session = SessionLog.create(tmp_path, "stamps", "erik", None, config.digest)
    runner = GameRunner(
        Game(load_pieces(config), config.game, config.piano, config.study.condition),
        clock,
        session,
        Latest(ScreenState(ScreenKind.START)),
        Latest(RobotIntent()),
        lambda note, duration: None,
    )
    await base.advance(1.0)
    runner.note(NoteEvent(parse_note("E4"), 90, 1, True, base.now()))  # the wrong key …
    await base.advance(0.5)
    runner.note(NoteEvent(parse_note("D4"), 90, 1, True, base.now()))  # … then, half a second on, a D
    await base.advance(2.0)  # the loop was busy: both are drained two seconds later, together
    task = asyncio.create_task(runner.run())
    try:
        await base.advance(0.01)
    finally:
        runner.stop()
        await asyncio.wait_for(task, 5)
        session.close()
    events = read_events(session.folder)
    ignored = [e for e in events if e["type"] == "note_ignored"]
    assert [e["name"] for e in ignored] == ["E4"]  # the D half a second later is not "simultaneous" with it
    assert [e["name"] for e in events if e["type"] == "start_key"] == ["D4"]
    assert [e["t"] for e in events] == sorted(e["t"] for e in events)  # logged when handled: in order
