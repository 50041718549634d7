"""Benchmark: a whole simulated study through the real robot stack (docs/design.md §8), on every core.

N `hints` players per condition (the paper's 19 by default) play the whole game through the game,
the condition's controller, the motion filter and the simulated servos in virtual time; then the same
N play ERIK with Warm and Cold set to Neutral in the config (the players must lose ERIK's advantage,
since they read the robot's body, not the game's intent). Prints the wall time, the measures per
condition and level, and the Mann–Whitney tests of wrong_total (sum over levels).

The first table is the cost: CPU seconds per session (the workers' and this process's: `--jobs 1`
runs them here), per game second, and the 57-session study (3 × 19) extrapolated from that CPU per
session to this machine's cores — an extrapolation when N < 19, and only if the cores are free.

    python benchmarks/simulate_bench.py [--participants 19] [--jobs N] [--no-neutral] [--levels 2]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

from avantsatie.config import Condition, Config, load_config
from avantsatie.music.scores import load_pieces
from avantsatie.robot.ebps import ProgressBar
from avantsatie.sim.player import Strategy
from avantsatie.sim.study import compare_wrong_totals, comparison_table, simulate_study, study_table


def neutral_hints(config: Config) -> Config:
    """The same config with the Warm and Cold postures equal to Neutral."""
    e = config.robot.expressions
    expressions = e.model_copy(update={"warm_deg": e.neutral_deg, "cold_deg": e.neutral_deg})
    return config.model_copy(update={"robot": config.robot.model_copy(update={"expressions": expressions})})


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--participants", type=int, default=19)
    parser.add_argument("--jobs", type=int, default=None)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--levels", type=int, default=None, help="play only the first N levels")
    parser.add_argument("--no-neutral", action="store_true", help="skip the Warm = Cold = Neutral run")
    args = parser.parse_args(argv)
    config = load_config()
    if args.levels is not None:
        game = config.game.model_copy(update={"pieces": config.game.pieces[: args.levels]})
        config = config.model_copy(update={"game": game})
    pieces = load_pieces(config)
    conditions = [Condition.ERIK, Condition.EBPS, Condition.CONTROL]
    with tempfile.TemporaryDirectory() as scratch:
        start = time.perf_counter()
        cpu = os.times()
        own_cpu = time.process_time()
        results = simulate_study(
            config,
            pieces,
            conditions,
            args.participants,
            Strategy.HINTS,
            args.seed,
            Path(scratch),
            ProgressBar("simulate"),
            jobs=args.jobs,
        )
        wall_s = time.perf_counter() - start
        done = os.times()
        child_cpu_s = (done.children_user - cpu.children_user) + (done.children_system - cpu.children_system)
        cpu_s = child_cpu_s + (time.process_time() - own_cpu)
    game_s = sum(m.time_s for r in results for m in r.levels)
    per_session_s = cpu_s / len(results)
    cores = os.cpu_count() or 1
    print(
        f"\n| sessions | levels | wall s | CPU s | CPU s / session | CPU ms / game s |"
        f" 57 sessions on {cores} cores, min | control rate Hz | servo step s |"
        f"\n|---|---|---|---|---|---|---|---|---|"
        f"\n| {len(results)} | {len(pieces)} | {wall_s:.0f} | {cpu_s:.0f} | {per_session_s:.1f} |"
        f" {cpu_s / game_s * 1e3:.1f} | {57 * per_session_s / cores / 60:.1f} |"
        f" {config.sim.study_control_rate_hz:g} | {config.sim.study_servo_step_s:g} |\n"
    )
    print("(game s: guessing time, summed over the levels; 57 sessions: CPU s / session × 57 / cores)\n")
    print(study_table(results))
    print()
    print(comparison_table(compare_wrong_totals(results)))
    learned = {c.value: sum(r.learned for r in results if r.condition is c) for c in conditions}
    print(f"\nplayers who came to trust what they learned of the robot: {learned}")
    if not args.no_neutral:
        flat = simulate_study(
            neutral_hints(config),
            pieces,
            [Condition.ERIK],
            args.participants,
            Strategy.HINTS,
            args.seed,
            None,
            ProgressBar("erik, Warm = Cold = Neutral"),
            jobs=args.jobs,
        )
        control = [r for r in results if r.condition is Condition.CONTROL]
        print("\nWarm and Cold set to Neutral (erik) against the control condition above:\n")
        print(comparison_table(compare_wrong_totals(flat + control)))
        print(f"players who trusted a hint: {sum(r.learned for r in flat)} of {len(flat)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
