"""The game's rules, on the pure state machine (no asyncio, no devices)."""

from __future__ import annotations

import pytest

from avantsatie.config import Condition, GameConfig, PianoConfig, load_config
from avantsatie.game.assess import Assessment, assess
from avantsatie.game.measures import recount
from avantsatie.game.state import Game, PlayNote
from avantsatie.messages import Expression, GazeKind, NoteEvent, ScreenKind
from avantsatie.music.scores import Part, Piece, load_pieces
from avantsatie.notes import parse_note
from tests.game.driver import Driver

C4, D4, E4, F4, G4 = (parse_note(n) for n in ("C4", "D4", "E4", "F4", "G4"))
CONFIG = load_config()
GAME = CONFIG.game
PIANO = CONFIG.piano
PIECE = Piece("tiny", "Tiny", "Tester", (Part((E4, G4), (0.5, 0.5)), Part((C4,), (1.0,))))


def new_game(
    condition: Condition = Condition.ERIK, pieces: tuple[Piece, ...] = (PIECE,), **game: object
) -> Driver:
    cfg = GAME.model_copy(update=game) if game else GAME
    return Driver(Game(pieces, cfg, PIANO, condition))


def to_guessing(d: Driver) -> Driver:
    d.press(D4, hold_s=0.2)
    d.wait_for(lambda s: s.kind is ScreenKind.GUESSING)
    return d


def test_start_waits_for_a_d_then_nods_and_shows_instructions_facing_the_screen() -> None:
    d = new_game()
    assert d.game.screen.kind is ScreenKind.START
    d.press(E4)
    assert d.logs[-2].type == "note_ignored" and "waiting for a D" in d.logs[-2].fields["reason"]
    nods = d.game.intent.nod_seq
    d.wait(1.0)
    d.press(parse_note("D5"))  # any D
    assert d.game.intent.nod_seq == nods + 1
    assert d.game.screen.kind is ScreenKind.START  # robot first, screen after the delay
    d.wait(GAME.feedback_delay_s + 0.01)
    assert d.game.screen.kind is ScreenKind.INSTRUCTIONS and d.game.screen.page == 1
    assert d.game.intent.gaze.kind is GazeKind.SCREEN
    d.wait_for(lambda s: s.kind is ScreenKind.GUESSING)
    assert d.game.intent.gaze.kind is GazeKind.FACE
    assert d.game.intent.nod_seq == nods + 2  # turned back to the player and nodded
    pages = [s.page for s in d.screens if s.kind is ScreenKind.INSTRUCTIONS]
    assert pages == list(range(1, GAME.instruction_pages + 1))


def test_correct_guess_nods_first_and_the_screen_advances_after_the_delay() -> None:
    d = to_guessing(new_game())
    assert (d.game.screen.note_number, d.game.screen.part) == (1, 1)
    d.press(F4)  # wrong first: expression Warm
    assert d.game.intent.expression is Expression.WARM
    d.wait(GAME.feedback_lock_s + 0.1)
    nods = d.game.intent.nod_seq
    d.press(E4)
    assert d.game.intent.nod_seq == nods + 1 and d.game.intent.expression is Expression.NEUTRAL
    d.wait(GAME.feedback_delay_s - 0.05)
    assert d.game.screen.note_number == 1
    d.wait(0.1)
    assert d.game.screen.note_number == 2 and d.game.screen.found == (E4,)


@pytest.mark.parametrize(
    ("condition", "hot", "cold"),
    [
        (Condition.ERIK, Expression.WARM, Expression.COLD),
        (Condition.EBPS, Expression.WARM, Expression.COLD),
        (Condition.CONTROL, Expression.NEUTRAL, Expression.NEUTRAL),
    ],
)
def test_wrong_guesses_turn_warm_or_cold_except_in_control(
    condition: Condition, hot: Expression, cold: Expression
) -> None:
    d = to_guessing(new_game(condition))
    d.press(E4 + 2)  # exactly the threshold: Hot
    assert d.game.intent.expression is hot
    d.wait(GAME.feedback_lock_s + 0.1)
    d.press(E4 + 3)  # one past: Cold
    assert d.game.intent.expression is cold
    guesses = [log.fields["assessment"] for log in d.logs if log.type == "guess"]
    assert guesses == ["hot", "cold"]
    m = d.game.measures[0]
    assert (m.wrong_hot, m.wrong_cold, m.wrong_total) == (1, 1, 2)


def test_assess_threshold_is_symmetric() -> None:
    assert assess(60, 62, 2) is Assessment.HOT and assess(64, 62, 2) is Assessment.HOT
    assert assess(59, 62, 2) is Assessment.COLD and assess(62, 62, 2) is Assessment.CORRECT


def test_releases_are_not_guesses() -> None:
    d = to_guessing(new_game())
    from avantsatie.messages import NoteEvent

    for event in (NoteEvent(F4, 0, 1, False, d.now), NoteEvent(F4, 64, 1, False, d.now)):
        d._apply(d.game.handle(event, d.now))
    assert not [log for log in d.logs if log.type == "guess"]
    assert [log.type for log in d.logs[-2:]] == ["key_release", "key_release"]


def test_notes_during_the_feedback_lock_are_logged_and_not_counted() -> None:
    d = to_guessing(new_game())
    d.press(F4)
    d.wait(GAME.feedback_lock_s / 2)
    d.press(C4)
    ignored = [log for log in d.logs if log.type == "note_ignored"]
    assert ignored[-1].fields["reason"] == "feedback lock"
    assert d.game.measures[0].wrong_total == 1


def test_notes_outside_the_range_or_on_other_channels_are_ignored() -> None:
    piano = PIANO.model_copy(update={"channel": 2})
    d = Driver(Game((PIECE,), GAME, piano, Condition.ERIK))
    d.press(D4, channel=2, hold_s=0.2)
    d.wait_for(lambda s: s.kind is ScreenKind.GUESSING)
    d.press(F4, channel=1)
    d.wait(0.5)
    d.press(PIANO.highest_midi + 1, channel=2)
    reasons = [log.fields["reason"] for log in d.logs if log.type == "note_ignored"]
    assert reasons[-2].startswith("channel 1") and reasons[-1] == "outside the piano's range"
    assert d.game.measures[0].wrong_total == 0


def test_two_keys_at_once_count_once_the_first() -> None:
    d = to_guessing(new_game())
    d.press(C4)
    d.wait(0.05)
    d.press(E4)  # stepped at the same moment: ignored, even though it is right
    assert [log.fields["played"] for log in d.logs if log.type == "guess"] == [C4]
    assert d.logs[-2].fields["reason"] == "simultaneous with the previous key"


def test_replay_points_at_each_key_while_it_sounds_then_the_player_repeats() -> None:
    d = to_guessing(new_game())
    d.press(E4)
    d.wait(GAME.feedback_delay_s + 0.01)
    d.press(G4)
    start = len(d.commands)
    d.wait(GAME.feedback_delay_s + 0.01)
    assert d.game.screen.kind is ScreenKind.REPLAY and d.game.screen.highlight == 0
    assert d.game.intent.gaze.kind is GazeKind.KEY and d.game.intent.gaze.note == E4
    d.press(C4)  # a guess during the replay is ignored
    assert "not listening during replay" in d.logs[-2].fields["reason"]
    d.wait(0.5 + GAME.replay_gap_s)
    assert d.game.intent.gaze.note == G4 and d.game.screen.highlight == 1
    sounds = [c for c in d.commands[start:] if isinstance(c, PlayNote)]
    assert [(s.note, s.duration_s) for s in sounds] == [(E4, 0.5), (G4, 0.5)]
    d.wait(0.5 + GAME.replay_gap_s)
    assert d.game.screen.kind is ScreenKind.REPEAT and d.game.screen.highlight == 0
    assert d.game.intent.gaze.kind is GazeKind.FACE
    d.press(G4)  # wrong key in the repeat: logged, no advance, not a measure
    d.wait(0.5)
    assert d.game.screen.highlight == 0 and d.game.measures[0].wrong_total == 0
    d.press(E4)
    assert d.game.screen.highlight == 1
    d.wait(0.5)
    d.press(G4)
    d.wait(GAME.feedback_delay_s + 0.01)
    assert d.game.screen.kind is ScreenKind.GUESSING and d.game.screen.part == 2


def play_perfectly(d: Driver, wrong_first: int | None = None) -> None:
    d.press(D4, hold_s=0.2)
    while not d.game.is_over:
        s = d.game.screen
        if s.kind is ScreenKind.GUESSING:
            right = d.game.piece.parts[d.game.part].notes[d.game.note]
            if wrong_first is not None:
                d.press(right + wrong_first, hold_s=0.3)
                d.wait(GAME.feedback_lock_s + 0.5)
            d.press(right, hold_s=0.3)
            d.wait(GAME.feedback_delay_s + 0.1)
        elif s.kind in (ScreenKind.REPEAT, ScreenKind.FULL_REPLAY):
            d.press(s.notes[s.highlight], hold_s=0.3)
            d.wait(0.3)
        else:
            d.wait(0.25)


def test_full_replay_reveals_title_and_composer_then_the_next_level_then_closing() -> None:
    pieces = load_pieces(CONFIG)
    d = new_game(pieces=pieces)
    play_perfectly(d)
    full = [s for s in d.screens if s.kind is ScreenKind.FULL_REPLAY]
    assert {(s.level, s.title, s.composer) for s in full} == {
        (1, "Ode to Joy", "Ludwig van Beethoven"),
        (2, "Gymnopédie No. 1", "Erik Satie"),
    }
    assert full[0].notes == pieces[0].notes
    kinds = [s.kind for s in d.screens]
    assert kinds.index(ScreenKind.LEVEL_COMPLETE) < max(i for i, s in enumerate(d.screens) if s.level == 2)
    assert kinds[-1] is ScreenKind.CLOSING and d.over is not None
    assert [m.correct for m in d.over.measures] == [15, 19]
    assert all(m.wrong_total == 0 for m in d.over.measures)


def test_measures_count_guessing_time_only_and_match_the_event_recount() -> None:
    d = new_game(pieces=load_pieces(CONFIG))
    play_perfectly(d, wrong_first=+1)
    measures = d.over.measures
    assert [m.wrong_hot for m in measures] == [15, 19]
    # Per note: a wrong guess held 0.3 s, the lock + 0.5 s, then the right one. The player then looks
    # 0.4 s longer than the feedback delay, or up to 0.25 s at a part's first note; replays never count.
    per_note = 0.3 + GAME.feedback_lock_s + 0.5
    assert 15 * per_note <= measures[0].time_s <= 15 * (per_note + 0.4) + 4 * 0.25 + 1e-6
    events = [{"t": log.t, "type": log.type, **log.fields} for log in d.logs]
    assert recount(events) == list(measures)


def test_game_config_defaults_are_documented_values() -> None:
    assert GameConfig().hot_threshold_semitones == 2
    assert PianoConfig().lowest_note == "C4"


def test_a_keys_chatter_is_ignored_not_a_new_guess() -> None:
    d = to_guessing(new_game())
    d.press(F4, hold_s=GAME.feedback_delay_s + 0.3)  # a wrong guess; the player stands past the lock
    # the mat switch bounces as the foot lifts (off, on, off within a few milliseconds): the on is no step
    bounce = d.game.handle(NoteEvent(F4, 64, 1, True, d.now + 0.004), d.now + 0.004)
    assert [(log.type, log.fields.get("reason")) for log in bounce if hasattr(log, "fields")] == [
        ("note_ignored", "chatter")
    ]
    d.wait(0.3)
    step = d.game.handle(NoteEvent(F4, 64, 1, True, d.now), d.now)  # stepping on it again, 0.3 s later
    assert "guess" in [getattr(log, "type", None) for log in step]


def test_a_bounce_right_after_a_step_is_chatter_whatever_other_window_it_falls_in() -> None:
    d = to_guessing(new_game(simultaneous_window_s=0.0))
    d.press(F4)  # on and off at once: the landing
    logs = d.game.handle(NoteEvent(F4, 90, 1, True, d.now + 0.01), d.now + 0.01)
    ignored = [log for log in logs if log.type == "note_ignored"]
    assert ignored and ignored[0].fields["reason"] == "chatter"
