"""The study plan: `DIR/assignment.csv` (`participant,condition,status`, ◆), one row per participant.
A plan made with `--video-consent` has a fourth column, `video` (yes / no / unasked: only `yes` is filmed).

Conditions are balanced in shuffled blocks (each block holds every condition once, in a seeded random
order), so any prefix of the plan is as balanced as it can be. A row goes `unused → running` before its
game starts and `running → completed | abandoned | aborted | failed | interrupted | not_started`
after. A row is never handed out twice, kills included:

- every change is a read-modify-write under an exclusive `flock` on `DIR/assignment.lock`, so two
  processes never take the same row;
- the file is replaced atomically and durably (temp file, fsync, rename, fsync the folder), so a crash
  leaves the old plan or the new one, never half of one;
- the process running a row holds a lock on `DIR/claims/<participant>.lock` until it marks the outcome.
  The kernel drops that lock when the process dies, even by SIGKILL, so a `running` row whose claim is
  free belongs to a dead process: it is `interrupted` (and is written so on the next take).

`reopen` is the only way back to `unused`.
"""

from __future__ import annotations

import contextlib
import csv
import enum
import fcntl
import io
import os
import random
from collections.abc import Iterator, Sequence
from collections.abc import Set as AbstractSet
from dataclasses import dataclass, replace
from pathlib import Path
from typing import IO

from avantsatie.config import Condition
from avantsatie.errors import ConfigError
from avantsatie.files import write_atomic

PLAN_FILE = "assignment.csv"
LOCK_FILE = "assignment.lock"
CLAIMS_DIR = "claims"
HEADER = ("participant", "condition", "status")
CONSENT_COLUMN = "video"


class Status(enum.StrEnum):
    UNUSED = "unused"
    RUNNING = "running"
    COMPLETED = "completed"
    ABANDONED = "abandoned"
    ABORTED = "aborted"
    FAILED = "failed"
    INTERRUPTED = "interrupted"
    NOT_STARTED = "not_started"  # taken, but the run stopped before anyone stepped on the start key


class Consent(enum.StrEnum):
    """A participant's answer to being filmed (`study consent`); only `yes` is recorded."""

    YES = "yes"
    NO = "no"
    UNASKED = "unasked"


DONE = frozenset({Status.COMPLETED, Status.ABANDONED, Status.ABORTED, Status.FAILED})


@dataclass(frozen=True, slots=True)
class Row:
    participant: str
    condition: Condition
    status: Status = Status.UNUSED
    video: Consent | None = None  # None: the plan does not ask (no `video` column)

    @property
    def video_consent(self) -> bool | None:
        """Whether this participant may be filmed; None when the plan does not ask."""
        return None if self.video is None else self.video is Consent.YES


class PlanExhausted(Exception):
    """Every row of the plan has been handed out."""


# ---- pure ----------------------------------------------------------------------------------------
def participant_ids(n: int) -> list[str]:
    """P001 … P057: zero-padded so that they sort in order (at least 3 digits)."""
    width = max(3, len(str(n)))
    return [f"P{i:0{width}d}" for i in range(1, n + 1)]


def balanced_conditions(n: int, conditions: Sequence[Condition], seed: int | None) -> list[Condition]:
    """`n` conditions in shuffled blocks: each block is every condition once, in a seeded random order."""
    if not conditions:
        raise ValueError("no conditions (expected at least one of erik, ebps, control)")
    if len(set(conditions)) != len(conditions):
        raise ValueError(f"conditions {[c.value for c in conditions]} repeat one (expected each once)")
    rng = random.Random(seed)
    out: list[Condition] = []
    while len(out) < n:
        block = list(conditions)
        rng.shuffle(block)
        out.extend(block)
    return out[:n]


def new_plan(
    n: int, conditions: Sequence[Condition], seed: int | None, video_consent: bool = False
) -> list[Row]:
    if n < 1:
        raise ValueError(f"{n} participants (expected at least 1)")
    video = Consent.UNASKED if video_consent else None
    return [
        Row(p, c, video=video)
        for p, c in zip(participant_ids(n), balanced_conditions(n, conditions, seed), strict=True)
    ]


def format_plan(rows: Sequence[Row]) -> str:
    buf = io.StringIO()
    out = csv.writer(buf, lineterminator="\n")
    asks = any(row.video is not None for row in rows)
    out.writerow((*HEADER, CONSENT_COLUMN) if asks else HEADER)
    for row in rows:
        cells = (row.participant, row.condition.value, row.status.value)
        out.writerow((*cells, (row.video or Consent.UNASKED).value) if asks else cells)
    return buf.getvalue()


def parse_plan(text: str, source: Path) -> list[Row]:
    """The rows of an assignment.csv, or ConfigError with one `FILE: line N: problem (expected …)` each."""
    problems: list[str] = []
    lines = list(csv.reader(io.StringIO(text)))
    header = tuple(c.strip() for c in lines[0]) if lines else ()
    if header not in (HEADER, (*HEADER, CONSENT_COLUMN)):
        got = ",".join(lines[0]) if lines else "an empty file"
        raise ConfigError(
            [
                f"{source}: line 1: header is {got!r}"
                f" (expected {','.join(HEADER)}, optionally ,{CONSENT_COLUMN})"
            ]
        )
    rows: list[Row] = []
    seen: set[str] = set()
    for number, cells in enumerate(lines[1:], start=2):
        if not cells or all(not c.strip() for c in cells):
            continue
        if len(cells) != len(header):
            problems.append(f"{source}: line {number}: {len(cells)} fields (expected {','.join(header)})")
            continue
        participant, condition, status = (c.strip() for c in cells[:3])
        video: Consent | None = None
        if len(cells) == 4:
            try:
                video = Consent(cells[3].strip())
            except ValueError:
                problems.append(
                    f"{source}: line {number}: video {cells[3].strip()!r} (expected yes, no or unasked)"
                )
                continue
        if not participant or participant in seen:
            what = "an empty participant id" if not participant else f"participant {participant!r} again"
            problems.append(f"{source}: line {number}: {what} (expected a unique id)")
            continue
        seen.add(participant)
        try:
            rows.append(Row(participant, Condition(condition), Status(status), video))
        except ValueError:
            bad = "condition" if condition not in {c.value for c in Condition} else "status"
            allowed = Condition if bad == "condition" else Status
            problems.append(
                f"{source}: line {number}: {bad} {condition if bad == 'condition' else status!r}"
                f" (expected one of {', '.join(v.value for v in allowed)})"
            )
    if problems:
        raise ConfigError(problems)
    return rows


def next_unused(rows: Sequence[Row]) -> int | None:
    """Index of the first unused row, in plan order."""
    return next((i for i, r in enumerate(rows) if r.status is Status.UNUSED), None)


@dataclass(frozen=True, slots=True)
class Counts:
    done: int
    running: int
    interrupted: int
    left: int
    by_status: dict[str, int]


def count(rows: Sequence[Row], live: AbstractSet[str] = frozenset()) -> Counts:
    """What is done, running (claimed by a live process: `live`), interrupted and left."""
    by: dict[str, int] = {s.value: 0 for s in Status}
    running = interrupted = 0
    for row in rows:
        status = row.status
        if status is Status.RUNNING and row.participant not in live:
            status = Status.INTERRUPTED
        by[status.value] += 1
        running += status is Status.RUNNING
        interrupted += status is Status.INTERRUPTED
    done = sum(by[s.value] for s in DONE)
    return Counts(done, running, interrupted, by[Status.UNUSED.value], by)


# ---- files (replaced whole: avantsatie.files.write_atomic) ---------------------------------------
class StudyPlan:
    """One study folder. Every method that changes the plan takes the folder's lock for its duration."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.path = folder / PLAN_FILE
        self._claim: IO[str] | None = None

    @classmethod
    def create(
        cls,
        folder: Path,
        n: int,
        conditions: Sequence[Condition],
        seed: int | None,
        video_consent: bool = False,
    ) -> StudyPlan:
        """A new plan; refuses to overwrite one (a study's assignment is not regenerated by accident)."""
        plan = cls(folder)
        if plan.path.exists():
            raise ConfigError([f"{plan.path}: already exists (expected a new study folder)"])
        folder.mkdir(parents=True, exist_ok=True)
        rows = new_plan(n, conditions, seed, video_consent)
        with plan._locked():
            if plan.path.exists():
                raise ConfigError([f"{plan.path}: already exists (expected a new study folder)"])
            write_atomic(plan.path, format_plan(rows))
        return plan

    @classmethod
    def open(cls, folder: Path) -> StudyPlan:
        plan = cls(folder)
        if not plan.path.is_file():
            raise ConfigError(
                [f"{plan.path}: no such file (expected a study made by `avantsatie study new {folder}`)"]
            )
        plan.rows()  # a bad file is reported now, before anything moves
        return plan

    @property
    def name(self) -> str:
        return self.folder.resolve().name

    def rows(self) -> list[Row]:
        return parse_plan(self.path.read_text(encoding="utf-8"), self.path)

    @contextlib.contextmanager
    def _locked(self) -> Iterator[None]:
        with open(self.folder / LOCK_FILE, "a", encoding="utf-8") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(lock, fcntl.LOCK_UN)

    def _claim_path(self, participant: str) -> Path:
        return self.folder / CLAIMS_DIR / f"{participant}.lock"

    def live_claims(self) -> set[str]:
        """Participants whose claim lock a live process holds (this one's own included)."""
        live: set[str] = set()
        claims = self.folder / CLAIMS_DIR
        if not claims.is_dir():
            return live
        own = Path(self._claim.name).stem if self._claim is not None else None
        for path in claims.glob("*.lock"):
            if path.stem == own:
                live.add(path.stem)
                continue
            with open(path, "a", encoding="utf-8") as f:
                try:
                    fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    live.add(path.stem)
                else:
                    fcntl.flock(f, fcntl.LOCK_UN)
        return live

    def _reconcile(self, rows: list[Row]) -> list[Row]:
        """`running` rows of dead processes become `interrupted`."""
        live = self.live_claims()
        return [
            replace(r, status=Status.INTERRUPTED)
            if r.status is Status.RUNNING and r.participant not in live
            else r
            for r in rows
        ]

    def take_next(self) -> Row:
        """Mark the next unused row `running` (durably) and hold its claim until `finish`.

        Raises:
            PlanExhausted: no unused row is left.
        """
        if self._claim is not None:
            raise RuntimeError("this process already runs a row: finish it first")
        with self._locked():
            rows = self._reconcile(self.rows())
            index = next_unused(rows)
            if index is None:
                write_atomic(self.path, format_plan(rows))
                raise PlanExhausted(f"{self.path}: every participant has been handed out")
            row = replace(rows[index], status=Status.RUNNING)
            claim_path = self._claim_path(row.participant)
            claim_path.parent.mkdir(exist_ok=True)
            claim = open(claim_path, "w", encoding="utf-8")  # noqa: SIM115 - held until finish()
            fcntl.flock(claim, fcntl.LOCK_EX)
            claim.write(f"{os.getpid()}\n")
            claim.flush()
            self._claim = claim
            rows[index] = row
            try:
                write_atomic(self.path, format_plan(rows))
            except BaseException:  # not marked running (a full disk): not this process's row either
                self._release()
                raise
        return row

    def has_unused(self) -> bool:
        """Whether a row is left to hand out (a hint: another process may take it first)."""
        return next_unused(self._reconcile(self.rows())) is not None

    def finish(self, participant: str, status: Status) -> None:
        """Mark the outcome of the row this process runs, then release its claim."""
        if status in (Status.UNUSED, Status.RUNNING):
            raise ValueError(f"{status.value} is not an outcome")
        try:
            with self._locked():
                rows = self.rows()
                rows = [replace(r, status=status) if r.participant == participant else r for r in rows]
                write_atomic(self.path, format_plan(rows))
        finally:
            self._release()

    def close(self) -> None:
        """Let go of a claim without an outcome (its row then reads as interrupted, as after a kill)."""
        self._release()

    def _release(self) -> None:
        if self._claim is not None:
            fcntl.flock(self._claim, fcntl.LOCK_UN)
            self._claim.close()
            self._claim = None

    def reopen(self, participant: str) -> Row:
        """Put a row back to `unused` on purpose (not one a live process runs).

        Raises:
            ConfigError: no such participant, or a live process runs that row.
        """
        with self._locked():
            rows = self.rows()
            match = [i for i, r in enumerate(rows) if r.participant == participant]
            if not match:
                raise ConfigError([f"{self.path}: participant {participant!r} is not in the plan"])
            if participant in self.live_claims():
                raise ConfigError(
                    [f"{self.path}: participant {participant!r} is running now (expected a finished row)"]
                )
            rows[match[0]] = replace(rows[match[0]], status=Status.UNUSED)
            write_atomic(self.path, format_plan(rows))
            return rows[match[0]]

    def set_consent(self, participant: str, consent: Consent) -> Row:
        """Record a participant's answer to being filmed (`study consent DIR ID yes|no`).

        Raises:
            ConfigError: no such participant, or the plan does not ask (made without `--video-consent`).
        """
        with self._locked():
            rows = self.rows()
            match = [i for i, r in enumerate(rows) if r.participant == participant]
            if not match:
                raise ConfigError([f"{self.path}: participant {participant!r} is not in the plan"])
            if rows[match[0]].video is None:
                raise ConfigError(
                    [f"{self.path}: no video column (expected a plan made with `study new --video-consent`)"]
                )
            rows[match[0]] = replace(rows[match[0]], video=consent)
            write_atomic(self.path, format_plan(rows))
            return rows[match[0]]

    def counts(self) -> Counts:
        return count(self.rows(), self.live_claims())
