"""Simulated studies through the real robot: players who read its body make fewer mistakes when it hints.

The study test plays level 1 only (the tutorial) at N = 3 with fixed seeds, every player noticing the
robot, on a pool of one worker per core; it is marked slow (11 sessions through the real robot stack).
The control of the control: with Warm and Cold set to Neutral in the config, ERIK's advantage vanishes
— the players read the robot's body, not the game's intent: each of the N_FLAT = 2 players makes at least
90 % as many wrong guesses as the same player in control.
"""

from __future__ import annotations

import csv
import json

import pytest

from avantsatie.cli import main
from avantsatie.config import Condition, Config, load_config
from avantsatie.game.measures import LevelMeasures
from avantsatie.game.session import read_events
from avantsatie.music.scores import load_pieces
from avantsatie.sim.player import Strategy
from avantsatie.sim.study import SimulatedSession, compare_wrong_totals, simulate_study

# Participant i plays with seed 7 + i in every condition: the same player, hints or none, so each pair
# compares the robot's body alone. The Mann–Whitney tests at N = 19 are the benchmark's
# (benchmarks/simulate_bench.py, docs/benchmarks.md); here, per player, every hinted run beats the unhinted.
N = 3
N_FLAT = 2  # erik with Neutral postures (the same seeds as erik's first two)


def _level_one(config: Config) -> Config:
    game = config.game.model_copy(update={"pieces": (config.game.pieces[0],)})
    sim = config.sim.model_copy(update={"never_notice_share": 0.0})
    return config.model_copy(update={"game": game, "sim": sim})


def _neutral_hints(config: Config) -> Config:
    e = config.robot.expressions
    expressions = e.model_copy(update={"warm_deg": e.neutral_deg, "cold_deg": e.neutral_deg})
    return config.model_copy(update={"robot": config.robot.model_copy(update={"expressions": expressions})})


@pytest.mark.slow  # 11 level-1 sessions through the robot: ~5 CPU s each
@pytest.mark.timeout(1500)
def test_hints_read_from_the_robots_body_reduce_wrong_guesses(tmp_path) -> None:  # type: ignore[no-untyped-def]
    config = _level_one(load_config())
    pieces = load_pieces(config)
    results = simulate_study(
        config, pieces, [Condition.ERIK, Condition.EBPS, Condition.CONTROL], N, Strategy.HINTS, 7, tmp_path
    )
    wrong = {(r.condition, r.seed): r.wrong_total for r in results}
    seen = [(r.participant, r.wrong_total, r.learned) for r in results]
    for seed in range(7, 7 + N):  # the same player makes fewer wrong guesses when the robot's body hints
        assert wrong[(Condition.ERIK, seed)] < wrong[(Condition.CONTROL, seed)], seen
        assert wrong[(Condition.EBPS, seed)] < wrong[(Condition.CONTROL, seed)], seen
    assert all(r.learned for r in results if r.condition is not Condition.CONTROL), seen
    assert not any(r.learned for r in results if r.condition is Condition.CONTROL), seen
    assert all(r.completed and r.late_solves == 0 for r in results)
    ids = [r.participant for r in results]
    assert len(set(ids)) == len(ids) and "sim-erik-001" in ids and "sim-control-003" in ids
    folder = next(r.folder for r in results if r.participant == "sim-erik-001")
    assert folder is not None and read_events(folder)[-1]["type"] == "controller_stats"
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["participant"] == "sim-erik-001" and summary["levels"][0]["wrong_total"] > 0
    with open(folder / "sim_world.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    columns = ["t_s", "head_x_m", "head_y_m", "head_z_m", "gaze_yaw_deg", "gaze_pitch_deg", "head_pitch_deg"]
    assert list(rows[0]) == columns
    down = sum(float(r["gaze_pitch_deg"]) < -30 for r in rows)
    assert 0.1 * len(rows) < down < 0.9 * len(rows)  # eyes on the keys part of the time, not all of it
    looking_down = [r for r in rows if float(r["gaze_pitch_deg"]) < 0]
    assert all(float(r["head_pitch_deg"]) >= float(r["gaze_pitch_deg"]) for r in looking_down)  # eyes help

    neutral = _neutral_hints(config)
    # control never hints; here in this process (the study above ran on the worker pool)
    flat = simulate_study(neutral, pieces, [Condition.ERIK], N_FLAT, Strategy.HINTS, 7, jobs=1)
    assert not any(r.learned for r in flat), [(r.participant, r.wrong_total) for r in flat]
    for r in flat:  # a body that carries no hint helps no one: no better than the same player unhinted
        assert r.wrong_total >= 0.9 * wrong[(Condition.CONTROL, r.seed)], (r.seed, r.wrong_total, seen)


def test_the_conditions_are_compared_by_mann_whitney_on_wrong_totals() -> None:
    def session(condition: Condition, i: int, wrong: int) -> SimulatedSession:
        levels = (LevelMeasures(1, "p", wrong_hot=wrong // 3, wrong_cold=wrong - wrong // 3),)
        return SimulatedSession(condition, f"{condition.value}-{i}", i, levels, None)

    # the wrong_totals of an earlier N = 5 run (docs/benchmarks.md, seeds 7–11)
    erik, ebps, control = (89, 101, 98, 63, 107), (91, 131, 126, 91, 95), (110, 163, 152, 145, 152)
    results = [
        session(c, i, w)
        for c, ws in zip(Condition, (erik, ebps, control), strict=True)
        for i, w in enumerate(ws)
    ]
    got = {(c.first, c.second): c for c in compare_wrong_totals(results)}
    assert list(got) == [
        (Condition.ERIK, Condition.CONTROL),
        (Condition.EBPS, Condition.CONTROL),
        (Condition.ERIK, Condition.EBPS),
    ]
    erik_control = got[(Condition.ERIK, Condition.CONTROL)]
    # no overlap, U = 0; with a tie in control scipy takes the normal approximation: the published p = 0.012
    assert erik_control.u == 0.0 and erik_control.p == pytest.approx(0.0119, abs=1e-4)
    assert (erik_control.first_median, erik_control.second_median) == (98, 152)
    assert got[(Condition.EBPS, Condition.CONTROL)].p < 0.05 < got[(Condition.ERIK, Condition.EBPS)].p
    assert compare_wrong_totals(results[:5]) == []  # one condition alone: nothing to compare


def test_simulate_command_prints_a_table(capsys: pytest.CaptureFixture[str], tmp_path) -> None:  # type: ignore[no-untyped-def]
    config = tmp_path / "config.toml"
    text = load_config().source.read_text(encoding="utf-8")
    config.write_text(text.replace('pieces = ["ode_to_joy", "gymnopedie_1"]', 'pieces = ["ode_to_joy"]'))
    argv = ["simulate", "--config", str(config), "--participants", "1", "--conditions", "control"]
    assert main([*argv, "--strategy", "perfect", "--jobs", "1", "--session-dir", str(tmp_path / "s")]) == 0
    out = capsys.readouterr().out
    assert "| control | 1 | 1 |" in out
    assert "0.0 ± 0.0" in out  # the perfect player makes no mistake
    assert (tmp_path / "s").is_dir() and any((tmp_path / "s").glob("*_sim-control-001_control/summary.json"))


def test_simulate_rejects_an_unknown_condition(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "--conditions", "erik,placebo"]) == 2
    assert "placebo" in capsys.readouterr().err


def test_simulate_rejects_zero_jobs(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "--jobs", "0"]) == 2
    assert "--jobs" in capsys.readouterr().err
