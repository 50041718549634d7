"""The simulated Adelino board on a pty: the real `AdelinoBoard` driver talks to it over serial.

A twin of the author's firmware (docs/adelino.md, Sources), not a mock, and no kinder than the board on the
day it is plugged in. It parses frames as the sketch does (`FirmwareParser`: no acknowledgement, a bad
checksum dropped silently, and no rewind, so a frame that lost bytes swallows the start of the next one),
clamps every width to 500–2500 µs, echoes the commanded widths in a state frame every 20 ms, and runs the
500 ms watchdog that sends every joint to 1500 µs unless the last command disabled it. Each hobby servo
slews towards its pulse at its datasheet speed (HK15338 0.21 s/60°, HK15298B 0.16, HK15328A 0.20, HK15138
0.17, HK15178 0.09), the usual 2000 µs per 180° of travel. The LED matrix keeps its 32 pixels and counts
each `show`. First contact, as measured on the author's firmware (`[servos.adelino.sim]`, docs/adelino.md):

- **Reset on open.** Opening the port resets the Uno (DTR; on the pty, the flush pyserial does at open):
  `boot_s` (1.82 s) of silence — bootloader, then the setup's LED self-test — during which every byte
  sent is lost to the bootloader; then the sketch holds 1500 µs on every joint.
- **A stale frame.** The state frame sent before the reset still sits in the USB-serial chip and reaches
  the driver right after the open, once it has flushed its input.
- **LEDs off the interrupts.** While the matrix is shown (30 µs per pixel) the UART keeps only
  `uart_buffer_bytes` (3); the rest of what arrives meanwhile is lost, on the wire's timing (115200 baud:
  86.8 µs per byte, a chunk's bytes back to back after the ones before).
- **Reboot** (`reboot()`: a brown-out when the servo supply sags) and **the cable** (`unplug()`, `plug()`:
  the port's stable name vanishes and comes back; the USB-powered Uno boots again).

It runs like a device of its own, on a thread with its own event loop (in virtual time, on the
program's loop): a stall of the program's loop delays the driver, never the board. Time is the injected
Clock (a sped-up world runs a sped-up board; a ManualClock freezes it). Its counters and state may be read,
and its faults injected, from any thread. Other faults on demand: `silent` (no state frames), `deaf`
(commands ignored), `wrong_echo` (the state frames report other widths). Not modelled: load, gravity, the
servos' dead band, the pulses that detaching a servo mid-pulse stretches (docs/adelino.md).
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import logging
import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from avantsatie.clock import Clock, MonotonicClock, ticks
from avantsatie.config import AdelinoTwinConfig
from avantsatie.devices.servos import adelino_protocol as ap
from avantsatie.devices.servos.adelino_calibration import JointCalibration
from avantsatie.devices.servos.adelino_protocol import JointCommand, LedCommand
from avantsatie.devices.servos.pty_peer import PtyPeer

logger = logging.getLogger(__name__)

HK_SECONDS_PER_60_DEG = (0.21, 0.16, 0.20, 0.17, 0.09)  # J1..J5 (docs/adelino.md, Sources)
US_PER_DEG = 2000.0 / 180.0  # a hobby servo's 500–2500 µs over 180°
WRONG_ECHO_OFFSET_US = 37
CLOSE_TIMEOUT_S = 1.0  # wall seconds close() waits for the board's thread to stop
BYTE_S = 10 / ap.BAUD  # 8N1: ten bit times per byte on the wire
WS2812_PIXEL_S = 24 * 1.25e-6  # 24 bits of 1.25 µs per pixel, interrupts off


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
    watchdog: bool = False  # True when the watchdog (or a reset) set these widths


class FirmwareParser:
    """The sketch's parser, byte by byte: wait for `AA`, read the type, then the frame's bytes, check the XOR.

    Unlike the driver's `FrameParser` it never rewinds: a frame that lost bytes on the way is completed
    with the first bytes of the next frame, fails its checksum, and the hunt for `AA` resumes after it —
    so the frame after a damaged one is lost too, as on the board."""

    def __init__(self) -> None:
        self._buffer = bytearray()
        self.skipped_bytes = 0
        self.corrupt_frames = 0

    def reset(self) -> None:
        self._buffer.clear()

    def feed(self, byte: int) -> JointCommand | LedCommand | None:
        buffer = self._buffer
        if not buffer:
            if byte == ap.SYNC_COMMAND:
                buffer.append(byte)
            else:
                self.skipped_bytes += 1
            return None
        buffer.append(byte)
        if len(buffer) == 2 and byte not in (ap.TYPE_JOINTS, ap.TYPE_LED):
            self.skipped_bytes += 2
            buffer.clear()
            return None
        size = ap.COMMAND_SIZE if buffer[1] == ap.TYPE_JOINTS else None
        if buffer[1] == ap.TYPE_LED and len(buffer) >= ap.LED_HEADER_SIZE:
            count = buffer[5]
            if count > ap.LED_MATRIX_PIXELS:
                self.skipped_bytes += len(buffer)
                buffer.clear()
                return None
            size = ap.LED_HEADER_SIZE + 3 * count + 1
        if size is None or len(buffer) < size:
            return None
        raw = bytes(buffer)
        buffer.clear()
        if ap.checksum(raw[:-1]) != raw[-1]:
            self.corrupt_frames += 1
            return None
        frame = ap.parse_frame(raw)
        assert isinstance(frame, (JointCommand, LedCommand))
        return frame


class SimAdelinoBoard:
    """The board's firmware and its five servos, served on a pty; `port_name` is the port to open.

    Public faults (callable from any thread): `reboot()`, `unplug()`, `plug()`, and the flags `silent`,
    `deaf`, `wrong_echo`. `start_widths` is the pose the board holds before the program opens the port
    (with `reset_on_open`, the open's reset then sends every joint to 1500 µs)."""

    def __init__(
        self,
        calibrations: Sequence[JointCalibration],
        clock: Clock,
        *,
        start_widths: Sequence[int] | None = None,
        seconds_per_60_deg: Sequence[float] = HK_SECONDS_PER_60_DEG,
        twin: AdelinoTwinConfig | None = None,
        goal_log_size: int = 200_000,
    ) -> None:
        self.joints = tuple(calibrations)
        self.twin = twin or AdelinoTwinConfig()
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
        self.stale_frames = 0  # sent right after an open, from before its reset
        self.boots = 0  # resets: the port's opens, reboots, power coming back
        self.bytes_received = 0
        self.bytes_lost_to_boot = 0
        self.bytes_lost_to_leds = 0
        self.silent = False
        self.deaf = False
        self.wrong_echo = False
        self.powered = True
        self.goal_log: collections.deque[BoardGoalFrame] = collections.deque(maxlen=goal_log_size)
        self._parser = FirmwareParser()
        self._last_command_s = clock.now()
        self._t_s = clock.now()
        self._boot_until = -math.inf  # clock time the sketch starts after a reset
        self._wire_free_s = -math.inf  # when the last byte received came off the wire
        self._irq_off_until = -math.inf  # the LED show's end
        self._held_bytes = 0  # bytes the UART kept during the show
        self._lock = threading.RLock()  # the firmware's state: its own thread, and tests reading it
        self.pty = PtyPeer("the simulated board", self.receive, on_open=self._port_opened)
        self._firmware: asyncio.Task[None] | None = None
        self._thread: threading.Thread | None = None  # with its own loop, where `_stop` ends it
        self._loop: asyncio.AbstractEventLoop | None = None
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

    @property
    def booting(self) -> bool:
        """Whether the board is in its bootloader or its setup (silent, deaf)."""
        with self._lock:
            return self._clock.now() < self._boot_until

    def start(self) -> None:
        """Open the pty pair and run the firmware on a thread of its own, with its own event loop; on a
        virtual clock (any but the real `MonotonicClock`: a test's ManualClock, a day's loop time), on the
        running loop.

        Its own thread makes it a separate device, like the board's own processor: however long the
        program's loop stalls, the twin reads its port and judges its watchdog on time (they share only
        the GIL). In virtual time nothing stalls (the world moves only when the loop moves it), and one
        loop keeps every step in the same order, run after run."""
        if self.pty.is_open:
            return
        self.pty.open()
        if isinstance(self._clock, MonotonicClock):
            loop = asyncio.new_event_loop()
            self._loop = loop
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

    def _on_board_thread(self, action: Callable[[], None]) -> None:
        """Run `action` where the pty is served (the board's thread, or here in virtual time), and wait."""
        loop = self._loop
        if self._thread is None or loop is None or threading.current_thread() is self._thread:
            action()
            return
        done = threading.Event()

        def run() -> None:
            try:
                action()
            finally:
                done.set()

        with contextlib.suppress(RuntimeError):
            loop.call_soon_threadsafe(run)
            done.wait(CLOSE_TIMEOUT_S)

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

    # --- faults on demand ------------------------------------------------------------------------

    def reboot(self) -> None:
        """Reboot now (a brown-out: the servo supply sagged): silent for `boot_s`, then 1500 µs everywhere."""
        with self._lock:
            self._reset("rebooted (brown-out)")

    def unplug(self) -> None:
        """Pull the USB cable: the port vanishes (the driver's port fails, its name is gone) and the Uno,
        powered by USB, stops; the servos hold where they are, unpowered pulses."""
        with self._lock:
            self.powered = False
        self._on_board_thread(self.pty.unplug)
        logger.info("simulated board: USB cable pulled")

    def plug(self) -> None:
        """Plug the cable back in: the port is there again under the same name, the Uno boots."""
        self._on_board_thread(self.pty.plug)
        with self._lock:
            self.powered = True
            self._reset("powered up")
        logger.info("simulated board: USB cable plugged in")

    def _port_opened(self) -> None:
        """The driver opened the port: a frame from before may still arrive, then (DTR) the Uno resets."""
        with self._lock:
            self.pty.bytes_sent = self.bytes_received = 0  # this open's bytes (the open flushed the rest)
            stale = None
            if self.twin.stale_frame and self.powered and not self.silent and not self.booting:
                stale = self.state()
                self.stale_frames += 1
            if self.twin.reset_on_open:
                self._reset("port opened (DTR reset)")
        if stale is not None:
            self.pty.send(stale)

    def _reset(self, why: str) -> None:  # under the lock
        now = self._clock.now()
        self._slew()
        self.boots += 1
        self._boot_until = now + self.twin.boot_s
        self._last_command_s = self._boot_until  # the sketch's watchdog counts from its start
        self.target_us = [ap.PULSE_NEUTRAL_US] * ap.JOINTS  # where setup() attaches every servo
        self.watchdog_disabled = False
        self.watchdog_tripped = False
        self.status_led = False
        self.pixels = [(0, 0, 0)] * ap.LED_MATRIX_PIXELS
        self.brightness = 0
        self._parser.reset()
        self._irq_off_until = -math.inf
        logger.info("simulated board: %s; silent for %.2f s", why, self.twin.boot_s)
        self._log(watchdog=True)

    # --- the firmware ----------------------------------------------------------------------------

    def receive(self, data: bytes) -> None:
        """Bytes from the PC, through the UART: whole valid frames are obeyed, anything else is dropped.

        Each byte comes off the wire one byte time after the one before it (a chunk's bytes back to back,
        after those of the last chunk). In the bootloader every byte is lost; while an LED show has the
        interrupts off, the UART keeps `uart_buffer_bytes` and loses the rest. The servos catch up first;
        the watchdog is judged only by the firmware's own loop, each period after reading what the port
        holds: bytes the PC wrote before then reached a real board in time."""
        with self._lock:
            self._slew()
            t = max(self._clock.now(), self._wire_free_s)
            self.bytes_received += len(data)
            for byte in data:
                t += BYTE_S
                if not self.powered or t < self._boot_until:
                    self.bytes_lost_to_boot += 1
                    continue
                if t < self._irq_off_until:
                    if self._held_bytes >= self.twin.uart_buffer_bytes:
                        self.bytes_lost_to_leds += 1
                        continue
                    self._held_bytes += 1
                frame = self._parser.feed(byte)
                if frame is None or self.deaf:
                    continue
                if isinstance(frame, JointCommand):
                    self._command(frame)
                else:
                    for i, pixel in enumerate(frame.rgb):
                        self.pixels[frame.offset + i] = pixel
                    if frame.show:
                        self.brightness = frame.brightness
                        self.led_shows += 1
                        self._irq_off_until = t + WS2812_PIXEL_S * ap.LED_MATRIX_PIXELS
                        self._held_bytes = 0
            self._wire_free_s = t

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
        start = max(self._t_s, self._boot_until) if self.powered else now  # no pulses: nothing drives
        dt = max(0.0, now - start)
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
                if not self.powered or self.booting:
                    continue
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
