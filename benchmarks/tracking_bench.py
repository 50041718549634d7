"""How well the robot keeps the game's simulated players in sight: face-only against fused tracking.

One run, in virtual time, through the real game and the real robot: the game's autoplayers (`hints`,
one who notices the robot, and `trial-and-error`: the same player model and gaze as `--autoplay` and
`simulate`) play until at least `--guessing-s` of guessing time is recorded (whole guessing phases:
the session stops once the note then guessed is found); the simulated camera renders each player's
head with its pose, the real face detector and tracker find it or lose it, and the robot follows the
fused estimate, as the installation does (avantsatie/sim/tracking.py). Then the recorded game is
replayed through a fresh controller per tracking mode — face-only (the tracker's FaceTarget), face +
keys (`PlayerEstimate` without the moving body) and fused (`PlayerEstimate`: faces, key presses, the
body seen moving, prediction) — and every guessing tick is measured on the joint commands: the angle
between where the robot's face points and the player's true eyes.

Columns: guessing time; the share of it the player's eyes are on the keys; the share of frames with
the face found; the share of guessing ticks within 10°, all, standing and walking; median angles.

`--spectators N` puts N people walking to and fro behind the play area into the simulated camera's room
(their faces smaller than the player's) and `--light-swing X` changes the projector's light on the room
by up to ±X every few seconds (`[camera.sim]`): the tracker must keep the player.

Run: python benchmarks/tracking_bench.py [--guessing-s 90] [--strategies hints,trial-and-error]
         [--spectators 2 --light-swing 0.3]
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

from avantsatie.config import Config, load_config
from avantsatie.music.scores import load_pieces
from avantsatie.sim.player import Strategy
from avantsatie.sim.tracking import Score, record_game, score, score_live


@dataclass(frozen=True, slots=True)
class Case:
    strategy: Strategy
    guessing_s: float
    looks_at_keys: float
    found: float
    face_only: Score
    face_keys: Score
    fused: Score
    live: Score
    cpu_s: float


def run_case(config: Config, strategy: Strategy, seed: int, guessing_s: float) -> Case:
    import cv2

    cv2.setNumThreads(1)  # one process per case, one core each
    start = time.process_time()
    if strategy is Strategy.HINTS:  # one who notices the robot (else it plays as trial-and-error does)
        config = config.model_copy(update={"sim": config.sim.model_copy(update={"never_notice_share": 0.0})})
    recording = record_game(config, load_pieces(config), strategy, seed, guessing_s=guessing_s)
    rec = recording.config
    no_motion = rec.model_copy(update={"tracking": rec.tracking.model_copy(update={"fuse_motion": False})})
    return Case(
        strategy,
        recording.guessing_s(),
        recording.looks_at_keys_share(),
        recording.found_share(),
        score(recording, fused=False),
        score(recording, fused=True, config=no_motion),
        score(recording, fused=True),
        score_live(recording),
        time.process_time() - start,
    )


def row(case: Case, name: str, s: Score) -> str:
    pct = lambda x: f"{100 * x:.1f} %"  # noqa: E731
    return (
        f"| {case.strategy.value} | {case.guessing_s:.0f} s | {pct(case.looks_at_keys)} | {pct(case.found)}"
        f" | {name} | {pct(s.share_within())} | {pct(s.share_within(False))} | {pct(s.share_within(True))}"
        f" | {s.median_deg():.1f} / {s.median_deg(True):.1f} |"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--guessing-s", type=float, default=90.0, help="guessing time per player (≥ 60)")
    parser.add_argument("--strategies", default="hints,trial-and-error")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--jobs", type=int, default=None, help="worker processes (default: one per core)")
    parser.add_argument("--spectators", type=int, default=0, help="people walking behind the play area (0–4)")
    parser.add_argument("--light-swing", type=float, default=0.0, help="the projector's light change, 0..1")
    args = parser.parse_args(argv)
    try:
        strategies = [Strategy(s) for s in args.strategies.split(",")]
    except ValueError as err:
        print(f"tracking_bench: {err} (expected hints, trial-and-error)", file=sys.stderr)
        return 2
    if args.guessing_s <= 0 or (args.jobs is not None and args.jobs < 1):
        print("tracking_bench: --guessing-s and --jobs must be positive", file=sys.stderr)
        return 2
    config = load_config()
    try:
        room = config.camera.sim.model_validate(
            {**config.camera.sim.model_dump(), "spectators": args.spectators, "light_swing": args.light_swing}
        )
    except ValueError as err:
        print(f"tracking_bench: --spectators/--light-swing: {err}", file=sys.stderr)
        return 2
    config = config.model_copy(update={"camera": config.camera.model_copy(update={"sim": room})})
    jobs = min(len(strategies), args.jobs or os.cpu_count() or 1)
    context = multiprocessing.get_context("spawn")  # as `simulate`: no fork of a process with threads
    with ProcessPoolExecutor(jobs, mp_context=context) as pool:
        futures = [pool.submit(run_case, config, s, args.seed, args.guessing_s) for s in strategies]
        cases = [f.result() for f in futures]
    t = config.tracking
    print(f"\nRobot face within 10° of the player's eyes during guessing; ERIK, seed {args.seed},")
    print(f"{config.robot.control_rate_hz:g} Hz, camera {config.camera.fps:g} fps, results one frame late;")
    sim = config.sim
    down, up = sim.eye_pitch_down_max_deg, sim.eye_pitch_up_max_deg
    print(f"lead_s {t.lead_s:g}, coast_s {t.coast_s:g}; the eyes take up to")
    print(f"{down:g}° of a downward gaze ({up:g}° of an upward one), the head the rest;")
    swing = 100 * args.light_swing
    print(f"{args.spectators} spectator(s) behind the play area, projector light ±{swing:.0f} %.\n")
    print(
        "| player | guessing | eyes on keys | face found | tracking | all | standing | walking"
        " | median ° all / walking |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for case in cases:
        print(row(case, "face-only", case.face_only))
        print(row(case, "face + keys", case.face_keys))
        print(row(case, "fused", case.fused))
    lives = ", ".join(f"{c.strategy.value} {100 * c.live.share_within():.1f} %" for c in cases)
    cpu = ", ".join(f"{c.strategy.value} {c.cpu_s:.0f} s" for c in cases)
    print(f"\n(the live game's robot, fused: {lives}; CPU per player: {cpu})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
