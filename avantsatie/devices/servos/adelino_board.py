"""The real Adelino: the author's Arduino board and five hobby servos over its serial protocol.

    board = await open_servo_bus(config.servos, config.robot.joints, clock)   # protocol = "adelino"
    await board.start()                  # waits out the Uno's reset: ready on a run of fresh state frames
    await board.write_goals(angles_rad)  # one joint command per controller tick, within the calibration
    await board.close()                  # hold the last pose with the watchdog off, close the port

The same surface as the Dynamixel `ServoBus`, so the controller, the rig and the app drive either.
What differs, because hobby servos differ:

- **First contact.** Opening the port resets the Uno (DTR): ~1.8 s of silence (bootloader, the sketch's
  LED self-test), and a state frame from before the reset may still arrive right after the open. So
  the board is ready only on a run of `READY_FRAMES` state frames each within `silence_s` of the one
  before — a lone stale frame followed by the boot's silence is not one — and the link check starts
  only then: no silence alarm while it boots, nothing sent that the bootloader would swallow.
- **No position feedback.** The board's state frames (every 20 ms) echo the widths it is *commanding*.
  `present_rad` is that echo converted through the calibration: where the servos were told to be, not
  where they are. At start it is the pose the board holds (1500 µs after a reset, or our last pose).
- **The link check is the echo.** No state frame for `silence_s`, or no echo of a width we sent for
  `echo_timeout_s`, takes the robot offline — frames stopped, `on_offline(reason)` — like a bus
  failure; the game goes on. A board that went silent (a brown-out reboot) or a port that vanished (a
  pulled cable) is tried again every `servos.reconnect_s`: once it sends its run of frames it is back
  online within the session, its goals walked through the motion filter from the pose it holds (1500 µs
  after a reboot) until they meet the controller's (driver_base.py).
- **Never a watchdog snap.** From `start()` a keep-alive re-sends the last frame after `keepalive_s`
  without one, so the board's 500 ms watchdog never trips while the program runs, whatever the loop
  is doing. Going offline on a wrong echo (the board hears us), it is walked through the motion filter to
  the pose its watchdog holds (1500 µs on every joint) before the frames stop, so the watchdog takes over
  without a jump; a silent board is sent nothing (it may be rebooting: frames from the last pose would
  drag a board that restarted at 1500 µs back out of it). At a normal
  end the controller has parked the robot at rest; the last frame disables the watchdog, so the board
  keeps holding exactly that pose. Hobby servos cannot go limp: `torque_off_unconfirmed` stays empty
  because there is no torque to turn off — the servos hold until their 6 V supply is switched off.
- **The face.** With `servos.adelino.led_matrix = true` the 8 × 4 LED matrix shows one calm colour per
  expression (`show_expression`), one frame per change of face. Off by default: while the firmware shows
  the LEDs its interrupts are off (~1 ms for 32 pixels) and its UART keeps only 3 bytes, so nothing is
  sent from the LED frame's write until it has crossed the wire and been shown (`led_quiet_s`); a joint
  frame due meanwhile goes out when that window ends.
"""

from __future__ import annotations

import asyncio
import collections
import logging
import math
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import serial

from avantsatie.clock import Clock, ticks
from avantsatie.config import FilterConfig, JointConfig, ServosConfig
from avantsatie.devices.servos import adelino_protocol as ap
from avantsatie.devices.servos.adelino_calibration import JointCalibration
from avantsatie.devices.servos.adelino_protocol import CorruptFrame, FrameParser, StateFrame, Widths
from avantsatie.devices.servos.driver_base import ServoDriverBase
from avantsatie.devices.servos.serial_link import SerialLink, SimulatedPeer, connect
from avantsatie.errors import ConfigError, DeviceError
from avantsatie.robot.motion_filter import MotionFilter

logger = logging.getLogger(__name__)

DEVICE = "Adelino board"
ECHO_HISTORY = 32  # a state frame may echo any of the last this many distinct frames we sent (it lags)
HOLD_COPIES = 3  # the last frame is sent this many times: there is no acknowledgement to retry on
_GRACE_TURNS = 4  # loop turns the port's reader gets before a silence or a wrong echo is judged
PARK_TIMEOUT_S = 5.0  # game seconds for the offline park before the frames stop anyway
PARK_TOLERANCE_RAD = math.radians(0.3)
READY_FRAMES = 3  # state frames in a row, each within silence_s of the last: the board is up
WS2812_SHOW_S = ap.LED_MATRIX_PIXELS * 30e-6  # the firmware's show(): 30 µs per pixel, interrupts off
LED_MARGIN_S = 0.002  # on top of the wire and the show: the servos' detach and re-attach, the USB's jitter


def wire_s(n_bytes: int, baud: int) -> float:
    """Seconds `n_bytes` take on the wire (8N1: ten bit times each)."""
    return n_bytes * 10 / baud


def led_quiet_s(frame_bytes: int, baud: int) -> float:
    """How long after writing an LED frame nothing else may be sent: a joint frame still ahead of it on the
    wire, the LED frame itself, the show with the interrupts off, and a margin."""
    return wire_s(ap.COMMAND_SIZE + frame_bytes, baud) + WS2812_SHOW_S + LED_MARGIN_S


# A calm light per expression (RGB), dimmed by `led_brightness`.
EXPRESSION_COLOURS: dict[str, tuple[int, int, int]] = {
    "neutral": (180, 170, 150),
    "warm": (255, 140, 40),
    "cold": (60, 120, 255),
}


@dataclass(frozen=True, slots=True)
class BoardFaults:
    """What the link check counted: damaged frames, echoes that matched nothing we sent, keep-alive
    re-sends (ticks with no controller frame), state frames reporting a tripped watchdog."""

    corrupt_frames: int = 0
    wrong_echoes: int = 0
    keepalives: int = 0
    watchdog_trips: int = 0

    @property
    def serious(self) -> int:
        """The faults a technician should hear of at the end of the day (a keep-alive is routine)."""
        return self.corrupt_frames + self.wrong_echoes + self.watchdog_trips


class _BoardLink(SerialLink):
    """The port's protocol: bytes in → frame parser → the board's callback, in arrival order."""

    def __init__(self, port: str, on_frame: Callable[[StateFrame | CorruptFrame], None]) -> None:
        super().__init__(port)
        self._parser = FrameParser()
        self._on_frame = on_frame
        self._write_lock = threading.Lock()
        self.bytes_written = 0
        self.bytes_read = 0

    def data_received(self, data: bytes) -> None:
        self.bytes_read += len(data)
        for item in self._parser.feed(data):
            if isinstance(item, (StateFrame, CorruptFrame)):
                self._on_frame(item)

    def reset_parser(self) -> None:
        """Forget a half-received frame (the board restarted: what came before is not its continuation)."""
        self._parser = FrameParser()

    def send(self, data: bytes) -> bool:
        """Write now, from the loop or the keep-alive thread (one lock: frames never interleave).

        Straight to the port rather than through the transport's buffer, so a frame is on its way even
        while the event loop is busy; 14 bytes go into the kernel's buffer at once."""
        if not self.alive:
            return False
        assert self.transport is not None
        port = self.transport.serial  # type: ignore[attr-defined]
        with self._write_lock:
            try:
                written = port.write(data)
            except (OSError, serial.SerialException) as err:
                self.lost_reason = f"write failed: {err}"
                return False
        self.bytes_written += written if written is not None else len(data)
        return written is None or written == len(data)

    def send_now(self, data: bytes) -> None:
        """Write and drain synchronously (a forced exit: the process may die next)."""
        if self.transport is None or self.transport.is_closing():
            return
        try:
            port = self.transport.serial  # type: ignore[attr-defined]
            with self._write_lock:
                port.write(data)
                port.flush()
        except (OSError, serial.SerialException) as err:
            logger.error("%s: last frame not written: %s", self.port, err)


async def open_board_link(
    port: str, baud: int, on_frame: Callable[[StateFrame | CorruptFrame], None]
) -> _BoardLink:
    """Open the board's serial port.

    Raises:
        DeviceError: the port cannot be opened (named, with the baud rate).
    """
    return await connect(_BoardLink(port, on_frame), baud, DEVICE)


def board_plan(servos: ServosConfig, joints: Sequence[JointConfig]) -> tuple[JointCalibration, ...]:
    """Each joint's calibration from config.

    Raises:
        ConfigError: not five joints, or a joint without an Adelino calibration.
    """
    from avantsatie.config import AdelinoJointConfig

    if len(servos.joints) != ap.JOINTS or len(joints) != ap.JOINTS:
        raise ConfigError(
            [f"servos.joints: {len(servos.joints)} entries (expected {ap.JOINTS}: the board drives J1..J5)"]
        )
    out = []
    for index, (servo, joint) in enumerate(zip(servos.joints, joints, strict=True)):
        if not isinstance(servo, AdelinoJointConfig):
            raise ConfigError(
                [f"servos.joints[{index}]: not an Adelino calibration (expected center_pwm, …)"]
            )
        out.append(JointCalibration.from_config(joint.name, servo, servos.adelino.calibration_sides))
    return tuple(out)


class AdelinoBoard(ServoDriverBase[BoardFaults]):
    """The Adelino board on one serial port. Build it with `open_servo_bus` (protocol = "adelino")."""

    DEVICE = DEVICE

    def __init__(
        self,
        servos: ServosConfig,
        joints: Sequence[JointConfig],
        clock: Clock,
        port: str,
        *,
        peer: SimulatedPeer | None = None,
        on_offline: Callable[[str], None] | None = None,
        on_online: Callable[[str], None] | None = None,
        park_filter: FilterConfig | None = None,
        control_rate_hz: float = 50.0,
        virtual_wall: Callable[[], float] | None = None,
    ) -> None:
        plan = board_plan(servos, joints)
        super().__init__(
            clock,
            port,
            (0,),
            BoardFaults,
            min_rad=[j.min_rad for j in plan],
            max_rad=[j.max_rad for j in plan],
            motion_filter=park_filter,
            control_rate_hz=control_rate_hz,
            reconnect_s=servos.reconnect_s,
            on_offline=on_offline,
            on_online=on_online,
        )
        self.joints = plan
        self.baud = servos.baud
        self.servo_ids = tuple(range(1, ap.JOINTS + 1))  # the board's channels J1..J5
        self._peer = peer  # the simulated board, when the factory started one
        self.torque_off_unconfirmed: tuple[int, ...] = ()  # hobby servos have no torque to turn off
        self.goal_rad: tuple[float, ...] = ()
        self.frames_sent = 0
        self.led_frames_sent = 0
        self.deferred_frames = 0  # joint frames held back until an LED show was over
        self.last_state: StateFrame | None = None
        self._config = servos.adelino
        # Real time: the wall clock the stall guards compare the clock with, and a keep-alive thread for a
        # blocked loop. In virtual time (`virtual_wall`: the loop's own time) nothing stalls, so neither.
        self._wall = virtual_wall or time.monotonic
        self._keepalive_on_thread = virtual_wall is None
        self._park_filter = park_filter or FilterConfig()
        self._period_s = 1.0 / control_rate_hz
        self._link: _BoardLink | None = None
        self._sent: collections.deque[Widths] = collections.deque(maxlen=ECHO_HISTORY)
        self._widths: Widths | None = None  # the last widths sent
        self._last_send_wall = -math.inf
        self._last_send_clock = -math.inf
        # the last frame sent, shared with the keep-alive thread; re-entrant so that the thread decides
        # and re-sends under one hold (a frame the loop sends meanwhile is never overtaken by a stale one)
        self._state_lock = threading.RLock()
        self._stop_keepalive = threading.Event()
        self._keepalive_thread: threading.Thread | None = None
        self._last_state_clock = -math.inf
        self._last_state_wall = -math.inf
        self._last_echo_clock = -math.inf
        self._last_echo_wall = -math.inf
        self._run = 0  # state frames in a row, each within silence_s of the one before
        self._ready = asyncio.Event()
        self._quiet_until_clock = -math.inf  # an LED show is on its way or on: send nothing before
        self._deferred: Widths | None = None
        self._after_show: asyncio.Task[None] | None = None
        self._supervisor: asyncio.Task[None] | None = None
        self._parking: asyncio.Task[None] | None = None
        self._started = False
        self._expression: str | None = None
        self._heard_at_offline = True  # False when the board went silent (it is sent nothing then)

    @property
    def peer(self) -> SimulatedPeer | None:
        return self._peer

    def attach(self, link: _BoardLink) -> None:
        """The open port (`open_board_link(port, baud, board.receive)`); the factory does this."""
        self._link = link
        self._reset_ready()

    def _reset_ready(self) -> None:
        self._run = 0
        self._ready.clear()

    # --- public state ----------------------------------------------------------------------------

    @property
    def present_rad(self) -> tuple[float, ...]:
        """The pose the board is *commanding* (its echo, through the calibration) — hobby servos report
        no position, so this is where they were told to be, which they reach within a few tenths of a second.
        """
        if self.last_state is None:
            raise RuntimeError("the board's pose is not known yet (call start() first)")
        return tuple(j.to_rad(w) for j, w in zip(self.joints, self.last_state.widths_us, strict=True))

    @property
    def ready(self) -> bool:
        """Whether the board has sent its run of fresh state frames (it is up, not booting)."""
        return self._ready.is_set()

    # --- incoming --------------------------------------------------------------------------------

    def receive(self, item: StateFrame | CorruptFrame) -> None:
        """A frame from the board (the link calls this, in arrival order)."""
        if isinstance(item, CorruptFrame):
            self._count(0, corrupt_frames=1)
            logger.debug("%s: damaged frame dropped: %s", self.port, item.reason)
            return
        gap_s = self._elapsed(self._last_state_clock, self._last_state_wall)
        self._run = self._run + 1 if gap_s <= self._config.silence_s else 1
        previous = self.last_state
        self.last_state = item
        self._last_state_clock = self._clock.now()
        self._last_state_wall = self._wall()
        if self._run >= READY_FRAMES:
            self._ready.set()
        if item.watchdog_tripped and (previous is None or not previous.watchdog_tripped) and self.online:
            self._count(0, watchdog_trips=1)
            logger.warning(
                "%s: the board's watchdog tripped (no frame for 500 ms): joints at 1500 µs", self.port
            )
        if not self._sent or item.widths_us in self._sent:
            self._last_echo_clock = self._last_state_clock
            self._last_echo_wall = self._last_state_wall
        elif self.online:
            self._count(0, wrong_echoes=1)

    # --- start-up --------------------------------------------------------------------------------

    async def _wait_ready(self, timeout_s: float | None) -> bool:
        """Until the run of fresh frames (True), or `timeout_s` of clock *and* wall time (False)."""
        began_clock, began_wall = self._clock.now(), self._wall()
        while not self._ready.is_set():
            if self._closed or self._link is None or not self._link.alive:
                return False
            if timeout_s is not None and self._elapsed(began_clock, began_wall) > timeout_s:
                return False
            await self._clock.sleep(ap.STATE_PERIOD_S)
        return True

    async def start(self) -> None:
        """Wait out the reset (a run of fresh state frames), take the board's pose, start the keep-alive and
        the link check.

        Raises:
            DeviceError: no run of state frames within `start_timeout_s` (nothing was sent, nothing moved).
        """
        if self._started:
            raise RuntimeError("the Adelino board is already started")
        self._started = True
        timeout_s = self._config.start_timeout_s
        if not await self._wait_ready(timeout_s):
            heard = "a stale state frame at most" if self.last_state is not None else "nothing"
            raise DeviceError(
                DEVICE,
                f"no state frame from the board on {self.port} at {self.baud} baud within {timeout_s:.1f} s"
                f" (heard {heard}); check the USB cable, that the author's firmware is flashed (state frames"
                " BB 02 every 20 ms) and that no other program holds the port",
            )
        self._take_over()
        self.online = True
        self._supervisor = asyncio.create_task(self._supervise(), name="adelino-link")
        assert self.last_state is not None
        logger.info(
            "Adelino board on %s at %d baud: online, holding %s µs",
            self.port,
            self.baud,
            self.last_state.widths_us,
        )

    def _take_over(self) -> None:
        """The board is up: hold what it holds, and from now on a frame at least every keepalive_s."""
        assert self.last_state is not None
        self._last_echo_clock, self._last_echo_wall = self._clock.now(), self._wall()
        self._sent.clear()
        self._expression = None  # a restarted board shows nothing: the next face is sent
        self.goal_rad = self.present_rad
        widths = tuple(min(ap.PULSE_MAX_US, max(ap.PULSE_MIN_US, w)) for w in self.last_state.widths_us)
        self._send_widths(widths)
        self._stop_keepalive = threading.Event()
        if self._keepalive_on_thread:
            self._keepalive_thread = threading.Thread(
                target=self._keepalive, args=(self._stop_keepalive,), name="adelino-keepalive", daemon=True
            )
            self._keepalive_thread.start()

    # --- commands --------------------------------------------------------------------------------

    def widths_for(self, angles_rad: Sequence[float]) -> Widths:
        """The five widths for five joint angles (clamped to each joint's calibrated range)."""
        if len(angles_rad) != len(self.joints):
            raise ValueError(f"{len(angles_rad)} goal angles (expected {len(self.joints)}, one per joint)")
        return tuple(j.to_pulse_us(a) for j, a in zip(self.joints, angles_rad, strict=True))

    def _quiet(self) -> bool:
        """Whether an LED frame is on the wire or being shown (the firmware would lose what we send); on the
        clock, as the (simulated) board counts its wire's time — for the real board the clock is the wall."""
        return self._clock.now() < self._quiet_until_clock

    def _send_widths(self, widths: Widths, *, disable_watchdog: bool = False, copies: int = 1) -> bool:
        assert self._link is not None
        frame = ap.joint_command(widths, disable_watchdog=disable_watchdog)
        with self._state_lock:
            if self._quiet() and not disable_watchdog:
                self._deferred = widths  # the show's end sends it (`_send_after_show`)
                self.deferred_frames += 1
                return True
            self._deferred = None
            if not self._link.send(frame * copies):
                return False
            self._widths = widths
            if not self._sent or self._sent[-1] != widths:  # a robot at rest repeats one frame: the
                self._sent.append(widths)  # history keeps distinct ones, so a late echo still matches
            self._last_send_wall = self._wall()
            self._last_send_clock = self._clock.now()
            self.frames_sent += copies
        return True

    def _keepalive(self, stop: threading.Event) -> None:
        """The keep-alive thread: re-send the last frame after `keepalive_s` (clock time) without one.

        A thread, not a task: whatever blocks the event loop (start-up work, a long solve holding the loop)
        must not starve the board's 500 ms watchdog into snapping every joint to 1500 µs."""
        gap_s = self._config.keepalive_s / self._clock.speed  # wall seconds
        while not stop.wait(gap_s / 4):
            with self._state_lock:
                widths, last = self._widths, self._last_send_wall
                if widths is None or self._wall() - last < gap_s or self._quiet():
                    continue
                if not self.online or not self._send_widths(widths):
                    return
                self._count(0, keepalives=1)

    async def write_goals(self, angles_rad: Sequence[float]) -> tuple[float, ...]:
        """One joint command with every goal, clamped to the calibration; returns the angles commanded.

        After a come-back the goals go through the rejoin filter from the pose the board held. Never raises
        on a link fault (a lost port takes the robot offline); sends nothing while offline.

        Raises:
            ValueError: wrong number of angles, or a NaN/infinite angle (a bug upstream).
        """
        widths = self.widths_for(angles_rad)
        if not self.online:
            return tuple(j.to_rad(w) for j, w in zip(self.joints, widths, strict=True))
        widths = self.widths_for(self._through_rejoin(angles_rad))
        commanded = tuple(j.to_rad(w) for j, w in zip(self.joints, widths, strict=True))
        if not self._send_widths(widths):
            await self._go_offline(f"serial port {self.port} is not usable ({self._lost_reason()})")
            return commanded
        self.goal_rad = commanded
        return commanded

    async def write_widths(self, widths_us: Sequence[int]) -> Widths:
        """Raw pulse widths, bypassing the calibration (the calibration tool jogs with these); only the
        firmware's 500–2500 µs is kept. Returns what was sent; sends nothing while offline."""
        widths = tuple(min(ap.PULSE_MAX_US, max(ap.PULSE_MIN_US, int(w))) for w in widths_us)
        if len(widths) != ap.JOINTS:
            raise ValueError(f"{len(widths)} widths (expected {ap.JOINTS}, J1..J5)")
        if self.online and not self._send_widths(widths):
            await self._go_offline(f"serial port {self.port} is not usable ({self._lost_reason()})")
        return widths

    def show_expression(self, expression: str) -> None:
        """A calm colour for the expression on the face's LED matrix, if it is enabled: one frame per change
        of face, and nothing else sent until the board has shown it."""
        if not self._config.led_matrix or not self.online or expression == self._expression:
            return
        colour = EXPRESSION_COLOURS.get(expression)
        if colour is None or self._link is None:
            return
        frame = ap.led_command([colour] * ap.LED_MATRIX_PIXELS, brightness=self._config.led_brightness)
        quiet_s = led_quiet_s(len(frame), self.baud)
        with self._state_lock:
            if self._quiet() or not self._link.send(frame):
                return  # the next change of face (or this one, next turn) tries again
            self._expression = expression
            self.led_frames_sent += 1
            self._quiet_until_clock = self._clock.now() + quiet_s
        if self._after_show is None or self._after_show.done():
            self._after_show = asyncio.create_task(self._send_after_show(), name="adelino-after-show")

    async def _send_after_show(self) -> None:
        """When the show is over: the joint frame that was due meanwhile, if one was."""
        while self._quiet():
            await self._clock.sleep_until(self._quiet_until_clock)
        with self._state_lock:
            deferred = self._deferred
        if deferred is not None and self.online:
            self._send_widths(deferred)

    async def run_face_light(self, expression: Callable[[], str], rate_hz: float = 5.0) -> None:
        """Follow the expression on the LED matrix until closed (while offline, nothing is sent; a board
        that comes back is shown its face again); returns at once when it is disabled."""
        if not self._config.led_matrix:
            return
        async for _tick in ticks(self._clock, 1.0 / rate_hz):
            if self._closed:
                return
            self.show_expression(expression())

    def _lost_reason(self) -> str:
        return (self._link.lost_reason if self._link is not None else None) or "closed"

    # --- the link check --------------------------------------------------------------------------

    def _elapsed(self, clock_t: float, wall_t: float) -> float:
        """Seconds since an event, as the shorter of clock and wall time: a sped-up simulation or a stalled
        loop alone never reads as a silent board."""
        return min(self._clock.now() - clock_t, self._wall() - wall_t)

    async def _supervise(self) -> None:
        """Per board period: re-send the last frame if none went out lately; check silence and echo."""
        config = self._config
        last_wall = self._wall()
        async for _tick in ticks(self._clock, ap.STATE_PERIOD_S):
            if not self.online or self._closed:
                return
            if self._link is None or not self._link.alive:
                await self._go_offline(f"serial port {self.port} is not usable ({self._lost_reason()})")
                return
            # the keep-alive on the clock (the thread's is on the wall: a blocked loop; this one: any clock)
            if (
                self._widths is not None
                and self._clock.now() - self._last_send_clock >= config.keepalive_s
                and not self._quiet()
            ):
                self._count(0, keepalives=1)
                self._send_widths(self._widths)
            wall = self._wall()
            stalled, last_wall = wall - last_wall > config.silence_s / 2, wall
            if stalled:
                continue  # the loop itself stalled: what the port read meanwhile is not processed yet
            for _ in range(_GRACE_TURNS):  # let the port's reader run before judging the board
                await asyncio.sleep(0)
            if self._wall() - wall > config.silence_s / 2:
                continue  # stalled while the reader ran (another thread held the GIL): judge next tick
            silent = self._elapsed(self._last_state_clock, self._last_state_wall)
            if silent > config.silence_s:
                self._heard_at_offline = False
                await self._go_offline(f"the board is silent: no state frame for {silent * 1000:.0f} ms")
                return
            if self._widths is not None and self._elapsed(self._last_echo_clock, self._last_echo_wall) > (
                config.echo_timeout_s
            ):
                echo = self.last_state.widths_us if self.last_state is not None else ()
                await self._go_offline(
                    f"the board's echo is wrong: it reports {list(echo)} µs, we sent {list(self._widths)} µs",
                    recoverable=False,
                )
                return

    async def _watch(self) -> None:
        """The link check runs from `start()` (so it also covers start-up) and from each come-back."""
        if self._supervisor is None:
            self._supervisor = asyncio.create_task(self._supervise(), name="adelino-link")
        await asyncio.shield(self._supervisor)
        self._supervisor = None

    async def check(self) -> dict[int, str]:
        """Between sessions: a fresh state frame within `silence_s` answers for every channel (hobby servos
        report nothing of their own: the board's echo is all there is); otherwise every channel, with why."""
        if not self.online or self._link is None or not self._link.alive:
            reason = self.offline_reason or f"serial port {self.port} is not usable"
            return dict.fromkeys(self.servo_ids, reason)
        heard = self._last_state_clock
        waited = 0.0
        step_s = ap.STATE_PERIOD_S / 2
        while self._last_state_clock <= heard and waited <= self._config.silence_s:
            await self._clock.sleep(step_s)
            waited += step_s
        if self._last_state_clock <= heard:
            return dict.fromkeys(
                self.servo_ids, f"the board sent no state frame for {self._config.silence_s * 1000:.0f} ms"
            )
        return {}

    async def _make_safe(self, reason: str) -> None:
        """Stop the frames; a board that hears us (it echoes, wrongly) is first walked to the watchdog's pose.

        A silent board is sent nothing: it may be in its bootloader after a brown-out, and frames from the
        last pose would drag a board that restarted at 1500 µs back out of it."""
        self._stop_keepalive.set()  # the park below sends its own frames, then none
        self._reset_ready()  # a come-back needs a fresh run of frames
        heard, self._heard_at_offline = self._heard_at_offline, True
        if self._link is not None and self._link.alive and self._widths is not None and heard:
            logger.error("%s: parking at the watchdog's pose (1500 µs), then no more frames", self.port)
            self._parking = asyncio.create_task(self._park_at_neutral(), name="adelino-park")
        else:
            logger.error("%s: no more frames until the board answers again", self.port)

    async def _come_back(self) -> tuple[float, ...] | None:
        """Until the board is up again: the port re-opened when it vanished (the open resets the Uno), then
        its run of fresh frames; the pose it holds then."""
        if self._parking is not None:
            await asyncio.gather(self._parking, return_exceptions=True)
        while not self._closed:
            if self._link is None or not self._link.alive:
                try:
                    link = await open_board_link(self.port, self.baud, self.receive)
                except DeviceError as err:
                    logger.debug("%s: %s", self.port, err)
                    await self._clock.sleep(self._reconnect_s)
                    continue
                if self._link is not None:
                    await self._link.close(timeout_s=1.0)
                self.attach(link)
                logger.info("%s: the port is back; waiting for the board to boot", self.port)
            if await self._wait_ready(None) and not self._closed:
                self._take_over()
                return self.present_rad
            await self._clock.sleep(self._reconnect_s)
        return None

    async def _park_at_neutral(self) -> None:
        """Through the motion filter from the last widths sent to 1500 µs everywhere; then silence, so the
        watchdog takes over at the pose the joints are already in."""
        assert self._widths is not None
        start = [j.to_rad(w) for j, w in zip(self.joints, self._widths, strict=True)]
        neutral = [j.to_rad(ap.PULSE_NEUTRAL_US) for j in self.joints]
        motion = MotionFilter.from_config(
            self._park_filter,
            [j.min_rad for j in self.joints],
            [j.max_rad for j in self.joints],
            1.0 / self._period_s,
            start,
        )
        began = self._clock.now()
        async for tick in ticks(self._clock, self._period_s):
            if self.online:
                return  # back already: the rejoin takes it from here
            for _ in range(tick.skipped + 1):
                angles = motion.step(neutral)
            widths = self.widths_for([float(a) for a in angles])
            if motion.at_rest_on(neutral, PARK_TOLERANCE_RAD):
                widths = (ap.PULSE_NEUTRAL_US,) * ap.JOINTS
            if not self._send_widths(widths):
                return
            if widths == (ap.PULSE_NEUTRAL_US,) * ap.JOINTS:
                logger.info("%s: parked at 1500 µs; the board's watchdog holds it from here", self.port)
                return
            if self._clock.now() - began > PARK_TIMEOUT_S:
                logger.warning(
                    "%s: not parked after %.1f s; stopping the frames anyway", self.port, PARK_TIMEOUT_S
                )
                return

    # --- the end ---------------------------------------------------------------------------------

    def torque_off_now(self) -> tuple[int, ...]:
        """Last resort for a forced exit: hold the last pose with the watchdog off, written synchronously,
        so the board neither snaps to 1500 µs nor waits for frames that will not come. Hobby servos confirm
        nothing: the channels not confirmed are none when the frame was written, all when it could not be."""
        if self._closed or self._link is None or self._widths is None:
            return ()
        self.online = False  # no frame after this one may re-enable the watchdog
        self._recoverable = False
        self._stop_keepalive.set()
        if self._supervisor is not None:
            self._supervisor.cancel()
        try:
            self._link.send_now(ap.joint_command(self._widths, disable_watchdog=True) * HOLD_COPIES)
        except OSError as err:
            logger.error("%s: the hold frame could not be written: %s", self.port, err)
            self.torque_off_unconfirmed = self.servo_ids
        return self.torque_off_unconfirmed

    def _serial_link(self) -> SerialLink | None:
        return self._link

    async def _end_safely(self, was_online: bool) -> None:
        """Online: the last frame holds the pose the controller parked at with the watchdog disabled (the
        board keeps it until power off). Offline: the park towards 1500 µs finishes first (bounded)."""
        self._stop_keepalive.set()
        if self._keepalive_thread is not None:
            self._keepalive_thread.join(timeout=1.0)
        for task in (self._supervisor, self._after_show):
            if task is not None:
                task.cancel()
        if self._parking is not None and not self._parking.done():
            budget_s = PARK_TIMEOUT_S / self._clock.speed + 1.0
            try:
                await asyncio.wait_for(asyncio.shield(self._parking), budget_s)
            except TimeoutError:
                self._parking.cancel()
        elif was_online and self._widths is not None and self._link is not None and self._link.alive:
            # written and drained at once: closing the port must not drop the frame that matters most
            self._link.send_now(ap.joint_command(self._widths, disable_watchdog=True) * HOLD_COPIES)
            self.frames_sent += HOLD_COPIES
            logger.info(
                "%s: the board holds %s µs with its watchdog off until the servo supply is switched off",
                self.port,
                list(self._widths),
            )
