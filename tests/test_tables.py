"""Tables that read: `simulate` names the groups in its headers, `sessions` prints fixed decimals (time to
0.1 s); both keep `--csv` for machines."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import pytest

from avantsatie.cli import main
from avantsatie.config import Condition, load_config
from avantsatie.sim.study import SIMULATE_CSV_HEADER, Comparison, comparison_table
from avantsatie.study.sessions import SessionRow, sessions_csv, sessions_table


def test_the_simulate_comparison_names_each_group_in_a_header() -> None:
    text = comparison_table(
        [
            Comparison(Condition.ERIK, Condition.CONTROL, 44.5, 0.0001, 204, 348),
            Comparison(Condition.EBPS, Condition.CONTROL, 46.5, 0.0001, 236.5, 348),
            Comparison(Condition.ERIK, Condition.EBPS, 115.0, 0.058, 204, 236.5),
        ]
    )
    lines = text.splitlines()
    assert lines[0] == "| wrong_total per session | erik | ebps | control |"
    assert lines[2] == "| median | 204.0 | 236.5 | 348.0 |"
    assert "| erik vs ebps | 115.0 | 0.0580 |" in lines
    assert not any(line.count("median") > 1 for line in lines)


def row(time_s: float, participant: str = "p1") -> SessionRow:
    return SessionRow(
        "f", participant, "erik", "", "2026-12-18T10:00:00Z", "completed", time_s, 3, 10, 13, 19
    )


def test_sessions_prints_time_to_a_tenth_and_aligns_the_numbers() -> None:
    table = sessions_table([row(1044.743), row(1079.72, "p2"), row(7.0, "p3")])
    lines = table.splitlines()
    assert "1044.7" in lines[1] and "1079.7" in lines[2] and "1044.743" not in table
    # right-aligned: every time ends in the same column
    ends = [line.index(v) + len(v) for line, v in zip(lines[1:4], ("1044.7", "1079.7", "7.0"), strict=True)]
    assert len(set(ends)) == 1
    assert lines[-1] == "3 sessions: 3 completed"
    assert "1044.743" in sessions_csv([row(1044.743)])  # --csv keeps full precision


def test_simulate_csv_is_one_row_per_session_and_level(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    config = tmp_path / "config.toml"
    text = load_config().source.read_text(encoding="utf-8")
    config.write_text(text.replace('pieces = ["ode_to_joy", "gymnopedie_1"]', 'pieces = ["ode_to_joy"]'))
    argv = ["simulate", "--config", str(config), "--participants", "1", "--conditions", "control"]
    assert main([*argv, "--strategy", "perfect", "--jobs", "1", "--csv"]) == 0
    captured = capsys.readouterr()
    rows = list(csv.reader(io.StringIO(captured.out)))
    assert tuple(rows[0]) == SIMULATE_CSV_HEADER
    assert [r[1] for r in rows[1:]] == ["control"] and rows[1][4] == "1" and rows[1][8] == "0"
    assert "sessions in" in captured.err  # what a person reads stays off stdout
