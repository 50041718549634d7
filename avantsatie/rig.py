"""The robot side of the installation: servo bus, controller and face tracking, started and stopped
in order, with the robot safe on every exit path.

Start: open the bus (real, or simulated servos on a pty driven by the same bus code) → ping, check
models, torque on → the controller starts from the servos' present positions and moves to rest
through the motion filter → only then is the rig ready for the game. Stop: the controller parks the
robot at rest through the filter (if the bus still works), then torque off for every servo, ports
closed. `shutdown()` is idempotent and bounded in time.
"""

from __future__ import annotations

import asyncio
import collections
import logging
import math
from collections.abc import Callable, Coroutine
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from avantsatie.clock import Clock
from avantsatie.config import Condition, Config
from avantsatie.devices.camera.factory import open_camera_source
from avantsatie.devices.camera.feed import CameraFeed, FrameFanout
from avantsatie.devices.camera.tracker import run_face_tracking
from avantsatie.devices.servos.adelino_board import AdelinoBoard
from avantsatie.devices.servos.factory import ServoDriver, open_servo_bus
from avantsatie.devices.servos.goal_log import GoalLog
from avantsatie.latest import Latest
from avantsatie.messages import FaceTarget, HeadPose, NoteEvent, RobotIntent, Vec3
from avantsatie.robot.controller import Controller
from avantsatie.robot.player_estimate import PlayerEstimate

logger = logging.getLogger(__name__)

PARK_TIMEOUT_S = 5.0  # game seconds to reach rest at shutdown before torque goes off anyway


class RobotRig:
    """Owns the servo bus, the controller and the camera; `tasks()` are run by the app's TaskGroup."""

    def __init__(
        self,
        config: Config,
        condition: Condition,
        clock: Clock,
        intent: Callable[[], RobotIntent],
        head_pose: Callable[[], HeadPose | None],
        *,
        servo_port: str | None = None,
        on_offline: Callable[[str], None] | None = None,
        on_online: Callable[[str], None] | None = None,
        on_camera: Callable[[bool, str], None] | None = None,
        seed: int = 0,
    ) -> None:
        self.config = config
        self.condition = condition
        self.clock = clock
        self.intent = intent
        self.head_pose = head_pose
        self.servo_port = servo_port
        self.on_offline = on_offline
        self.on_online = on_online  # the device came back within the session (both servo drivers)
        self.on_camera = on_camera  # the webcam delivers frames, or stopped (connected, detail)
        self.seed = seed
        self.frames = FrameFanout()  # who sees the camera's frames: the console's view, the recorder
        self.face: Latest[FaceTarget | None] = Latest(None)  # the face tracker's latest, as it came
        self.player = PlayerEstimate.from_config(config)  # … fused with the piano: what the gaze follows
        self.bus: ServoDriver | None = None
        self.controller: Controller | None = None
        self.parked = False
        self.goals = GoalLog(clock.now, len(config.robot.joints))  # servo_goals.csv: the app sets its clock
        self._executor = ThreadPoolExecutor(1, "posture-solve")
        self._shutdown_done = False

    @property
    def joint_angles_rad(self) -> tuple[float, ...]:
        """The latest joint commands (the robot view draws them)."""
        if self.controller is None:
            return tuple(math.radians(a) for a in self.config.robot.rest_deg)
        return tuple(float(a) for a in self.controller.output_rad)

    @property
    def gaze_target_m(self) -> Vec3 | None:
        """Where the robot is looking (the point of the current gaze target), for the robot view."""
        if self.controller is None:
            return None
        return self.controller.gaze.aim.point_m

    async def start(self) -> None:
        """Bus up, robot to rest. Raises DeviceError (nothing has moved then) when a servo is missing."""
        self.bus = await open_servo_bus(
            self.config.servos,
            self.config.robot.joints,
            self.clock,
            port=self.servo_port,
            on_offline=self.on_offline,
            on_online=self.on_online,
            park_filter=self.config.robot.filter,
            control_rate_hz=self.config.robot.control_rate_hz,
        )
        await self.bus.start()
        assert self.bus is not None
        self.controller = Controller.for_condition(
            self.config,
            self.condition,
            self.goals.sink(self.bus),
            self.clock,
            self.intent,
            self.player_target,
            initial_rad=self.bus.present_rad,
            executor=self._executor,
            on_fault=self._controller_fault,
            park_timeout_s=PARK_TIMEOUT_S,
        )
        await self.controller.park(timeout_s=PARK_TIMEOUT_S)  # from wherever the servos were, to rest

    async def _controller_fault(self, reason: str) -> None:
        """The controller parked because the solver kept failing: offline like a bus failure (torque off,
        `on_offline` → "robot offline" on screen and in the session); the game goes on."""
        if self.bus is not None:
            await self.bus.take_offline(reason)

    def tasks(self) -> list[tuple[Coroutine[Any, Any, None], str]]:
        """The long-lived coroutines: controller, servo status polls, the camera's capture, face tracking."""
        assert self.bus is not None and self.controller is not None, "start() first"
        source = open_camera_source(
            self.config.camera, head_pose=self.head_pose, speed=self.clock.speed, seed=self.seed
        )
        feed = CameraFeed(source, self.clock, self.config.camera.fps, self.frames)
        tasks = [
            (self.controller.run(), "controller"),
            (self.bus.run_status_polls(), "servo-status"),
            (feed.run(), "camera-capture"),
            (
                run_face_tracking(
                    self.config.camera, feed, self.clock, self.face_seen, self.player.motion, self.on_camera
                ),
                "face-tracking",
            ),
        ]
        if isinstance(self.bus, AdelinoBoard):  # the face's LED matrix, when enabled
            tasks.append((self.bus.run_face_light(lambda: self.intent().expression.value), "face-light"))
        return tasks

    # ---- between sessions and on the operator's word (all day in one process) ----------------
    def set_condition(self, condition: Condition) -> None:
        """The next session's condition: the controller swaps its posture synthesizer (built here,
        before the session starts, so a bad EBPS table stops it up front)."""
        if condition is self.condition:
            return
        from avantsatie.robot.synthesis import make_synthesizer

        synthesizer = make_synthesizer(condition, self.config)
        self.condition = condition
        if self.controller is not None:
            self.controller.synthesizer = synthesizer

    def robot_tasks(self) -> list[tuple[Coroutine[Any, Any, None], str]]:
        """The controller and the servo status polls (restarted after `wake()`)."""
        assert self.bus is not None and self.controller is not None, "start() first"
        return [(self.controller.run(), "controller"), (self.bus.run_status_polls(), "servo-status")]

    async def recheck(self) -> dict[str, Any]:
        """Check every servo (between sessions): what answered, what did not and why, and whether the robot
        is online."""
        bus = self.bus
        if bus is None or not bus.online:
            return {"online": False, "answered": []}
        missing = await bus.check()
        answered = [i for i in bus.servo_ids if i not in missing]
        return {
            "online": bus.online and not missing,
            "answered": answered,
            "missing": {str(i): why for i, why in missing.items()},
        }

    async def rest_torque_off(self) -> None:
        """Operator: park at rest through the filter, then torque off and close the bus."""
        await self._park()
        if self.bus is not None:
            await self.bus.close()
            self._log_torque_off()

    async def _park(self) -> None:
        """Rest pose through the filter if the bus works, within the park's time (and 1 s more)."""
        if self.controller is None or self.bus is None or not self.bus.online:
            return
        budget_s = PARK_TIMEOUT_S / self.clock.speed + 1.0
        try:
            self.parked = await asyncio.wait_for(self.controller.park(PARK_TIMEOUT_S), budget_s)
        except TimeoutError:
            logger.warning("robot: parking took longer than %.1f s; torque off where it is", budget_s)

    async def wake(self) -> None:
        """Operator: the bus again (ping, torque on) and a new controller from where the joints are."""
        await self.start()

    def face_seen(self, target: FaceTarget) -> None:
        """The face tracker's output (every frame): kept as it came, and fed to the player estimate."""
        self.face.set(target)
        self.player.face(target)

    def note_heard(self, event: NoteEvent) -> None:
        """A key of the floor piano (from the piano task): the player stands on it."""
        self.player.note(event)

    def player_target(self) -> FaceTarget | None:
        """What the controller follows when it face-tracks: the fused, predicted player, read per tick."""
        return self.player.at(self.clock.now())

    async def shutdown(self) -> None:
        """Park at rest through the filter if the bus works, then torque off; bounded; idempotent."""
        if self._shutdown_done:
            return
        self._shutdown_done = True
        try:
            await self._park()
        finally:
            if self.bus is not None:
                await self.bus.close()
                self._log_torque_off()
            self._executor.shutdown(wait=False, cancel_futures=True)

    def emergency_stop(self) -> tuple[int, ...]:
        """Torque off at once, synchronously and bounded (a forced exit has no time to park); the servo ids
        that did not confirm it."""
        return self.bus.torque_off_now() if self.bus is not None else ()

    def _log_torque_off(self) -> None:
        assert self.bus is not None
        unconfirmed = set(self.bus.torque_off_unconfirmed)
        self.goals.torque_off([i in unconfirmed for i in self.bus.servo_ids])

    def write_goals(self, path: Path) -> int:
        """`servo_goals.csv`: every joint command of the session so far (`goals.start` began it). The
        simulated servos' own record of the same frames (kept for tests) is dropped: not kept all day."""
        twin_log = getattr(self.bus.peer, "goal_log", None) if self.bus is not None else None
        if isinstance(twin_log, collections.deque):
            twin_log.clear()
        return self.goals.write(path, [j.name for j in self.config.robot.joints])
