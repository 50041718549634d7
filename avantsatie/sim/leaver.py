"""`--autoplay leaver`: a simulated visitor who steps on the D, tries a few guesses and walks away.

It plays as the trial-and-error player does (it wraps one), counts its guesses, then walks out of
the play area to a point beside the robot, outside the camera's view, and stays gone: the game's
abandon timer ends the session, as it would for a person who left.
"""

from __future__ import annotations

import asyncio
import contextlib
import math

from avantsatie.clock import Clock
from avantsatie.messages import HeadPose, ScreenKind, ScreenState, Vec3
from avantsatie.sim.player import STEP_S, HintLearner, PlayerState, SimPlayer

EXIT_ANGLE_RAD = math.radians(80)  # off the robot's forward axis: beyond any webcam's field of view
EXIT_DISTANCE_M = 5.0


def exit_point(side: int) -> Vec3:
    """Where the leaver goes: to the robot's left (side > 0) or right, almost level with it."""
    x = math.copysign(EXIT_DISTANCE_M * math.sin(EXIT_ANGLE_RAD), side)
    return (x, 0.0, EXIT_DISTANCE_M * math.cos(EXIT_ANGLE_RAD))


class Leaver:
    """Plays with `player` until it has made `guesses` guesses, then leaves through `exit_m`."""

    def __init__(self, player: SimPlayer, clock: Clock, guesses: int, exit_m: Vec3) -> None:
        if guesses < 1:
            raise ValueError(f"guesses is {guesses} (expected at least 1)")
        self.player = player
        self.clock = clock
        self.guesses = guesses
        self.exit_m = exit_m
        self.left = False

    @property
    def state(self) -> PlayerState:
        return self.player.state

    @property
    def reads_robot(self) -> bool:
        """Whether the wrapped player reads the robot's body (while it stays)."""
        return self.player.reads_robot

    @property
    def learner(self) -> HintLearner:
        return self.player.learner

    @property
    def steps(self) -> int:
        return self.player.steps

    def head_pose(self) -> HeadPose:
        """The wrapped player's head (where it walks, it looks)."""
        return self.player.head_pose()

    def _guessed(self, first_guess_step: int | None) -> int:
        return 0 if first_guess_step is None else self.player.steps - first_guess_step

    async def run(self) -> None:
        screen: ScreenState = self.player.screen()
        play = asyncio.ensure_future(self.player.run())
        first_guess_step: int | None = None
        try:
            while self._guessed(first_guess_step) < self.guesses:
                if play.done():
                    play.result()  # the player's failure is the leaver's
                    return
                screen = self.player.screen()
                if first_guess_step is None and screen.kind is ScreenKind.GUESSING:
                    first_guess_step = self.player.steps
                await self.clock.sleep(STEP_S)
            # The last guess's key is still held: leave once it is released, as the player walks on.
            while not self.player.state.walking and not play.done():
                await self.clock.sleep(STEP_S / 4)
        finally:
            play.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await play
        await self.player.walk_to(self.exit_m)
        self.left = True
        while True:  # gone: the session waits for nobody
            await self.clock.sleep(1.0)
