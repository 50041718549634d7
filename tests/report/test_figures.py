"""The report as a publishable figure: OUT replaced whole or refused, figures legible at the size the page
embeds them (text ≥ 9 pt, axis labels with units, letters only for the figures shown, n per bar), CIs
clipped to the scale's range and marked, and vector copies with --format."""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib.pyplot as plt
import pytest
from matplotlib.text import Text

from avantsatie.cli import main
from avantsatie.config import Condition
from avantsatie.game.measures import LevelMeasures
from avantsatie.report import figures, page
from avantsatie.report.measures import Measure, MeasureTable
from avantsatie.report.synthetic import write_session, write_study

IMG = re.compile(r'<img alt="([^"]*)" width="(\d+)" height="(\d+)" src="data:image/png;base64,')


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("study")
    write_study(root / "day1", per_condition=3, seed=4)
    return root


def test_writing_again_into_out_refuses_without_force_and_replaces_whole_with_it(
    study: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main(["report", str(study), "--out", str(out), "--format", "svg"]) == 0
    first = sorted(p.name for p in out.iterdir())
    assert "posthoc.csv" in first and "figure_a_scales.svg" in first
    capsys.readouterr()
    assert main(["report", str(study), "--out", str(out), "--no-posthoc"]) == 2
    assert capsys.readouterr().err.strip() == (
        f"{out}: holds an earlier report (expected --force to replace it whole, or another OUT)"
    )
    assert sorted(p.name for p in out.iterdir()) == first  # refused: untouched
    assert main(["report", str(study), "--out", str(out), "--no-posthoc", "--force"]) == 0
    again = sorted(p.name for p in out.iterdir())
    assert "posthoc.csv" not in again and not any(n.endswith(".svg") for n in again)
    assert again == [
        "classes.csv",
        "comparisons.csv",
        "measures.csv",
        "normality.csv",
        "polarity.csv",
        "report.html",
    ]
    assert not [p for p in tmp_path.iterdir() if p.name != "out"]  # no temporary folder left beside it


def test_an_out_holding_other_files_is_refused_even_with_force(
    study: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "thesis"
    out.mkdir()
    (out / "chapter1.tex").write_text("mine", encoding="utf-8")
    assert main(["report", str(study), "--out", str(out), "--force"]) == 2
    assert "chapter1.tex, not a report" in capsys.readouterr().err
    assert [p.name for p in out.iterdir()] == ["chapter1.tex"]


def test_help_says_what_happens_to_an_existing_out(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["report", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "refused unless --force, which replaces it whole" in text
    assert "--format {pdf,svg}" in text


def test_vector_figures_with_format_pdf(study: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert main(["report", str(study), "--out", str(out), "--format", "pdf"]) == 0
    pdfs = sorted(p.name for p in out.glob("*.pdf"))
    assert pdfs == ["figure_a_scales.pdf", "figure_b_subdimensions.pdf", "figure_c_objective.pdf"]
    assert all((out / n).read_bytes().startswith(b"%PDF") for n in pdfs)


def test_the_page_embeds_each_figure_at_a_size_where_its_text_is_at_least_9_pt(
    study: Path, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    assert main(["report", str(study), "--out", str(out)]) == 0
    shown = IMG.findall((out / "report.html").read_text(encoding="utf-8"))
    assert [alt[:2] for alt, _, _ in shown] == ["a)", "b)", "c)"]
    for _, width, height in shown:
        # shown at 96 CSS px per inch of figure, so 9 pt = 12 px; at most the page's column
        assert 400 <= int(width) <= figures.MAX_WIDTH_IN * 96 and int(height) == 4 * 96


def objective_only_table(erik: list[float], control: list[float]) -> MeasureTable:
    measures = tuple(
        Measure(k, label, "objective") for k, label in (("time_s", "Time"), ("wrong_total", "W"))
    )
    values = {
        m.id: {Condition.ERIK: tuple(erik), Condition.EBPS: (), Condition.CONTROL: tuple(control)}
        for m in measures
    }
    return MeasureTable(measures, values)


def test_letters_only_for_the_figures_shown(study: Path, tmp_path: Path) -> None:
    """Sessions without questionnaires: the objective figure alone is a), not c)."""
    root = tmp_path / "s"
    for i in range(3):
        write_session(root, f"e{i}", Condition.ERIK, [LevelMeasures(1, "a", 100.0 + i, i, 2, 9)])
    out = tmp_path / "out"
    assert main(["report", str(root), "--out", str(out), "--format", "svg"]) == 0
    shown = IMG.findall((out / "report.html").read_text(encoding="utf-8"))
    assert [alt for alt, _, _ in shown] == ["a) Objective measures per session (summed over levels)"]
    assert [p.name for p in out.glob("*.svg")] == ["figure_a_objective.svg"]


def texts(fig: plt.Figure) -> list[Text]:
    return [t for t in fig.findobj(Text) if t.get_text().strip() and t.get_visible()]


def test_every_text_is_at_least_9_pt_each_axis_has_a_unit_and_each_bar_its_n() -> None:
    table = objective_only_table([100.0, 110.0, 130.0], [200.0, 220.0])
    panels = figures.objective_panels(table.measures)
    fig = figures.bar_figure(table, panels, "a) Objective")
    try:
        assert min(float(t.get_fontsize()) for t in texts(fig)) >= 9
        labels = [ax.get_ylabel() for ax in fig.axes]
        assert labels == ["time guessing per session (s)", "wrong guesses per session (count)"]
        ns = sorted(t.get_text().strip() for t in texts(fig) if t.get_text().strip().startswith("n="))
        # 2 measures × 4 groups: erik 3, ebps 0, control 2, enhanced 3
        assert ns == sorted(["n=3", "n=0", "n=2", "n=3"] * 2)
    finally:
        plt.close(fig)


def test_a_ci_past_the_scales_end_is_clipped_and_marked() -> None:
    b = figures.bar([1.0, 6.0, 1.0], 1.0, 6.0)  # mean 2.67, t-CI ±7.2: −4.5 … 9.8 on a 1–6 scale
    assert (b.low, b.high, b.clipped_low, b.clipped_high) == (1.0, 6.0, True, True)
    inside = figures.bar([3.0, 3.5, 4.0], 1.0, 6.0)
    assert not inside.clipped_low and not inside.clipped_high and 1.0 < inside.low < inside.high < 6.0
    counts = figures.bar([0.0, 0.0, 3.0], 0.0, None)
    assert counts.clipped_low and not counts.clipped_high and counts.low == 0.0
    measure = Measure("AIL", "AIL", "subjective", 3.5)
    table = MeasureTable(
        (measure,),
        {"AIL": {Condition.ERIK: (1.0, 6.0, 1.0), Condition.EBPS: (), Condition.CONTROL: (4.0, 4.0)}},
    )
    fig = figures.bar_figure(table, figures.subjective_panels([measure]), "a) Scales", midline=True)
    try:
        (ax,) = fig.axes
        assert ax.get_ylim()[0] == 1.0 and 6.0 <= ax.get_ylim()[1] < 6.5  # the scale's range, not −30…36
        assert ax.get_ylabel() == "mean score (1–6, 6-point scale)"
        markers = [line.get_marker() for line in ax.get_lines()]
        assert markers.count("^") >= 1 and markers.count("v") >= 1
        assert any("clipped" in t.get_text() for t in texts(fig))
    finally:
        plt.close(fig)


def test_figure_specs_letter_what_there_is() -> None:
    table = objective_only_table([1.0], [2.0])
    assert [(s.letter, s.name) for s in page.figure_specs(table)] == [("a", "objective")]
