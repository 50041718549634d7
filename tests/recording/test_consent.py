"""Consent per participant: the plan's `video` column, `study consent`, `run --no-video`."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from avantsatie.config import Condition, load_config
from avantsatie.errors import ConfigError
from avantsatie.recording.session import video_decision
from avantsatie.study.plan import Consent, Row, StudyPlan, format_plan, parse_plan
from tests.conftest import SUBPROCESS_ENV


def test_a_plan_without_the_column_keeps_its_three_columns(tmp_path: Path) -> None:
    plan = StudyPlan.create(tmp_path / "s", 3, list(Condition), seed=1)
    assert plan.path.read_text().splitlines()[0] == "participant,condition,status"
    assert all(r.video is None and r.video_consent is None for r in plan.rows())
    with pytest.raises(ConfigError, match="no video column"):
        plan.set_consent("P001", Consent.YES)


def test_consent_is_asked_per_participant_and_only_yes_is_filmed(tmp_path: Path) -> None:
    plan = StudyPlan.create(tmp_path / "s", 3, list(Condition), seed=1, video_consent=True)
    assert plan.path.read_text().splitlines()[0] == "participant,condition,status,video"
    assert [r.video for r in plan.rows()] == [Consent.UNASKED] * 3
    plan.set_consent("P001", Consent.YES)
    plan.set_consent("P002", Consent.NO)
    assert [r.video_consent for r in plan.rows()] == [True, False, False]  # unasked is not consent
    row = plan.take_next()
    plan.finish(row.participant, plan.rows()[0].status.COMPLETED)
    assert plan.rows()[0].video is Consent.YES  # the outcome does not lose the answer


def test_a_bad_consent_value_is_one_line_with_its_place(tmp_path: Path) -> None:
    text = format_plan([Row("P001", Condition.ERIK, video=Consent.YES)]).replace(",yes", ",maybe")
    with pytest.raises(ConfigError) as err:
        parse_plan(text, tmp_path / "assignment.csv")
    assert err.value.problems == [
        f"{tmp_path / 'assignment.csv'}: line 2: video 'maybe' (expected yes, no or unasked)"
    ]


def test_who_is_filmed() -> None:
    on = load_config().model_copy(
        update={"recording": load_config().recording.model_copy(update={"video": True})}
    )
    assert not video_decision(load_config(), False, True).record  # off by default
    assert video_decision(on, False, None).record and video_decision(on, False, True).record
    assert video_decision(on, True, True).reason == "run --no-video"
    assert video_decision(on, False, False).reason == "no consent in the study plan"


def test_the_study_commands(tmp_path: Path) -> None:
    def study(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, "-m", "avantsatie", "study", *args],
            capture_output=True, text=True, env=SUBPROCESS_ENV, timeout=60,
        )  # fmt: skip

    folder = str(tmp_path / "s")
    assert study("new", folder, "--participants", "3", "--seed", "2", "--video-consent").returncode == 0
    done = study("consent", folder, "P002", "yes")
    assert done.returncode == 0 and "P002 is filmed (video yes)" in done.stdout
    missing = study("consent", folder, "P009", "no")
    assert missing.returncode == 2 and missing.stderr.count("\n") == 1 and "P009" in missing.stderr
    assert [r.video for r in StudyPlan.open(Path(folder)).rows()] == [
        Consent.UNASKED,
        Consent.YES,
        Consent.UNASKED,
    ]
