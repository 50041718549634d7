"""`python -m avantsatie simulate`: the handler behind the arguments cli.py parses."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence

from avantsatie.config import Condition, Config
from avantsatie.music.scores import Piece
from avantsatie.robot.ebps import ProgressBar
from avantsatie.sim.player import Strategy
from avantsatie.sim.study import (
    compare_wrong_totals,
    comparison_table,
    simulate_study,
    study_csv,
    study_table,
)


def run_simulate(
    config: Config, pieces: tuple[Piece, ...], conditions: Sequence[Condition], args: argparse.Namespace
) -> int:
    """Play the study, print the table of measures and the tests; exit 0."""
    start = time.perf_counter()
    if args.session_dir is not None:
        args.session_dir.mkdir(parents=True, exist_ok=True)
    results = simulate_study(
        config,
        pieces,
        list(conditions),
        args.participants,
        Strategy(args.strategy),
        args.seed,
        args.session_dir,
        ProgressBar("simulate"),
        jobs=args.jobs,
    )
    wall_s = time.perf_counter() - start
    # With --csv, stdout holds the CSV alone; what a person reads goes to stderr.
    note = sys.stderr if args.csv else sys.stdout
    print(
        f"strategy {args.strategy}, {args.participants} participants per condition, seeds {args.seed}…,"
        f" {len(results)} sessions in {wall_s:.0f} s",
        file=note,
    )
    if args.csv:
        print(study_csv(results), end="")
    else:
        print(study_table(results))
        if len({r.condition for r in results}) > 1 and args.participants > 1:
            print()
            print(comparison_table(compare_wrong_totals(results)))
    learned = sum(r.learned for r in results)
    print(f"\n{learned} of {len(results)} players came to trust what they learned of the robot", file=note)
    if args.session_dir is not None:
        print(
            f"session folders in {args.session_dir} (python -m avantsatie report {args.session_dir} --out …)",
            file=note,
        )
    incomplete = [r.participant for r in results if not r.completed]
    if incomplete:
        print(f"not completed within the time limit: {', '.join(incomplete)}", file=sys.stderr)
    return 0
