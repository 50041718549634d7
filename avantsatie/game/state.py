"""The game as a pure state machine: `Game.handle(event, now) -> list[Command]`.

No I/O and no sleeping: timers are events the runtime feeds back (a `Schedule` command asks for a
`TimerFired` with the same token at a game time; a newer schedule supersedes older ones). Every rule
of docs/design.md §1 lives here, so every rule is a unit test without asyncio.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field, replace
from typing import Any

from avantsatie.config import Condition, GameConfig, PianoConfig
from avantsatie.game.assess import Assessment, assess, hint_expression
from avantsatie.game.measures import LevelMeasures
from avantsatie.messages import (
    FACE,
    SCREEN,
    Expression,
    GazeKind,
    GazeTarget,
    NoteEvent,
    RobotIntent,
    ScreenKind,
    ScreenState,
)
from avantsatie.music.scores import Piece
from avantsatie.notes import note_name, parse_pitch_class


# ---- events ----------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Begin:
    """Start the game (the runtime sends it once everything is up)."""


@dataclass(frozen=True, slots=True)
class TimerFired:
    token: int


@dataclass(frozen=True, slots=True)
class CheckAbandoned:
    """Sent by the runtime at `Game.abandon_at`: the game ends if the player has not played since."""


Event = Begin | TimerFired | NoteEvent | CheckAbandoned


# ---- commands --------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class ShowScreen:
    state: ScreenState


@dataclass(frozen=True, slots=True)
class SetRobot:
    intent: RobotIntent


@dataclass(frozen=True, slots=True)
class PlayNote:
    """Sound a note (robot replays; echoes of the player's steps when configured)."""

    note: int
    duration_s: float


@dataclass(frozen=True, slots=True)
class Schedule:
    """Send `TimerFired(token)` at game time `at_s`."""

    token: int
    at_s: float


@dataclass(frozen=True, slots=True)
class Log:
    """One session event: `type` plus fields, at game time `t`."""

    type: str
    t: float
    fields: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class GameOver:
    measures: tuple[LevelMeasures, ...]
    abandoned: bool = False  # ended because the player left, not by reaching the end


ECHO_S = 0.6  # length of the tone echoed for each key the player steps on

Command = ShowScreen | SetRobot | PlayNote | Schedule | Log | GameOver


class Phase(enum.Enum):
    NOT_STARTED = enum.auto()
    START = enum.auto()
    START_FEEDBACK = enum.auto()
    INSTRUCTIONS = enum.auto()
    INSTRUCTIONS_DONE = enum.auto()
    GUESSING = enum.auto()
    CORRECT_FEEDBACK = enum.auto()
    REPLAY = enum.auto()
    REPEAT = enum.auto()
    FULL_REPLAY = enum.auto()
    LEVEL_COMPLETE = enum.auto()
    CLOSING = enum.auto()
    OVER = enum.auto()


class Game:
    """The AvantSatie game for one participant (docs/design.md §1)."""

    def __init__(
        self,
        pieces: tuple[Piece, ...],
        game: GameConfig,
        piano: PianoConfig,
        condition: Condition,
        echo_player_notes: bool = False,
    ) -> None:
        if not pieces:
            raise ValueError("a game needs at least one piece")
        self.pieces = pieces
        self.cfg = game
        self.piano = piano
        self.condition = condition
        self.echo_player_notes = echo_player_notes
        self.phase = Phase.NOT_STARTED
        self.level = 0  # index into pieces
        self.part = 0
        self.note = 0  # index within the part (GUESSING), or highlight (REPEAT/FULL_REPLAY/REPLAY)
        self.measures = [LevelMeasures(level=i + 1, piece=p.name) for i, p in enumerate(pieces)]
        self.intent = RobotIntent()
        self.screen = ScreenState(ScreenKind.START)
        self._token = 0
        self._lock_until = float("-inf")
        self._last_press_at = float("-inf")
        self._guessing_since: float | None = None
        self._start_pc = parse_pitch_class(game.start_pitch_class)
        self._page = 0
        self._active_at = float("-inf")  # the last note-on or screen change: the abandon timer's origin
        self.abandoned = False

    # ---- helpers -------------------------------------------------------------------------
    @property
    def piece(self) -> Piece:
        return self.pieces[self.level]

    @property
    def is_over(self) -> bool:
        return self.phase is Phase.OVER

    @property
    def started(self) -> bool:
        """Whether the player stepped on the start key (before that, nobody has played)."""
        return self.phase not in (Phase.NOT_STARTED, Phase.START)

    @property
    def abandon_at(self) -> float | None:
        """When the game ends as abandoned if no note comes: only while it waits for the player to play
        (guessing, repeating); the start screen waits for the next player for ever."""
        if self.phase in (Phase.GUESSING, Phase.REPEAT, Phase.FULL_REPLAY):
            return self._active_at + self.cfg.abandon_after_s
        return None

    def start_screen(self) -> ScreenState:
        """The start screen (waiting for the start key)."""
        return self._base_screen(ScreenKind.START)

    def _base_screen(self, kind: ScreenKind, **kw: Any) -> ScreenState:
        in_level = kind not in (ScreenKind.START, ScreenKind.INSTRUCTIONS, ScreenKind.CLOSING)
        return ScreenState(
            kind=kind,
            level=self.level + 1 if in_level else 0,
            level_count=len(self.pieces),
            part=self.part + 1 if in_level else 0,
            part_count=len(self.piece.parts) if in_level else 0,
            start_note=self._start_note(),
            piano_range=(self.piano.lowest_midi, self.piano.highest_midi),
            **kw,
        )

    def _start_note(self) -> int:
        """The start key drawn on the icon: the start pitch class nearest the piano's middle."""
        middle = (self.piano.lowest_midi + self.piano.highest_midi) // 2
        candidates = [
            n for n in range(self.piano.lowest_midi, self.piano.highest_midi + 1) if n % 12 == self._start_pc
        ]
        return min(candidates, key=lambda n: abs(n - middle)) if candidates else middle

    def _show(self, out: list[Command], now: float, state: ScreenState) -> None:
        self.screen = state
        self._active_at = now
        out.append(ShowScreen(state))
        out.append(
            Log(
                "screen",
                now,
                {
                    "kind": state.kind.value,
                    "level": state.level,
                    "part": state.part,
                    "note_number": state.note_number,
                    "highlight": state.highlight,
                },
            )
        )

    def _robot(self, out: list[Command], now: float, **changes: Any) -> None:
        nod = changes.pop("nod", False)
        intent = replace(self.intent, **changes)
        if nod:
            intent = replace(intent, nod_seq=intent.nod_seq + 1)
        if intent != self.intent:
            self.intent = intent
            out.append(SetRobot(intent))
            out.append(
                Log(
                    "robot",
                    now,
                    {
                        "gaze": intent.gaze.kind.value,
                        "key": intent.gaze.note,
                        "expression": intent.expression.value,
                        "nod": nod,
                    },
                )
            )

    def _schedule(self, out: list[Command], at_s: float) -> None:
        self._token += 1
        out.append(Schedule(self._token, at_s))

    # ---- entry point ---------------------------------------------------------------------
    def handle(self, event: Event, now: float) -> list[Command]:
        """Advance the game by one event at game time `now`; returns what the runtime must do."""
        out: list[Command] = []
        if isinstance(event, Begin):
            if self.phase is Phase.NOT_STARTED:
                self._begin(out, now)
        elif isinstance(event, TimerFired):
            if event.token == self._token and self.phase is not Phase.OVER:
                self._on_timer(out, now)
        elif isinstance(event, NoteEvent):
            if event.on:
                self._active_at = now
            self._on_note(out, event, now)
        elif isinstance(event, CheckAbandoned):
            deadline = self.abandon_at
            if deadline is not None and now >= deadline:
                self._abandon(out, now)
        return out

    def _abandon(self, out: list[Command], now: float) -> None:
        """The player left: close the guessing time where it stands, and end the game incomplete."""
        idle_s = now - self._active_at
        phase = self.phase.name.lower()
        self._end_guessing(out, now)
        self.phase = Phase.OVER
        self.abandoned = True
        self._token += 1  # any pending timer is now stale
        out.append(
            Log(
                "abandoned",
                now,
                {
                    "idle_s": round(idle_s, 3),
                    "phase": phase,
                    "level": self.level + 1,
                    "part": self.part + 1,
                    "levels": [m.as_dict() for m in self.measures],
                },
            )
        )
        out.append(GameOver(tuple(self.measures), abandoned=True))

    def _begin(self, out: list[Command], now: float) -> None:
        self.phase = Phase.START
        out.append(
            Log(
                "game_start",
                now,
                {"condition": self.condition.value, "pieces": [p.name for p in self.pieces]},
            )
        )
        self._robot(out, now, gaze=FACE, expression=Expression.NEUTRAL)
        self._show(out, now, self._base_screen(ScreenKind.START))

    # ---- notes ---------------------------------------------------------------------------
    def _ignore(self, out: list[Command], event: NoteEvent, now: float, reason: str) -> None:
        out.append(
            Log(
                "note_ignored",
                now,
                {
                    "note": event.note,
                    "name": note_name(event.note),
                    "channel": event.channel,
                    "reason": reason,
                },
            )
        )

    def _on_note(self, out: list[Command], event: NoteEvent, now: float) -> None:
        if not event.on:
            out.append(Log("key_release", now, {"note": event.note, "channel": event.channel}))
            return
        if self.piano.channel and event.channel != self.piano.channel:
            return self._ignore(
                out, event, now, f"channel {event.channel} (listening to {self.piano.channel})"
            )
        if not self.piano.lowest_midi <= event.note <= self.piano.highest_midi:
            return self._ignore(out, event, now, "outside the piano's range")
        if now - self._last_press_at < self.cfg.simultaneous_window_s:
            return self._ignore(out, event, now, "simultaneous with the previous key")
        self._last_press_at = now
        if now < self._lock_until:
            return self._ignore(out, event, now, "feedback lock")
        if self.echo_player_notes:
            out.append(PlayNote(event.note, ECHO_S))
        handler = {
            Phase.START: self._note_start,
            Phase.GUESSING: self._note_guess,
            Phase.REPEAT: self._note_repeat,
            Phase.FULL_REPLAY: self._note_repeat,
        }.get(self.phase)
        if handler is None:
            return self._ignore(out, event, now, f"not listening during {self.phase.name.lower()}")
        handler(out, event, now)

    def _note_start(self, out: list[Command], event: NoteEvent, now: float) -> None:
        if event.note % 12 != self._start_pc:
            return self._ignore(out, event, now, f"waiting for a {self.cfg.start_pitch_class}")
        out.append(Log("start_key", now, {"note": event.note, "name": note_name(event.note)}))
        self.phase = Phase.START_FEEDBACK
        self._robot(out, now, nod=True)
        self._schedule(out, now + self.cfg.feedback_delay_s)

    def _note_guess(self, out: list[Command], event: NoteEvent, now: float) -> None:
        expected = self.piece.parts[self.part].notes[self.note]
        result = assess(event.note, expected, self.cfg.hot_threshold_semitones)
        out.append(
            Log(
                "guess",
                now,
                {
                    "level": self.level + 1,
                    "part": self.part + 1,
                    "note_number": self.note + 1,
                    "played": event.note,
                    "played_name": note_name(event.note),
                    "expected": expected,
                    "expected_name": note_name(expected),
                    "distance": event.note - expected,
                    "assessment": result.value,
                },
            )
        )
        expression = hint_expression(result, self.condition)
        if result is Assessment.CORRECT:
            self._end_guessing(out, now)
            m = self.measures[self.level]
            self.measures[self.level] = replace(m, correct=m.correct + 1)
            self.phase = Phase.CORRECT_FEEDBACK
            self._robot(out, now, nod=True, expression=expression, gaze=FACE)
            self._lock_until = now + self.cfg.feedback_delay_s
            self._schedule(out, now + self.cfg.feedback_delay_s)
        else:
            hot = result is Assessment.HOT
            m = self.measures[self.level]
            self.measures[self.level] = replace(
                m, wrong_hot=m.wrong_hot + hot, wrong_cold=m.wrong_cold + (not hot)
            )
            self._robot(out, now, expression=expression, gaze=FACE)
            self._lock_until = now + self.cfg.feedback_lock_s

    def _note_repeat(self, out: list[Command], event: NoteEvent, now: float) -> None:
        notes = self.screen.notes
        expected = notes[self.note]
        out.append(
            Log(
                "repeat_note",
                now,
                {
                    "level": self.level + 1,
                    "played": event.note,
                    "expected": expected,
                    "index": self.note,
                    "ok": event.note == expected,
                    "full": self.phase is Phase.FULL_REPLAY,
                },
            )
        )
        if event.note != expected:
            return
        self.note += 1
        kind = self.screen.kind
        if self.note < len(notes):
            self._show(out, now, replace(self.screen, highlight=self.note))
            return
        self._robot(out, now, nod=True)
        if kind is ScreenKind.FULL_REPLAY:
            self._level_complete(out, now)
        else:
            self.phase = Phase.CORRECT_FEEDBACK  # the nod first, then the next part
            self._lock_until = now + self.cfg.feedback_delay_s
            self._schedule(out, now + self.cfg.feedback_delay_s)

    # ---- timers --------------------------------------------------------------------------
    def _on_timer(self, out: list[Command], now: float) -> None:
        phase = self.phase
        if phase is Phase.START_FEEDBACK:
            self.phase = Phase.INSTRUCTIONS
            self._page = 0
            self._instruction_page(out, now)
        elif phase is Phase.INSTRUCTIONS:
            self._page += 1
            if self._page < self.cfg.instruction_pages:
                self._instruction_page(out, now)
            else:
                self.phase = Phase.INSTRUCTIONS_DONE
                self._robot(out, now, gaze=FACE, nod=True)
                self._schedule(out, now + self.cfg.feedback_delay_s)
        elif phase is Phase.INSTRUCTIONS_DONE:
            self._start_level(out, now)
        elif phase is Phase.CORRECT_FEEDBACK:
            self._after_correct(out, now)
        elif phase is Phase.REPLAY:
            self._replay_step(out, now)
        elif phase is Phase.LEVEL_COMPLETE:
            if self.level + 1 < len(self.pieces):
                self.level += 1
                self._start_level(out, now)
            else:
                self.phase = Phase.CLOSING
                self._robot(out, now, gaze=FACE, expression=Expression.NEUTRAL, nod=True)
                self._show(out, now, self._base_screen(ScreenKind.CLOSING))
                self._schedule(out, now + self.cfg.closing_s)
        elif phase is Phase.CLOSING:
            self.phase = Phase.OVER
            out.append(Log("game_over", now, {"levels": [m.as_dict() for m in self.measures]}))
            out.append(GameOver(tuple(self.measures)))

    def _instruction_page(self, out: list[Command], now: float) -> None:
        self._robot(out, now, gaze=SCREEN)
        self._show(
            out,
            now,
            self._base_screen(
                ScreenKind.INSTRUCTIONS, page=self._page + 1, page_count=self.cfg.instruction_pages
            ),
        )
        self._schedule(out, now + self.cfg.instruction_page_s)

    def _start_level(self, out: list[Command], now: float) -> None:
        self.part = 0
        self.note = 0
        out.append(
            Log(
                "level_start",
                now,
                {
                    "level": self.level + 1,
                    "piece": self.piece.name,
                    "parts": len(self.piece.parts),
                    "notes": self.piece.note_count,
                },
            )
        )
        self._robot(out, now, gaze=FACE, expression=Expression.NEUTRAL)
        self._start_guessing(out, now)

    def _start_guessing(self, out: list[Command], now: float) -> None:
        self.phase = Phase.GUESSING
        part = self.piece.parts[self.part]
        self._show(
            out,
            now,
            self._base_screen(
                ScreenKind.GUESSING,
                note_number=self.note + 1,
                part_length=len(part.notes),
                found=part.notes[: self.note],
            ),
        )
        self._guessing_since = now
        out.append(
            Log(
                "guessing_start",
                now,
                {"level": self.level + 1, "part": self.part + 1, "note_number": self.note + 1},
            )
        )

    def _end_guessing(self, out: list[Command], now: float) -> None:
        if self._guessing_since is None:
            return
        m = self.measures[self.level]
        self.measures[self.level] = replace(m, time_s=m.time_s + (now - self._guessing_since))
        self._guessing_since = None
        out.append(
            Log(
                "guessing_end",
                now,
                {"level": self.level + 1, "part": self.part + 1, "note_number": self.note + 1},
            )
        )

    def _after_correct(self, out: list[Command], now: float) -> None:
        if self.screen.kind is ScreenKind.REPEAT:  # the repeat is done: next part or the full replay
            if self.part + 1 < len(self.piece.parts):
                self.part += 1
                self.note = 0
                self._start_guessing(out, now)
            else:
                self._full_replay(out, now)
            return
        part = self.piece.parts[self.part]
        self.note += 1
        if self.note < len(part.notes):
            self._start_guessing(out, now)
        else:
            self.phase = Phase.REPLAY
            self.note = -1
            self._replay_step(out, now)

    def _replay_step(self, out: list[Command], now: float) -> None:
        """The robot replays the part: points at each key while its note sounds, then the player repeats."""
        part = self.piece.parts[self.part]
        self.note += 1
        if self.note < len(part.notes):
            note, duration = part.notes[self.note], part.durations_s[self.note]
            self._robot(out, now, gaze=GazeTarget(GazeKind.KEY, note))
            self._show(
                out,
                now,
                self._base_screen(
                    ScreenKind.REPLAY, notes=part.notes, highlight=self.note, part_length=len(part.notes)
                ),
            )
            out.append(PlayNote(note, duration))
            self._schedule(out, now + duration + self.cfg.replay_gap_s)
            return
        self.phase = Phase.REPEAT
        self.note = 0
        self._robot(out, now, gaze=FACE)
        self._show(
            out,
            now,
            self._base_screen(ScreenKind.REPEAT, notes=part.notes, highlight=0, part_length=len(part.notes)),
        )

    def _full_replay(self, out: list[Command], now: float) -> None:
        self.phase = Phase.FULL_REPLAY
        self.note = 0
        piece = self.piece
        out.append(
            Log(
                "full_replay",
                now,
                {"level": self.level + 1, "title": piece.title, "composer": piece.composer},
            )
        )
        self._show(
            out,
            now,
            self._base_screen(
                ScreenKind.FULL_REPLAY,
                notes=piece.notes,
                highlight=0,
                title=piece.title,
                composer=piece.composer,
                part_length=piece.note_count,
            ),
        )

    def _level_complete(self, out: list[Command], now: float) -> None:
        self.phase = Phase.LEVEL_COMPLETE
        piece = self.piece
        out.append(Log("level_end", now, self.measures[self.level].as_dict()))
        self._show(
            out, now, self._base_screen(ScreenKind.LEVEL_COMPLETE, title=piece.title, composer=piece.composer)
        )
        self._schedule(out, now + self.cfg.level_transition_s)
