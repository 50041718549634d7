"""`GET /api/status`: the installation at a glance, as JSON (README "Operator console" lists the keys).

Read from what the day, the operator and the devices already hold — nothing here talks to a device.
Per servo: online, temperature and voltage where the driver reports them (Dynamixel's status polls),
`null` where it does not (the Adelino board's hobby servos), and the board's link for Adelino. The disk's
free space and the study plan's progress are read from files: off the loop, at most every `SLOW_S`.
"""

from __future__ import annotations

import asyncio
import datetime as dt
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from avantsatie.config import Config
from avantsatie.console.camera import CameraTap
from avantsatie.day import Day
from avantsatie.devices.servos.adelino_board import AdelinoBoard
from avantsatie.devices.servos.factory import ServoDriver
from avantsatie.messages import DeviceStatus, ScreenState
from avantsatie.operator import Operator
from avantsatie.robot.controller import Controller

SLOW_S = 5.0  # how stale the disk and the plan's figures may be
GB = 1e9
OK, OFFLINE, MISSING, RESTING = "ok", "offline", "missing", "resting"


@dataclass
class FaultBook:
    """The last fault of each device and when (UTC), and how many; told by the app as they happen."""

    last: dict[str, tuple[str, str]] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)

    def record(self, device: str, reason: str) -> None:
        self.last[device] = (reason, dt.datetime.now(dt.UTC).isoformat(timespec="seconds"))
        self.counts[device] = self.counts.get(device, 0) + 1

    def of(self, device: str) -> dict[str, str] | None:
        fault = self.last.get(device)
        return None if fault is None else {"reason": fault[0], "utc": fault[1]}


@dataclass
class Sources:
    """Where the status is read from (wired by the app)."""

    config: Config
    day: Day
    operator: Operator
    device_status: Callable[[], DeviceStatus]
    screen: Callable[[], ScreenState]
    bus: Callable[[], ServoDriver | None]
    controller: Callable[[], Controller | None]
    camera: CameraTap
    faults: FaultBook
    sessions_folder: Path


class StatusReport:
    """Builds the status document; the slow figures (disk, plan) come from a worker thread, cached."""

    def __init__(self, sources: Sources) -> None:
        self.s = sources
        self._slow: dict[str, Any] = {"disk": None, "study": None}
        self._slow_at = -SLOW_S
        self._lock = asyncio.Lock()

    async def status(self) -> dict[str, Any]:
        async with self._lock:
            if time.monotonic() - self._slow_at >= SLOW_S:
                self._slow = await asyncio.to_thread(self._read_slow)
                self._slow_at = time.monotonic()
        return self.now()

    def now(self) -> dict[str, Any]:
        """The document from what is in memory (disk and study as last read)."""
        s = self.s
        return {
            "session": self._session(),
            "devices": {
                "piano": self._piano(),
                "camera": self._camera(),
                "servos": self._servos(),
            },
            "today": {
                "sessions": sum(s.day.outcomes.values()),
                "by_outcome": dict(sorted(s.day.outcomes.items())),
                "faults": s.day.faults,
                "faults_by_device": dict(sorted(s.faults.counts.items())),
            },
            "study": self._slow["study"],
            "controller": self._controller(),
            "disk": self._slow["disk"],
        }

    # ---- the parts ---------------------------------------------------------------------------
    def _session(self) -> dict[str, Any] | None:
        current = self.s.day.current
        if current is None:
            return None
        screen = self.s.screen()
        return {
            "participant": current.participant,
            "condition": current.condition.value,
            "index": current.index + 1,
            "screen": screen.kind.value,
            "level": screen.level,
            "elapsed_s": round(current.clock.now(), 1),
            "paused": current.clock.paused,
            "started": current.game.started,
            "folder": current.log.folder.name,
        }

    def _piano(self) -> dict[str, Any]:
        connected = self.s.device_status().piano_connected
        return {
            "state": OK if connected else OFFLINE,
            "backend": self.s.config.piano.backend.value,
            "last_fault": self.s.faults.of("piano"),
        }

    def _camera(self) -> dict[str, Any]:
        tap = self.s.camera
        state = MISSING if tap.getting_frames is None else OK if tap.getting_frames else OFFLINE
        fault = None if tap.last_fault is None else {"reason": tap.last_fault[0], "utc": tap.last_fault[1]}
        return {
            "state": state,
            "backend": self.s.config.camera.backend.value,
            "frames": tap.frames,
            "last_fault": fault,
        }

    def _servos(self) -> dict[str, Any]:
        s = self.s
        bus = s.bus()
        servos = s.config.servos
        resting = s.operator.robot.resting
        online = bus is not None and bool(bus.online)
        state = RESTING if resting else MISSING if bus is None else OK if online else OFFLINE
        faults = bus.faults if bus is not None else {}
        return {
            "state": state,
            "protocol": servos.protocol,
            "backend": servos.backend.value,
            "port": bus.port if bus is not None else None,
            "busy": s.operator.robot_busy,
            "last_fault": s.faults.of("servos"),
            "serious_faults": sum(f.serious for f in faults.values()),
            "joints": self._joints(bus, online),
            "board": _board(bus) if isinstance(bus, AdelinoBoard) else None,
        }

    def _joints(self, bus: ServoDriver | None, online: bool) -> list[dict[str, Any]]:
        """Per joint: online, and temperature / voltage where the driver reports them (else null)."""
        reported = {getattr(st, "servo_id", None): st for st in getattr(bus, "status", ()) or ()}
        faults = bus.faults if bus is not None else {}
        ids = bus.servo_ids if bus is not None else ()
        joints = []
        for index, joint in enumerate(self.s.config.robot.joints):
            servo_id = ids[index] if index < len(ids) else None
            st = reported.get(servo_id)
            fault = faults.get(servo_id) if servo_id is not None else None
            failing = getattr(fault, "consecutive_failures", 0) > 0
            joints.append(
                {
                    "joint": joint.name,
                    "id": servo_id,
                    "online": online and not failing,
                    "temperature_c": getattr(st, "temperature_c", None),
                    "voltage_v": getattr(st, "voltage_v", None),
                    "hardware_error": getattr(st, "hardware_error", None),
                }
            )
        return joints

    def _controller(self) -> dict[str, Any] | None:
        controller = self.s.controller()
        if controller is None:
            return None
        stats = controller.stats  # only what is shown (the full summary sorts every window)
        return {
            "rate_hz": self.s.config.robot.control_rate_hz,
            "ticks": stats.ticks,
            "missed_ticks": stats.missed,
            "jitter_p99_ms": round(stats.lateness_s.percentile_ms(99), 3),
        }

    # ---- from files, in a worker thread ----------------------------------------------------------
    def _read_slow(self) -> dict[str, Any]:
        return {"disk": self._disk(), "study": self._study()}

    def _disk(self) -> dict[str, Any]:
        folder = self.s.sessions_folder
        warn_gb = self.s.config.console.disk_warn_gb
        try:
            free_gb = shutil.disk_usage(folder).free / GB
        except OSError as err:
            return {"path": str(folder), "free_gb": None, "warn_below_gb": warn_gb, "warning": str(err)}
        warning = None
        if free_gb < warn_gb:
            warning = f"{free_gb:.1f} GB free where the sessions are written (below {warn_gb:g} GB)"
        return {
            "path": str(folder),
            "free_gb": round(free_gb, 2),
            "warn_below_gb": warn_gb,
            "warning": warning,
        }

    def _study(self) -> dict[str, Any] | None:
        plan = self.s.day.plan
        if plan is None:
            return None
        counts = plan.counts()
        return {
            "folder": str(plan.folder),
            "done": counts.done,
            "running": counts.running,
            "interrupted": counts.interrupted,
            "left": counts.left,
            "by_status": counts.by_status,
        }


def _board(bus: AdelinoBoard) -> dict[str, Any]:
    """The Adelino board's link: online, why it went offline, the watchdog, the link's fault counters."""
    last = bus.last_state
    faults = bus.faults.get(0)
    return {
        "link": OK if bus.online else OFFLINE,
        "offline_reason": getattr(bus, "offline_reason", None),
        "watchdog_tripped": bool(last.watchdog_tripped) if last is not None else None,
        "frames_sent": getattr(bus, "frames_sent", None),
        "corrupt_frames": getattr(faults, "corrupt_frames", None),
        "wrong_echoes": getattr(faults, "wrong_echoes", None),
        "keepalives": getattr(faults, "keepalives", None),
        "watchdog_trips": getattr(faults, "watchdog_trips", None),
    }
