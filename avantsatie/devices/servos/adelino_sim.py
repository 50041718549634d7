"""The simulated Adelino board on a pty: the real `AdelinoBoard` driver talks to it over serial.

A twin of the author's firmware (docs/adelino.md, Sources), not a mock: it parses the same frames
(resynchronising, dropping bad checksums silently, no acknowledgement), clamps every width to 500–2500 µs,
echoes the commanded widths in a state frame every 20 ms, and runs the 500 ms watchdog that sends every
joint to 1500 µs unless the last command disabled it. Each hobby servo slews towards its pulse at its
datasheet speed (HK15338 0.21 s/60°, HK15298B 0.16, HK15328A 0.20, HK15138 0.17, HK15178 0.09), the
usual 2000 µs per 180° of travel. The LED matrix keeps its 32 pixels and counts each `show`.

It runs like a device of its own, on a thread with its own event loop (in virtual time, on the
program's loop): a stall of the program's loop delays the driver, never the board. Time is the injected
Clock (a sped-up world runs a sped-up board; a ManualClock freezes it). Its counters and state may be read
from any thread.
Faults on demand: `silent` (no state frames), `deaf` (commands ignored), `wrong_echo` (the state frames
report other widths). Not modelled: the Uno's reset when the port opens (the board starts holding
`start_widths`), load, gravity and the servos' dead band.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import logging
import threading
from collections.abc import Sequence
from dataclasses import dataclass

from avantsatie.clock import Clock, ManualClock, ticks
from avantsatie.devices.servos import adelino_protocol as ap
from avantsatie.devices.servos.adelino_calibration import JointCalibration
from avantsatie.devices.servos.adelino_protocol import FrameParser, JointCommand, LedCommand
from avantsatie.devices.servos.pty_peer import PtyPeer

logger = logging.getLogger(__name__)

HK_SECONDS_PER_60_DEG = (0.21, 0.16, 0.20, 0.17, 0.09)  # J1..J5 (docs/adelino.md, Sources)
US_PER_DEG = 2000.0 / 180.0  # a hobby servo's 500–2500 µs over 180°
WRONG_ECHO_OFFSET_US = 37
CLOSE_TIMEOUT_S = 1.0  # wall seconds close() waits for the board's thread to stop


def servo_speed_us_s(seconds_per_60_deg: float) -> float:
    return 60.0 / seconds_per_60_deg * US_PER_DEG


def _resolve(future: asyncio.Future[None]) -> None:
    if not future.done():
        future.set_result(None)


@dataclass(frozen=True, slots=True)
class BoardGoalFrame:
    """What the board commanded after a change (the same columns as the Dynamixel twin's goal log)."""

    t_s: float
    widths_us: ap.Widths
    goal_rad: tuple[float, ...]
    torque_on: tuple[bool, ...]
    watchdog: bool = False  # True when the watchdog set these widths


class SimAdelinoBoard:
    """The board's firmware and its five servos, served on a pty; `port_name` is the port to open."""

    def __init__(
        self,
        calibrations: Sequence[JointCalibration],
        clock: Clock,
        *,
        start_widths: Sequence[int] | None = None,
        seconds_per_60_deg: Sequence[float] = HK_SECONDS_PER_60_DEG,
        goal_log_size: int = 200_000,
    ) -> None:
        self.joints = tuple(calibrations)
        self._clock = clock
        widths = tuple(start_widths) if start_widths is not None else (ap.PULSE_NEUTRAL_US,) * ap.JOINTS
        self.target_us: list[int] = list(widths)
        self.position_us: list[float] = [float(w) for w in widths]
        self.speed_us_s = tuple(servo_speed_us_s(s) for s in seconds_per_60_deg)
        self.watchdog_disabled = False
        self.watchdog_tripped = False
        self.status_led = False
        self.pixels: list[ap.Rgb] = [(0, 0, 0)] * ap.LED_MATRIX_PIXELS
        self.brightness = 0
        self.led_shows = 0
        self.commands = 0
        self.watchdog_trips = 0
        self.state_frames = 0
        self.silent = False
        self.deaf = False
        self.wrong_echo = False
        self.goal_log: collections.deque[BoardGoalFrame] = collections.deque(maxlen=goal_log_size)
        self._parser = FrameParser()
        self._last_command_s = clock.now()
        self._t_s = clock.now()
        self._lock = threading.RLock()  # the firmware's state: its own thread, and tests reading it
        self.pty = PtyPeer("the simulated board", self.receive)
        self._firmware: asyncio.Task[None] | None = None
        self._thread: threading.Thread | None = None  # with its own loop, where `_stop` ends it
        self._stop: asyncio.Future[None] | None = None
        self._log()

    # --- the board's own thread and its pty ------------------------------------------------------

    @property
    def port_name(self) -> str:
        return self.pty.port_name

    @property
    def parse_stats(self) -> tuple[int, int]:
        """(garbage bytes skipped, frames with a bad checksum) since start."""
        return self._parser.skipped_bytes, self._parser.corrupt_frames

    def start(self) -> None:
        """Open the pty pair and run the firmware on a thread of its own, with its own event loop; on a
        virtual clock (a ManualClock), on the running loop.

        Its own thread makes it a separate device, like the board's own processor: however long the
        program's loop stalls, the twin reads its port and judges its watchdog on time (they share only
        the GIL). In virtual time nothing stalls (the world moves only when the loop moves it), and one
        loop keeps every step in the same order, run after run."""
        if self.pty.is_open:
            return
        self.pty.open()
        if not isinstance(self._clock, ManualClock):
            loop = asyncio.new_event_loop()
            self._stop = loop.create_future()
            self._thread = threading.Thread(
                target=self._run, args=(loop,), name="sim-adelino-board", daemon=True
            )
            self._thread.start()
        else:
            self._begin(asyncio.get_running_loop())
        logger.info("simulated Adelino board on %s", self.port_name)

    def close(self) -> None:
        """Stop the firmware and close both ends of the pty (a thread within CLOSE_TIMEOUT_S); idempotent."""
        thread, stop = self._thread, self._stop
        if thread is None or stop is None:
            self._end()
            return
        self._thread = self._stop = None
        with contextlib.suppress(RuntimeError):  # its loop has ended already
            stop.get_loop().call_soon_threadsafe(_resolve, stop)
        thread.join(CLOSE_TIMEOUT_S)
        if thread.is_alive():
            logger.warning("simulated board: its thread did not stop within %.1f s", CLOSE_TIMEOUT_S)

    def _begin(self, loop: asyncio.AbstractEventLoop) -> None:
        self.pty.serve(loop)
        self._firmware = loop.create_task(self._firmware_loop(), name="sim-adelino-board")

    def _end(self) -> None:
        """On the serving loop's thread: stop the firmware, obey the last bytes, close the pty."""
        if self._firmware is not None:
            self._firmware.cancel()
            self._firmware = None
        if self.pty.is_open:
            self.pty.read_now()  # the last bytes the PC wrote before closing still reach the firmware
            self.pty.close()

    def _run(self, loop: asyncio.AbstractEventLoop) -> None:
        try:
            loop.run_until_complete(self._serve())
        finally:
            loop.close()

    async def _serve(self) -> None:
        assert self._stop is not None
        firmware: asyncio.Task[None] | None = None
        try:
            self._begin(asyncio.get_running_loop())
            firmware = self._firmware
            await self._stop
        finally:
            self._end()
            if firmware is not None:
                with contextlib.suppress(asyncio.CancelledError):
                    await firmware

    # --- the firmware ----------------------------------------------------------------------------

    def receive(self, data: bytes) -> None:
        """Bytes from the PC: whole valid frames are obeyed; anything else is dropped without a word.

        The servos catch up first; the watchdog is judged only by the firmware's own loop, each period after
        reading what the port holds: bytes the PC wrote before then reached a real board in time, so they
        count as in time here, however late this thread got to run."""
        with self._lock:
            self._slew()
            for frame in self._parser.feed(data):
                if self.deaf:
                    continue
                if isinstance(frame, JointCommand):
                    self._command(frame)
                elif isinstance(frame, LedCommand):
                    for i, pixel in enumerate(frame.rgb):
                        self.pixels[frame.offset + i] = pixel
                    if frame.show:
                        self.brightness = frame.brightness
                        self.led_shows += 1

    def _command(self, frame: JointCommand) -> None:
        self.commands += 1
        widths = [min(ap.PULSE_MAX_US, max(ap.PULSE_MIN_US, w)) for w in frame.widths_us]
        changed = widths != self.target_us or self.watchdog_tripped
        self.target_us = widths
        self.status_led = frame.status_led
        self.watchdog_disabled = frame.disable_watchdog
        self.watchdog_tripped = False
        self._last_command_s = self._clock.now()
        if changed:
            self._log()

    def _slew(self) -> None:
        now = self._clock.now()
        dt = max(0.0, now - self._t_s)
        self._t_s = now
        for i, target in enumerate(self.target_us):
            step = self.speed_us_s[i] * dt
            x = self.position_us[i]
            self.position_us[i] = min(target, x + step) if target > x else max(target, x - step)

    def advance(self) -> None:
        """Servos slew to now; the watchdog fires if no command came for 500 ms."""
        with self._lock:
            self._slew()
            now = self._clock.now()
            quiet = now - self._last_command_s
            if not self.watchdog_disabled and not self.watchdog_tripped and quiet > ap.WATCHDOG_S:
                self.watchdog_tripped = True
                self.watchdog_trips += 1
                self.target_us = [ap.PULSE_NEUTRAL_US] * ap.JOINTS
                logger.info("simulated board: watchdog tripped after %.0f ms without a command", quiet * 1000)
                self._log(watchdog=True)

    def state(self) -> bytes:
        """This period's state frame: the commanded widths and the status bits."""
        widths = self.target_us
        if self.wrong_echo:
            widths = [min(ap.PULSE_MAX_US, w + WRONG_ECHO_OFFSET_US) for w in widths]
        status = ap.STATUS_WATCHDOG_TRIPPED if self.watchdog_tripped else 0
        return ap.state_frame(widths, status)

    async def _firmware_loop(self) -> None:
        async for _tick in ticks(self._clock, ap.STATE_PERIOD_S):
            self.pty.read_now()  # what reached the port by now is obeyed before the watchdog is judged
            with self._lock:
                self.advance()
                if self.silent:
                    continue
                self.state_frames += 1
                frame = self.state()
            self.pty.send(frame)

    def present_rad(self) -> tuple[float, ...]:
        """Where the servo shafts are now, as joint angles through the calibration (for tests)."""
        with self._lock:
            self.advance()
            return tuple(j.to_rad(p) for j, p in zip(self.joints, self.position_us, strict=True))

    def _log(self, watchdog: bool = False) -> None:  # under the lock
        widths = tuple(self.target_us)
        self.goal_log.append(
            BoardGoalFrame(
                self._clock.now(),
                widths,
                tuple(j.to_rad(w) for j, w in zip(self.joints, widths, strict=True)),
                (True,) * ap.JOINTS,
                watchdog,
            )
        )
