"""`python -m avantsatie study new|status|reopen` and `python -m avantsatie sessions`: argparse setup and
handlers, registered by cli.py."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from avantsatie.config import Condition
from avantsatie.errors import EXIT_CONFIG, ConfigError


def parse_conditions(text: str) -> list[Condition]:
    """`erik,ebps,control` → conditions; ValueError naming the bad one."""
    out = []
    for item in (c.strip() for c in text.split(",")):
        if not item:
            continue
        try:
            out.append(Condition(item))
        except ValueError:
            raise ValueError(f"{item!r} is not a condition") from None
    if not out:
        raise ValueError("no condition given")
    return out


def add_study_parser(sub: argparse._SubParsersAction) -> None:
    study = sub.add_parser(
        "study",
        help="a between-subjects study plan: `study new`, `study status`, `study reopen`, `study consent`",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="A study plan is DIR/assignment.csv (participant,condition,status), conditions balanced\n"
        "in shuffled blocks. `run --study DIR` takes the next unused row before the game starts and marks\n"
        "its outcome after; a row is never handed out twice (a killed run leaves it `interrupted`).\n"
        "Example:\n"
        "  python -m avantsatie study new study1 --participants 57 --seed 7\n"
        "  python -m avantsatie run --study study1 --sessions 0\n"
        "  python -m avantsatie study status study1\n"
        "With --video-consent the plan has a `video` column (unasked at first): record each answer with\n"
        "`study consent DIR ID yes|no`; only participants marked yes are filmed ([recording] video = true).",
    )
    actions = study.add_subparsers(dest="study_command", metavar="ACTION", required=True)
    new = actions.add_parser("new", help="write DIR/assignment.csv")
    new.add_argument("dir", type=Path, metavar="DIR")
    new.add_argument("--participants", type=int, required=True, metavar="N", help="how many rows")
    new.add_argument(
        "--conditions",
        default="erik,ebps,control",
        metavar="LIST",
        help="comma-separated conditions balanced by blocks (default erik,ebps,control)",
    )
    new.add_argument("--seed", type=int, default=None, help="seed of the block shuffle (default: random)")
    new.add_argument(
        "--video-consent",
        action="store_true",
        help="add a `video` column: each participant is filmed only once `study consent DIR ID yes`",
    )
    status = actions.add_parser("status", help="print what is done, interrupted and left")
    status.add_argument("dir", type=Path, metavar="DIR")
    reopen = actions.add_parser(
        "reopen", help="put a row back to unused on purpose (e.g. an interrupted one)"
    )
    reopen.add_argument("dir", type=Path, metavar="DIR")
    reopen.add_argument("participant", metavar="ID")
    consent = actions.add_parser(
        "consent", help="record whether a participant agreed to be filmed (plans made with --video-consent)"
    )
    consent.add_argument("dir", type=Path, metavar="DIR")
    consent.add_argument("participant", metavar="ID")
    consent.add_argument("answer", choices=["yes", "no"], help="yes: filmed; no: never filmed")


def add_sessions_parser(sub: argparse._SubParsersAction) -> None:
    sessions = sub.add_parser(
        "sessions",
        help="a table of the session folders under DIR (participant, condition, outcome, measures)",
        description="One row per session folder under DIR (searched recursively): participant, condition,"
        " study, start time, outcome (completed / abandoned / aborted / failed / interrupted — a folder"
        " without summary.json was killed) and the measures summed over the levels.",
    )
    sessions.add_argument("dir", type=Path, metavar="DIR")
    sessions.add_argument("--csv", action="store_true", help="CSV on stdout instead of a table")


def _error(lines: list[str]) -> int:
    for line in lines:
        print(line, file=sys.stderr)
    return EXIT_CONFIG


def cmd_study(args: argparse.Namespace) -> int:
    from avantsatie.study.plan import StudyPlan

    try:
        if args.study_command == "new":
            try:
                conditions = parse_conditions(args.conditions)
            except ValueError as err:
                return _error(
                    [f"--conditions: {err} (expected a comma-separated list of erik, ebps, control)"]
                )
            if args.participants < 1:
                return _error([f"--participants: {args.participants} (expected at least 1)"])
            try:
                plan = StudyPlan.create(
                    args.dir, args.participants, conditions, args.seed, video_consent=args.video_consent
                )
            except ValueError as err:
                if isinstance(err, ConfigError):
                    raise
                return _error([f"--conditions: {err}"])
            rows = plan.rows()
            per = {c.value: sum(r.condition is c for r in rows) for c in conditions}
            print(f"{plan.path}: {len(rows)} participants ({', '.join(f'{k} {v}' for k, v in per.items())})")
            return 0
        plan = StudyPlan.open(args.dir)
        if args.study_command == "reopen":
            row = plan.reopen(args.participant)
            print(f"{plan.path}: {row.participant} ({row.condition.value}) is unused again")
            return 0
        if args.study_command == "consent":
            from avantsatie.study.plan import Consent

            row = plan.set_consent(args.participant, Consent(args.answer))
            filmed = "is filmed" if row.video_consent else "is never filmed"
            print(f"{plan.path}: {row.participant} {filmed} (video {args.answer})")
            return 0
        counts = plan.counts()
        rows = plan.rows()
        print(
            f"{plan.path}: {len(rows)} participants: {counts.done} done, {counts.running} running,"
            f" {counts.interrupted} interrupted, {counts.left} left"
        )
        for status, n in counts.by_status.items():
            if n:
                print(f"  {status:<12} {n}")
        return 0
    except ConfigError as err:
        return _error(err.problems)


def cmd_sessions(args: argparse.Namespace) -> int:
    from avantsatie.study.sessions import collect_sessions, sessions_csv, sessions_table

    if not args.dir.is_dir():
        return _error([f"{args.dir}: no such folder (expected a folder of session folders)"])
    rows = collect_sessions(args.dir)
    print(sessions_csv(rows) if args.csv else sessions_table(rows), end="" if args.csv else "\n")
    return 0
