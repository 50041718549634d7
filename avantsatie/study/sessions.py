"""`python -m avantsatie sessions DIR`: one row per session folder, read back from what the run wrote.

`recorded` says whether the session was filmed (its `recording` event). A folder with summary.json says
how it ended (`outcome`, or for older folders `completed` and
`exit_reason`); a folder without one was killed mid-game: `interrupted`, its measures recounted from
events.jsonl so far.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Sequence
from dataclasses import astuple, dataclass, fields
from pathlib import Path
from typing import Any

from avantsatie.game.measures import recount
from avantsatie.game.session import read_events


@dataclass(frozen=True, slots=True)
class SessionRow:
    folder: str
    participant: str
    condition: str
    study: str
    started: str
    outcome: str
    time_s: float
    wrong_hot: int
    wrong_cold: int
    wrong_total: int
    correct: int
    recorded: str = "no"  # video / video+sound / partial (stopped early) / no


def outcome_of(summary: dict[str, Any]) -> str:
    """completed / abandoned / aborted / failed / stopped, from a summary.json."""
    if "outcome" in summary:
        return str(summary["outcome"])
    if summary.get("completed"):
        return "completed"
    reason = str(summary.get("exit_reason", ""))
    return "abandoned" if "abandoned" in reason else "stopped"


def read_session(folder: Path) -> SessionRow:
    events = read_events(folder)
    start = next((e for e in events if e.get("type") == "session_start"), {})
    summary_path = folder / "summary.json"
    summary: dict[str, Any] = {}
    if summary_path.is_file():
        try:
            summary = json.loads(summary_path.read_text(encoding="utf-8"))
        except json.JSONDecodeError:
            summary = {}
    if summary:
        levels = summary.get("levels", [])
        outcome = outcome_of(summary)
    else:
        levels = [m.as_dict() for m in recount(events)]
        outcome = "interrupted"

    def total(key: str) -> Any:
        return sum(level.get(key, 0) for level in levels)

    return SessionRow(
        folder=folder.name,
        participant=str(summary.get("participant", start.get("participant", ""))),
        condition=str(summary.get("condition", start.get("condition", ""))),
        study=str(summary.get("study") or start.get("study") or ""),
        started=str(summary.get("started_utc", start.get("started_utc", ""))),
        outcome=outcome,
        time_s=round(float(total("time_s")), 3),
        wrong_hot=int(total("wrong_hot")),
        wrong_cold=int(total("wrong_cold")),
        wrong_total=int(total("wrong_total")),
        correct=int(total("correct")),
        recorded=recorded(events),
    )


def recorded(events: Sequence[dict[str, Any]]) -> str:
    """Whether the session was filmed, from its `recording` event (`no` when there is none)."""
    event = next((e for e in events if e.get("type") == "recording"), None)
    if event is None or not event.get("video"):
        return "no"
    if event.get("stopped"):
        return "partial"
    return "video+sound" if event.get("sound") else "video"


def collect_sessions(root: Path) -> list[SessionRow]:
    """Every session folder (one holding events.jsonl) under `root`, in folder-name (= time) order."""
    folders = sorted({p.parent for p in root.rglob("events.jsonl")}, key=lambda p: (p.name, str(p)))
    return [read_session(f) for f in folders]


COLUMNS = [f.name for f in fields(SessionRow)]


def sessions_csv(rows: Sequence[SessionRow]) -> str:
    buf = io.StringIO()
    out = csv.writer(buf, lineterminator="\n")
    out.writerow(COLUMNS)
    out.writerows(astuple(r) for r in rows)
    return buf.getvalue()


NUMERIC = {"time_s", "wrong_hot", "wrong_cold", "wrong_total", "correct"}


def cell(row: SessionRow, column: str) -> str:
    """A table cell: time to 0.1 s (fixed decimals), counts as integers, text as written."""
    value = getattr(row, column)
    return f"{value:.1f}" if column == "time_s" else str(value)


def sessions_table(rows: Sequence[SessionRow]) -> str:
    """A fixed-width table, numbers right-aligned, with a count per outcome at the end (`--csv` keeps
    full precision for machines)."""
    shown = [c for c in COLUMNS if c != "folder"]
    cells = [[cell(r, c) for c in shown] for r in rows]
    widths = [max([len(c), *(len(row[i]) for row in cells)]) for i, c in enumerate(shown)]

    def line(values: Sequence[str]) -> str:
        return "  ".join(
            (v.rjust(w) if c in NUMERIC else v.ljust(w))
            for v, w, c in zip(values, widths, shown, strict=True)
        ).rstrip()

    lines = [line(shown), *(line(row) for row in cells)]
    outcomes: dict[str, int] = {}
    for r in rows:
        outcomes[r.outcome] = outcomes.get(r.outcome, 0) + 1
    lines.append(
        f"{len(rows)} sessions"
        + (": " + ", ".join(f"{n} {k}" for k, n in sorted(outcomes.items())) if rows else "")
    )
    return "\n".join(lines)
