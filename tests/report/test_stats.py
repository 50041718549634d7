"""The paper's analysis rule, its effect classes and the post-hoc column, against scipy and statsmodels."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as sps
from statsmodels.stats.multitest import multipletests

from avantsatie.config import Condition
from avantsatie.report import stats
from avantsatie.report.measures import OBJECTIVE, Measure, MeasureTable

# docs/questionnaires.md's contradictions table: patterns (ERIK–Ctrl, EBPS–Ctrl, Enh–Ctrl, ERIK–EBPS)
# and the class the paper's own definitions give them (not the class its text claims).
PATTERNS = [
    ("AIL", (1, 0, 1, 0), stats.SOFT),
    ("RIM", (1, 1, 1, 0), stats.STRONG),
    ("RPU", (0, 1, 0, 0), stats.TECH),
    ("IOS", (0, 1, 1, 0), stats.SOFT),
    ("tp", (0, 0, 1, 0), stats.NONE),
    ("tu", (0, 0, 0, 0), stats.NONE),
    ("WrongTotal", (1, 0, 1, 0), stats.SOFT),
    ("WrongHot", (0, 1, 1, 0), stats.SOFT),
    ("Time", (0, 0, 0, 0), stats.NONE),
    ("all four", (1, 1, 1, 1), stats.SOFT),
    ("ERIK-EBPS only", (0, 0, 0, 1), stats.NONE),
    ("ERIK only, ERIK-EBPS too", (1, 0, 0, 1), stats.TECH),
]


@pytest.mark.parametrize(("measure", "pattern", "expected"), PATTERNS, ids=[p[0] for p in PATTERNS])
def test_classes_follow_the_papers_definitions(measure: str, pattern: tuple[int, ...], expected: str) -> None:
    names = [name for name, _, _ in stats.COMPARISONS]
    assert stats.classify(dict(zip(names, map(bool, pattern), strict=True))) == expected


def table_of(values: dict[Condition, list[float]], midpoint: float | None = None) -> MeasureTable:
    measure = Measure("m", "m", OBJECTIVE, midpoint)
    return MeasureTable((measure,), {"m": {c: tuple(values.get(c, [])) for c in Condition}})


def test_normal_groups_get_students_t_and_skewed_ones_mann_whitney() -> None:
    rng = np.random.default_rng(3)
    erik = list(rng.normal(10, 1, 19))
    ebps = list(rng.exponential(1, 19) ** 3)  # far from normal
    control = list(rng.normal(12, 1, 19))
    analysis = stats.analyse(
        table_of({Condition.ERIK: erik, Condition.EBPS: ebps, Condition.CONTROL: control}), False
    )
    gate = {n.group: n for n in analysis.normality}
    assert gate["erik"].normal and gate["control"].normal and not gate["ebps"].normal
    ec = analysis.comparison("m", "erik-control")
    assert ec.test == "student-t"
    t = sps.ttest_ind(erik, control, equal_var=True)  # Student, not Welch
    assert ec.statistic == pytest.approx(t.statistic) and ec.p == pytest.approx(t.pvalue)
    bc = analysis.comparison("m", "ebps-control")
    assert bc.test == "mann-whitney-u"
    u = sps.mannwhitneyu(ebps, control, alternative="two-sided")
    assert bc.statistic == pytest.approx(u.statistic) and bc.p == pytest.approx(u.pvalue)
    assert analysis.comparison("m", "erik-ebps").test == "mann-whitney-u"
    assert gate["erik"].w == pytest.approx(sps.shapiro(erik).statistic)


def test_enhanced_pools_every_erik_and_ebps_participant() -> None:
    erik, ebps, control = [1.0, 2.0, 3.0, 4.0], [10.0, 11.0, 12.0], [5.0, 6.0, 7.0, 8.0, 9.0]
    analysis = stats.analyse(
        table_of({Condition.ERIK: erik, Condition.EBPS: ebps, Condition.CONTROL: control}), False
    )
    enhanced = next(n for n in analysis.normality if n.group == "enhanced")
    assert enhanced.n == 7
    c = analysis.comparison("m", "enhanced-control")
    expected = sps.ttest_ind(erik + ebps, control) if c.test == "student-t" else None
    if expected is None:
        expected = sps.mannwhitneyu(erik + ebps, control, alternative="two-sided")
    assert c.p == pytest.approx(expected.pvalue)


def test_groups_too_small_or_constant_get_no_test_rather_than_a_p() -> None:
    analysis = stats.analyse(table_of({Condition.ERIK: [1.0], Condition.CONTROL: [2.0, 2.0, 2.0]}), False)
    assert analysis.comparison("m", "erik-control").test == "none"
    assert math.isnan(analysis.comparison("m", "erik-control").p)
    assert analysis.comparison("m", "ebps-control").test == "none"  # no ebps at all
    control = next(n for n in analysis.normality if n.group == "control")
    assert math.isnan(control.p) and not control.normal  # every value equal: untestable
    assert analysis.classes["m"] == stats.NOT_TESTED == ""  # not tested: no class, not "none"


def test_a_group_too_small_to_test_is_n_too_small_never_neutral() -> None:
    analysis = stats.analyse(
        table_of({Condition.ERIK: [5.0], Condition.EBPS: [], Condition.CONTROL: [3.5, 3.5, 3.5]}, 3.5), False
    )
    by_group = {p.group: p for p in analysis.polarities}
    assert by_group["erik"].polarity == by_group["ebps"].polarity == "n too small"
    assert by_group["erik"].test == "none"
    assert by_group["control"].polarity == "neutral"  # every answer on the midpoint: nothing to test
    assert by_group["enhanced"].polarity == "n too small"  # erik's one value


def test_polarity_against_the_midpoint() -> None:
    rng = np.random.default_rng(5)
    high = list(np.clip(rng.normal(4.6, 0.5, 19), 1, 6))
    mid = [3.5] * 10 + [3.25, 3.75] * 4  # around the midpoint, many exactly on it
    low = [1.0, 1.25, 1.0, 2.0, 1.5, 1.0, 1.0, 2.5, 1.0, 1.75]
    analysis = stats.analyse(
        table_of({Condition.ERIK: high, Condition.EBPS: mid, Condition.CONTROL: low}, 3.5), False
    )
    by_group = {p.group: p for p in analysis.polarities}
    assert by_group["erik"].polarity == "positive"
    assert by_group["ebps"].polarity == "neutral"
    assert by_group["control"].polarity == "negative"
    assert by_group["erik"].test == "one-sample-t"
    assert by_group["erik"].p == pytest.approx(sps.ttest_1samp(high, 3.5).pvalue)
    assert by_group["ebps"].test == "wilcoxon"  # not normal: half the scores sit on 3.5
    expected = sps.wilcoxon(np.array(mid) - 3.5, zero_method="pratt")
    assert by_group["ebps"].p == pytest.approx(expected.pvalue)


def test_holm_matches_statsmodels() -> None:
    for p in ([0.01, 0.04, 0.03], [0.2, 0.001, 0.5], [0.05, 0.05, 0.05], [0.9, 0.01, 0.02]):
        assert stats.holm(p) == pytest.approx(list(multipletests(p, method="holm")[1]))
    assert math.isnan(stats.holm([0.01, math.nan])[1])
    assert stats.holm([0.01, math.nan])[0] == pytest.approx(0.01)


def test_posthoc_is_kruskal_wallis_then_dunn_holm_over_the_three_conditions() -> None:
    import scikit_posthocs

    rng = np.random.default_rng(9)
    groups = {
        "erik": rng.normal(1, 1, 15),
        "ebps": rng.normal(1.2, 1, 15),
        "control": rng.normal(2.5, 1, 15),
    }
    groups["enhanced"] = np.concatenate([groups["erik"], groups["ebps"]])
    rows = {h.comparison: h for h in stats.posthoc("m", groups)}
    assert set(rows) == {"erik-control", "ebps-control", "erik-ebps"}  # enhanced overlaps: no cell
    h = sps.kruskal(groups["erik"], groups["ebps"], groups["control"])
    assert rows["erik-control"].omnibus_h == pytest.approx(h.statistic)
    reference = scikit_posthocs.posthoc_dunn(
        [groups["erik"], groups["ebps"], groups["control"]], p_adjust="holm"
    )
    assert rows["erik-control"].p == pytest.approx(reference.iloc[0, 2])
    assert rows["ebps-control"].p == pytest.approx(reference.iloc[1, 2])
    assert rows["erik-ebps"].p == pytest.approx(reference.iloc[0, 1])


def test_mean_ci95_is_students_interval() -> None:
    x = [1.0, 2.0, 3.0, 4.0, 6.0]
    mean, half = stats.mean_ci95(x)
    low, high = sps.t.interval(0.95, len(x) - 1, loc=np.mean(x), scale=sps.sem(x))
    assert mean == pytest.approx(3.2)
    assert (mean - half, mean + half) == pytest.approx((low, high))
    assert math.isnan(stats.mean_ci95([2.0])[1])
