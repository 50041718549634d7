"""The session directory: events.jsonl written line by line, summary.json at the end (◆).

Each event reaches the kernel in `write()` itself (one `os.write` to an append-only descriptor:
microseconds, no disk wait), so a SIGKILL right after `write()` returns loses nothing. Making it
durable (fsync: milliseconds to tens of milliseconds on an SD card) is left to a writer thread
fed by a queue, off the event loop; one fsync covers every line written since the last.

A full disk never leaves a torn line: a write cut short is truncated back to the last whole event and
raised as `DiskFull`; the events after it cannot be kept and are counted in `dropped`. summary.json is
replaced whole (`avantsatie.files.write_atomic`): a kill or a full disk leaves the old file or none.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import json
import logging
import os
import queue
import re
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from avantsatie.errors import AvantSatieError, DiskFull, is_disk_full
from avantsatie.files import write_atomic
from avantsatie.game.measures import LevelMeasures

logger = logging.getLogger(__name__)

_SAFE = re.compile(r"[^A-Za-z0-9_.-]+")
_STOP = -1  # the writer thread's sentinel: sync what is left, then end


class SessionFileError(AvantSatieError, ValueError):
    """A session file is malformed; the message is `FILE: line N: what (expected …)`."""


def session_dir_name(participant: str, condition: str, when: dt.datetime) -> str:
    """`20261213-142501_P07_erik`: sortable, and safe whatever the participant id holds."""
    return f"{when:%Y%m%d-%H%M%S}_{_SAFE.sub('-', participant) or 'anon'}_{condition}"


class SessionLog:
    """Owns one session folder. Every event is one JSON line, handed to the kernel as it happens
    (a session killed with SIGKILL keeps every event written so far) and fsync'd by a writer thread
    (so the loop never waits for the disk)."""

    def __init__(
        self,
        folder: Path,
        participant: str,
        condition: str,
        seed: int | None,
        digest: str,
        *,
        durable: bool = True,
    ) -> None:
        self.folder = folder
        self.participant = participant
        self.condition = condition
        self.seed = seed
        self.digest = digest
        self.started = dt.datetime.now(dt.UTC)
        folder.mkdir(parents=True, exist_ok=False)
        flags = os.O_WRONLY | os.O_CREAT | os.O_APPEND | getattr(os, "O_CLOEXEC", 0)
        self._fd: int | None = os.open(folder / "events.jsonl", flags, 0o644)
        self.count = 0  # events written (in the kernel: they survive a kill of the process)
        self.size = 0  # bytes of events.jsonl: whole lines only
        self.full: DiskFull | None = None  # the disk filled up: the events after it are dropped
        self.dropped = 0  # events not written because the disk was full
        self.synced = 0  # events fsync'd (on the disk: they survive a power cut)
        self._pending: queue.SimpleQueue[int] = queue.SimpleQueue()  # event counts to sync up to
        self._failure: OSError | None = None  # the writer thread's fsync error, raised on the loop
        # A simulated session (virtual time) has no crash to survive: `durable=False` skips the fsyncs.
        self._writer: threading.Thread | None = None
        if durable:
            self._writer = threading.Thread(
                target=self._sync_forever, name=f"session-sync {folder.name}", daemon=True
            )
            self._writer.start()

    @classmethod
    def create(
        cls,
        root: Path,
        participant: str,
        condition: str,
        seed: int | None,
        digest: str,
        *,
        durable: bool = True,
    ) -> SessionLog:
        """A new folder under `root`, never reusing an existing one."""
        now = dt.datetime.now()
        base = session_dir_name(participant, condition, now)
        folder, n = root / base, 1
        while folder.exists():
            n += 1
            folder = root / f"{base}-{n}"
        return cls(folder, participant, condition, seed, digest, durable=durable)

    def write(self, type_: str, t: float, **fields: Any) -> None:
        """Append one event (`t` game seconds since start, `type`, fields); its fsync follows off the loop.

        Raises:
            ValueError: the session is closed.
            DiskFull: the disk is full (raised once; the events after it are dropped and counted).
            OSError: writing failed, or an earlier sync did (card pulled).
        """
        if self._fd is None:
            raise ValueError(f"session {self.folder} is closed")
        if self.full is not None:
            self.dropped += 1
            return
        self._raise_failure()
        record = {"t": round(t, 6), "type": type_, **fields}
        line = (json.dumps(record, ensure_ascii=False, default=str) + "\n").encode("utf-8")
        try:
            _write_all(self._fd, line)
        except OSError as err:
            with contextlib.suppress(OSError):  # never a torn line: the file ends at the last whole event
                os.ftruncate(self._fd, self.size)
            if not is_disk_full(err):
                raise
            self.full = DiskFull(self.folder.parent)
            self.dropped += 1
            logger.info("%s: events.jsonl: the disk is full after %d events", self.folder, self.count)
            raise self.full from None
        self.size += len(line)
        self.count += 1
        if self._writer is not None:
            self._pending.put(self.count)

    def _sync_forever(self) -> None:
        """The writer thread: fsync whenever lines are waiting, one fsync for all of them."""
        fd = self._fd
        assert fd is not None
        while True:
            upto = self._pending.get()
            stop = upto == _STOP
            while not self._pending.empty():  # everything written meanwhile rides on the same fsync
                more = self._pending.get_nowait()
                stop = stop or more == _STOP
                upto = max(upto, more)
            if self._failure is None:
                try:
                    os.fsync(fd)
                    self.synced = max(self.synced, upto)
                except OSError as err:
                    self._failure = err
            if stop:
                return

    def _raise_failure(self) -> None:
        if self._failure is not None:
            err, self._failure = self._failure, None
            if is_disk_full(err):
                self.full = DiskFull(self.folder.parent)
                raise self.full
            raise OSError(err.errno, f"session {self.folder}: syncing events.jsonl failed: {err.strerror}")

    def write_summary(self, levels: Sequence[LevelMeasures], completed: bool, **extra: Any) -> Path:
        """summary.json, replaced whole: participant, condition, seed, config digest, the measures per level.

        Raises:
            DiskFull: the disk is full (summary.json is then as it was, or absent).
        """
        summary = {
            "participant": self.participant,
            "condition": self.condition,
            "seed": self.seed,
            "config_digest": self.digest,
            "started_utc": self.started.isoformat(timespec="seconds"),
            "completed": completed,
            "levels": [m.as_dict() for m in levels],
            **extra,
        }
        path = self.folder / "summary.json"
        try:
            text = json.dumps(summary, indent=2, ensure_ascii=False, default=str) + "\n"
            write_atomic(path, text, durable=self._writer is not None)
        except OSError as err:
            if not is_disk_full(err):
                raise
            self.full = DiskFull(self.folder.parent)
            raise self.full from None
        return path

    def close(self) -> None:
        """Wait for the last sync and close the file. Idempotent.

        Raises:
            OSError: the last sync failed (the events are written, maybe not on the disk).
        """
        if self._fd is None:
            return
        if self._writer is not None:
            self._pending.put(_STOP)
            self._writer.join()
        os.close(self._fd)
        self._fd = None
        self._raise_failure()


def _write_all(fd: int, data: bytes) -> None:
    """One os.write, normally; a short write (a full disk, a signal) is finished, never left torn."""
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]


def read_events(folder: Path) -> list[dict[str, Any]]:
    """Every event of a session, in order.

    A torn final line (no newline at its end: the process was killed mid-write, or the power went
    before the sync) is skipped with a warning on this module's logger. A malformed line anywhere
    else is not a kill's doing: it raises.

    Raises:
        SessionFileError: a line before the last is not a JSON object, `FILE: line N: …`.
    """
    path = folder / "events.jsonl"
    with open(path, "rb") as f:
        lines = f.read().split(b"\n")
    # After the last newline comes "" (a whole file) or the torn tail of a line.
    tail, body = lines[-1], lines[:-1]
    events = [_parse_event(path, number, line) for number, line in enumerate(body, start=1)]
    if tail.strip(b"\x00 \t\r"):  # power cuts leave zero bytes after the last sync
        try:
            events.append(_parse_event(path, len(body) + 1, tail))
        except SessionFileError:
            logger.warning(
                "%s: line %d: torn last line skipped (a write cut short by a kill or a power cut): %r",
                path, len(body) + 1, tail[:60],
            )  # fmt: skip
    return events


def _parse_event(path: Path, number: int, line: bytes) -> dict[str, Any]:
    expected = 'expected one JSON object per line, e.g. {"t": 1.5, "type": "guess", …}'
    try:
        event = json.loads(line.decode("utf-8"))
    except UnicodeDecodeError:
        raise SessionFileError(f"{path}: line {number}: not UTF-8 text ({expected})") from None
    except json.JSONDecodeError as err:
        raise SessionFileError(f"{path}: line {number}: not JSON: {err.msg} ({expected})") from None
    if not isinstance(event, dict):
        raise SessionFileError(
            f"{path}: line {number}: a JSON {type(event).__name__}, not an object ({expected})"
        )
    return event
