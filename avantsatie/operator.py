"""The operator: what the technician may do to the running installation, one module for both ways in.

The projector's F-keys (`[operator] enabled`) and the console (`[console]`) call the same actions, each
with its checks and its `operator` event in the session (`action`, `detail`, `source`: "keyboard" or
"console"). An action that does not apply (resume when not paused) raises `NotApplicable` saying why,
and is logged with that reason. Two keys toggle: F2 is pause or resume, F3 rest or wake; their events
keep the key's name (`pause`, `robot`) and say in `detail` what they did.

Resting and waking the robot take the bus a while: they run as a task of the app (never in the caller's,
so a console client that goes away cannot cancel a park half-way), and write a second event when done.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from dataclasses import dataclass
from typing import Protocol

from avantsatie.day import Outcome, Session, Spawn
from avantsatie.errors import EXIT_OK
from avantsatie.messages import ScreenKind
from avantsatie.screen.operator import OperatorView
from avantsatie.study.plan import Status

logger = logging.getLogger(__name__)

ACTIONS = ("pause", "resume", "rest", "wake", "abort", "next")
KEYBOARD = "keyboard"
CONSOLE = "console"
RESTING, AWAKE = "resting, torque off", "awake"


class UnknownAction(ValueError):
    """Not one of ACTIONS."""


class NotApplicable(Exception):
    """The action does not apply now; the message says why."""


@dataclass(frozen=True, slots=True)
class Done:
    """What an action did; `finished` is the robot's change still under way (rest, wake)."""

    action: str
    detail: str
    finished: asyncio.Task[str] | None = None


class Sessions(Protocol):
    """Where the session playing now is (the day)."""

    @property
    def current(self) -> Session | None: ...


class OperatorRobot(Protocol):
    """The robot as the operator rests and wakes it."""

    @property
    def resting(self) -> bool: ...

    async def rest(self) -> None:
        """Park through the filter, torque off, bus closed."""
        ...

    async def wake(self) -> None:
        """Bus up, torque on, the controller again from where the joints are."""
        ...


class Operator:
    """The operator's actions on the day's session and the robot; `spawn` is set while the app runs."""

    def __init__(self, sessions: Sessions, robot: OperatorRobot, *, keys_enabled: bool = False) -> None:
        self.sessions = sessions
        self.robot = robot
        self.keys_enabled = keys_enabled
        self.help = False
        self.spawn: Spawn | None = None
        self._robot_busy = False

    # ---- the two ways in -------------------------------------------------------------------
    def key(self, key: str) -> None:
        """An F-key of the projector window (screen/operator.py OPERATOR_KEYS): help, pause (toggles),
        robot (toggles rest / wake), abort, next."""
        if key == "help":
            self.help = not self.help
            return
        current = self.sessions.current
        action = key
        if key == "pause":
            action = "resume" if current is not None and current.clock.paused else "pause"
        elif key == "robot":
            action = "wake" if self.robot.resting else "rest"
        with contextlib.suppress(NotApplicable, UnknownAction):  # logged, and nothing to do
            self.act(action, KEYBOARD, logged_as=key)

    def act(self, action: str, source: str, *, logged_as: str | None = None) -> Done:
        """Do `action` (one of ACTIONS) now and log it; UnknownAction, or NotApplicable saying why."""
        name = logged_as or action
        current = self.sessions.current
        if action not in ACTIONS:
            raise UnknownAction(f"unknown action {action!r} (expected one of {', '.join(ACTIONS)})")
        finished: asyncio.Task[str] | None = None
        try:
            if action in ("rest", "wake"):
                finished = self._robot_change(action, name, source)
                detail = RESTING if action == "rest" else "waking"
            elif current is None:
                raise NotApplicable("no session is playing")
            elif action in ("pause", "resume"):
                detail = self._pause(current, action == "pause")
            else:
                detail = self._end(current, action)
        except NotApplicable as why:
            self._log(name, str(why), source)
            raise
        self._log(name, detail, source)
        return Done(name, detail, finished)

    def view(self) -> OperatorView:
        """What the projector's operator overlays draw now."""
        current = self.sessions.current
        if current is None:
            return OperatorView(enabled=self.keys_enabled, help=self.help, robot_resting=self.robot.resting)
        return OperatorView(
            enabled=self.keys_enabled,
            help=self.help,
            paused=current.clock.paused,
            robot_resting=self.robot.resting,
            participant=current.participant,
            condition=current.condition.value,
            session=current.index + 1,
        )

    @property
    def robot_busy(self) -> bool:
        """The robot is being rested or woken."""
        return self._robot_busy

    # ---- what each action does --------------------------------------------------------------
    @staticmethod
    def _pause(current: Session, pause: bool) -> str:
        if current.clock.paused == pause:
            raise NotApplicable("already paused" if pause else "not paused")
        if pause:
            current.clock.pause()
            return "paused"
        current.clock.resume()
        return "resumed"

    @staticmethod
    def _end(current: Session, action: str) -> str:
        """abort, or next: the closing screen's session counts as completed; a game not begun stays."""
        if current.end is not None:
            raise NotApplicable("the session is already ending")
        game = current.game
        if action == "next" and (game.is_over or game.screen.kind is ScreenKind.CLOSING):
            current.end, current.status = Outcome(EXIT_OK, "game completed"), Status.COMPLETED
            detail = "next participant"
        elif action == "next" and not game.started:
            raise NotApplicable("already waiting for the next participant")
        else:
            current.end, current.status = Outcome(EXIT_OK, "aborted by the operator"), Status.ABORTED
            detail = "session aborted"
        current.runner.stop()
        return detail

    def _robot_change(self, action: str, name: str, source: str) -> asyncio.Task[str]:
        if self._robot_busy or self.spawn is None:
            raise NotApplicable("busy: the robot is being rested, woken or started")
        if (action == "rest") == self.robot.resting:
            raise NotApplicable("the robot is already resting" if action == "rest" else "the robot is awake")
        self._robot_busy = True
        task: asyncio.Task[str] = self.spawn(self._change_robot(action, name, source), f"operator-{action}")
        return task

    async def _change_robot(self, action: str, name: str, source: str) -> str:
        try:
            if action == "rest":
                await self.robot.rest()
            else:
                await self.robot.wake()
        finally:
            self._robot_busy = False
        state = RESTING if self.robot.resting else AWAKE
        self._log(name, state, source)
        return state

    def _log(self, action: str, detail: str, source: str) -> None:
        logger.info("operator (%s): %s (%s)", source, action, detail)
        current = self.sessions.current
        if current is not None:
            current.log.write("operator", current.clock.now(), action=action, detail=detail, source=source)
