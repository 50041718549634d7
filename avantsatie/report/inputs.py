"""What `report` reads: session folders (summary.json, questionnaire.json) and a paper-form CSV.

Everything is validated before anything is computed, and every problem is collected, so a researcher
sees the whole list at once: one `FILE: location: problem (expected …)` line each, in `InputError`.
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from avantsatie.config import Condition
from avantsatie.errors import AvantSatieError
from avantsatie.game.measures import LevelMeasures
from avantsatie.questionnaire.store import METADATA_KEYS

SUMMARY_FILE = "summary.json"
EVENTS_FILE = "events.jsonl"
ANSWERS_FILE = "questionnaire.json"
# Keys of questionnaire.json that are not answers (the questionnaire's metadata).
ANSWER_METADATA = frozenset(METADATA_KEYS) | {"answers"}
CONDITIONS = ", ".join(c.value for c in Condition)


class InputError(AvantSatieError, ValueError):
    """The report's input is invalid; `problems` has one `FILE: location: problem (expected …)` each."""

    def __init__(self, problems: Sequence[str]) -> None:
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class ItemLike(Protocol):
    """What the report needs of a questionnaire item (avantsatie.questionnaire.items.Item)."""

    @property
    def id(self) -> str: ...
    @property
    def points(self) -> int: ...
    @property
    def reverse(self) -> bool: ...


@dataclass(frozen=True, slots=True)
class SessionRecord:
    """One session folder as the report sees it; `answers` are raw (1..points), unkeyed."""

    folder: Path
    participant: str
    condition: Condition
    seed: int | None
    completed: bool
    exit_reason: str
    levels: tuple[LevelMeasures, ...]
    answers: Mapping[str, int] = field(default_factory=dict)
    answers_source: str = ""

    @property
    def counted(self) -> bool:
        """Only completed sessions enter the analysis; incomplete or abandoned ones are listed apart."""
        return self.completed

    @property
    def exclusion(self) -> str:
        """Why the session is left out (empty when it is counted)."""
        if self.completed:
            return ""
        return self.exit_reason or "incomplete (no exit_reason recorded)"

    def total(self, measure: str) -> float:
        """An objective measure summed over the levels played."""
        return float(sum(getattr(level, measure) for level in self.levels))


def find_session_folders(roots: Iterable[Path]) -> tuple[list[Path], list[str]]:
    """Every folder with a summary.json under the roots (recursive), and the problems found on the way:
    a root that is missing, or a folder with events.jsonl but no summary.json."""
    folders: list[Path] = []
    problems: list[str] = []
    for root in roots:
        if not root.is_dir():
            problems.append(f"{root}: not a folder (expected a folder of session folders)")
            continue
        found, before = 0, len(problems)
        for here, dirs, files in os.walk(root):
            dirs.sort()
            if SUMMARY_FILE in files:
                folders.append(Path(here))
                found += 1
                dirs.clear()  # a session folder holds no other sessions
            elif EVENTS_FILE in files:
                problems.append(
                    f"{Path(here) / SUMMARY_FILE}: missing beside {EVENTS_FILE} (expected every session"
                    " folder to have its summary; a session killed before its end has none: move it away)"
                )
        if found == 0 and len(problems) == before:
            problems.append(f"{root}: no session folders (expected folders with a {SUMMARY_FILE})")
    return folders, problems


def _level(path: Path, index: int, raw: Any, problems: list[str]) -> LevelMeasures | None:
    where = f"{path}: levels[{index}]"
    if not isinstance(raw, dict):
        problems.append(f"{where}: not an object (expected level, time_s, wrong_hot, wrong_cold)")
        return None
    values: dict[str, Any] = {}
    for key, kind in (("level", int), ("time_s", float), ("wrong_hot", int), ("wrong_cold", int)):
        value: Any = raw.get(key)  # a JSON value: checked below
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        if ok and kind is int:
            ok = isinstance(value, int) or float(value).is_integer()
        if not ok or not math.isfinite(value) or value < 0:
            expected = "a whole number ≥ 0" if kind is int else "a number of seconds ≥ 0"
            problems.append(f"{where}.{key}: {value!r} (expected {expected})")
            continue
        values[key] = kind(value)
    if len(values) < 4:
        return None
    total = raw.get("wrong_total")
    if total is not None and total != values["wrong_hot"] + values["wrong_cold"]:
        problems.append(f"{where}.wrong_total: {total!r} (expected wrong_hot + wrong_cold)")
    return LevelMeasures(
        values["level"],
        str(raw.get("piece", "")),
        values["time_s"],
        values["wrong_hot"],
        values["wrong_cold"],
        raw["correct"] if isinstance(raw.get("correct"), int) else 0,  # not a measure: never checked
    )


def _read_object(path: Path, expected: str, problems: list[str]) -> dict[str, Any] | None:
    """A JSON file's top-level object, or None with the problem appended (`expected`: what it should hold)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        problems.append(f"{path}: unreadable: {err} (expected a JSON object)")
        return None
    if not isinstance(data, dict):
        problems.append(f"{path}: top level: not an object (expected {expected})")
        return None
    return data


def read_summary(folder: Path, problems: list[str]) -> SessionRecord | None:
    """A session's summary.json (◆ session directory), or None with the problems appended."""
    path = folder / SUMMARY_FILE
    data = _read_object(path, "a JSON object", problems)
    if data is None:
        return None
    before = len(problems)
    participant = data.get("participant")
    if not isinstance(participant, str) or not participant.strip():
        problems.append(f"{path}: participant: {participant!r} (expected a non-empty string)")
    condition = data.get("condition")
    if condition not in {c.value for c in Condition}:
        problems.append(f"{path}: condition: {condition!r} unknown (expected one of {CONDITIONS})")
    completed = data.get("completed")
    if not isinstance(completed, bool):
        problems.append(f"{path}: completed: {completed!r} (expected true or false)")
    seed = data.get("seed")
    if seed is not None and (not isinstance(seed, int) or isinstance(seed, bool)):
        problems.append(f"{path}: seed: {seed!r} (expected a whole number or null)")
    raw_levels = data.get("levels")
    levels: list[LevelMeasures] = []
    if not isinstance(raw_levels, list):
        problems.append(f"{path}: levels: {raw_levels!r} (expected a list of per-level measures)")
    else:
        for i, raw in enumerate(raw_levels):
            level = _level(path, i, raw, problems)
            if level is not None:
                levels.append(level)
    if len(problems) > before:
        return None
    assert isinstance(participant, str) and isinstance(condition, str) and isinstance(completed, bool)
    reason = data.get("exit_reason")
    return SessionRecord(
        folder=folder,
        participant=participant.strip(),
        condition=Condition(condition),
        seed=seed,
        completed=completed,
        exit_reason=str(reason) if reason else "",
        levels=tuple(levels),
    )


def _answer_problem(item: ItemLike | None, item_id: str, value: Any) -> str | None:
    """Why `value` is not a valid raw answer to `item_id`, or None when it is."""
    if item is None:
        return f"{item_id!r}: unknown item id (expected an id of the questionnaire catalogue)"
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= item.points:
        return f"{item_id} = {value!r}: off its scale (expected a whole number 1–{item.points})"
    return None


def read_answers_json(
    path: Path, session: SessionRecord, items: Mapping[str, ItemLike], problems: list[str]
) -> dict[str, int] | None:
    """Item id → raw answer from questionnaire.json: either flat (item ids beside the metadata) or
    nested under `answers`; its participant and condition, when given, must match the session's."""
    data = _read_object(path, "item id → answer", problems)
    if data is None:
        return None
    before = len(problems)
    for key, expected in (("participant", session.participant), ("condition", session.condition.value)):
        if key in data and data[key] != expected:
            problems.append(f"{path}: {key}: {data[key]!r} (expected {expected!r}, as in its summary.json)")
    raw: dict[str, Any] = data["answers"] if isinstance(data.get("answers"), dict) else data
    answers: dict[str, int] = {}
    for key, value in raw.items():
        if raw is data and key in ANSWER_METADATA:
            continue
        problem = _answer_problem(items.get(key), key, value)
        if problem:
            problems.append(f"{path}: {problem}")
        else:
            answers[key] = value
    return answers if len(problems) == before else None


def read_answers_csv(
    path: Path, items: Mapping[str, ItemLike]
) -> tuple[dict[str, tuple[int, dict[str, int]]], list[str]]:
    """Participant → (row, item id → raw answer) from a paper-form CSV (`participant`, then item ids; an empty
    cell is an unanswered item). Rows are numbered as a spreadsheet shows them: the header is row 1."""
    problems: list[str] = []
    rows: dict[str, tuple[int, dict[str, int]]] = {}
    try:
        with open(path, encoding="utf-8-sig", newline="") as f:
            table = list(csv.reader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        return {}, [f"{path}: unreadable: {err} (expected a UTF-8 CSV file)"]
    if not table or not table[0] or table[0][0].strip() != "participant":
        return {}, [f"{path}: row 1: header (expected `participant`, then item ids)"]
    header = [cell.strip() for cell in table[0]]
    seen: dict[str, int] = {}
    for col, item_id in enumerate(header[1:], start=2):
        if item_id not in items:
            problems.append(
                f"{path}: row 1: column {col} {item_id!r}: unknown item id (expected an id of the"
                " questionnaire catalogue, as `questionnaire template` writes)"
            )
        elif item_id in seen:
            problems.append(
                f"{path}: row 1: column {col} {item_id!r}: duplicated (first in column {seen[item_id]})"
            )
        seen.setdefault(item_id, col)
    first_row: dict[str, int] = {}
    for number, row in enumerate(table[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue
        if len(row) > len(header):
            problems.append(f"{path}: row {number}: {len(row)} cells (expected at most {len(header)})")
            continue
        participant = row[0].strip()
        if not participant:
            problems.append(f"{path}: row {number}: participant empty (expected a participant id)")
            continue
        if participant in first_row:
            problems.append(
                f"{path}: row {number}: participant {participant!r} duplicated (expected each participant"
                f" once; first in row {first_row[participant]})"
            )
            continue
        first_row[participant] = number
        answers: dict[str, int] = {}
        for item_id, cell in zip(header[1:], row[1:], strict=False):
            text = cell.strip()
            if not text or item_id not in items:
                continue
            try:
                value: Any = int(text)
            except ValueError:
                value = text
            problem = _answer_problem(items[item_id], item_id, value)
            if problem:
                problems.append(f"{path}: row {number}: {problem}")
            else:
                answers[item_id] = value
        rows[participant] = (number, answers)
    return rows, problems


@dataclass(frozen=True, slots=True)
class StudyData:
    """Every session read, counted or not, with the answers attached where there are any."""

    sessions: tuple[SessionRecord, ...]

    @property
    def counted(self) -> tuple[SessionRecord, ...]:
        return tuple(s for s in self.sessions if s.counted)

    @property
    def excluded(self) -> tuple[SessionRecord, ...]:
        return tuple(s for s in self.sessions if not s.counted)


def load_study(
    roots: Sequence[Path], items: Mapping[str, ItemLike], questionnaires: Path | None = None
) -> StudyData:
    """Read and cross-check everything; InputError with every problem found."""
    folders, problems = find_session_folders(roots)
    sessions: list[SessionRecord] = []
    seen: dict[str, Path] = {}
    for folder in sorted(set(folders)):
        record = read_summary(folder, problems)
        if record is None:
            continue
        if record.participant in seen:
            problems.append(
                f"{folder / SUMMARY_FILE}: participant: {record.participant!r} also in"
                f" {seen[record.participant]} (expected one session folder per participant)"
            )
            continue
        seen[record.participant] = folder
        answers_path = folder / ANSWERS_FILE
        if answers_path.exists():
            answers = read_answers_json(answers_path, record, items, problems)
            if answers is not None:
                record = _with_answers(record, answers, str(answers_path))
        sessions.append(record)
    if questionnaires is not None:
        rows, csv_problems = read_answers_csv(questionnaires, items)
        problems.extend(csv_problems)
        by_participant = {s.participant: i for i, s in enumerate(sessions)}
        for participant, (row, answers) in rows.items():
            index = by_participant.get(participant)
            if index is None:
                if participant not in seen:  # else a duplicated participant, reported above
                    problems.append(
                        f"{questionnaires}: row {row}: participant {participant!r} has no session (expected"
                        " a participant id of a session folder under the DIRs)"
                    )
                continue
            session = sessions[index]
            if session.answers and dict(session.answers) != answers:
                problems.append(
                    f"{questionnaires}: row {row}: participant {participant!r} answered twice, differently:"
                    f" here and in {session.answers_source} (expected one questionnaire per participant)"
                )
                continue
            sessions[index] = _with_answers(session, answers, f"{questionnaires} row {row}")
    if problems:
        raise InputError(problems)
    return StudyData(tuple(sessions))


def _with_answers(record: SessionRecord, answers: Mapping[str, int], source: str) -> SessionRecord:
    return SessionRecord(
        record.folder,
        record.participant,
        record.condition,
        record.seed,
        record.completed,
        record.exit_reason,
        record.levels,
        dict(answers),
        source,
    )
