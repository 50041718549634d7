"""The paper's analysis ("Experimental Results"), as its text states it (docs/questionnaires.md, "The
analysis").

- Groups: erik, ebps, control, and enhanced = erik and ebps pooled (every participant of both).
- Each comparison is of two groups: Shapiro–Wilk per group (normal when p > 0.05); Student's t
  (equal variances, as the text says, not Welch) when both are normal, else Mann–Whitney U, two-sided.
- Polarity: each subjective scale per group against its midpoint (k + 1) / 2, one-sample t when normal,
  else the one-sample Wilcoxon signed-rank test with `zero_method="pratt"` (a scale mean can sit exactly
  on the midpoint; pratt keeps those scores in the ranking rather than discarding them).
- Classes: Strong E-D, Soft E-D, T-D from the paper's definitions, `none` when no definition fits;
  the classes the paper's text gives are not reproduced (docs/questionnaires.md, "Where the paper
  contradicts itself"). A measure with no comparison tested has no class (empty); an untested
  comparison counts as no difference.
- Optional post-hoc column: Kruskal–Wallis over erik, ebps, control with Dunn's test (two-sided,
  Holm-adjusted) for the three pairs; enhanced overlaps two groups, so it has no post-hoc cell.
Groups smaller than 2 (3 for Shapiro–Wilk) get no test (`none`) rather than a meaningless p; their
polarity is `n too small`, never `neutral`.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats

from avantsatie.config import Condition
from avantsatie.report.measures import Measure, MeasureTable

ALPHA = 0.05
ENHANCED = "enhanced"
GROUPS = (Condition.ERIK.value, Condition.EBPS.value, Condition.CONTROL.value, ENHANCED)
COMPARISONS = (
    ("erik-control", Condition.ERIK.value, Condition.CONTROL.value),
    ("ebps-control", Condition.EBPS.value, Condition.CONTROL.value),
    ("enhanced-control", ENHANCED, Condition.CONTROL.value),
    ("erik-ebps", Condition.ERIK.value, Condition.EBPS.value),
)
STRONG, SOFT, TECH, NONE = "Strong E-D", "Soft E-D", "T-D", "none"
NOT_TESTED = ""  # the class of a measure none of whose comparisons was tested
TOO_SMALL = "n too small"  # the polarity of a group with fewer than 2 values
MIN_N = 2
NAN = float("nan")


def groups_of(values: Mapping[Condition, Sequence[float]]) -> dict[str, np.ndarray]:
    """The four groups of one measure; enhanced pools erik's and ebps's participants."""
    out = {c.value: np.asarray(values.get(c, ()), dtype=float) for c in Condition}
    out[ENHANCED] = np.concatenate([out[Condition.ERIK.value], out[Condition.EBPS.value]])
    return out


def _quiet(test: Callable[..., Any], *args: Any, **kwargs: Any) -> tuple[float, float]:
    """(statistic, p) of a scipy test; NaN for both when the data make it undefined (all equal, …)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        warnings.simplefilter("ignore", UserWarning)
        try:
            result = test(*args, **kwargs)
        except ValueError:
            return NAN, NAN
    statistic, p = float(result[0]), float(result[1])
    return (statistic, p) if math.isfinite(p) else (NAN, NAN)


@dataclass(frozen=True, slots=True)
class Normality:
    measure: str
    group: str
    n: int
    w: float
    p: float

    @property
    def normal(self) -> bool:
        """p > 0.05; an untestable group (n < 3, or every value equal) counts as not normal."""
        return math.isfinite(self.p) and self.p > ALPHA


def shapiro(measure: str, group: str, x: np.ndarray) -> Normality:
    if len(x) < 3 or np.ptp(x) == 0:
        return Normality(measure, group, len(x), NAN, NAN)
    w, p = _quiet(stats.shapiro, x)
    return Normality(measure, group, len(x), w, p)


@dataclass(frozen=True, slots=True)
class Comparison:
    measure: str
    comparison: str
    test: str  # student-t | mann-whitney-u | none
    statistic: float
    p: float

    @property
    def significant(self) -> bool:
        return math.isfinite(self.p) and self.p < ALPHA

    @property
    def tested(self) -> bool:
        return self.test != "none"


def compare(
    measure: str, name: str, a: np.ndarray, b: np.ndarray, normal_a: bool, normal_b: bool
) -> Comparison:
    """The paper's rule: Student's t when both groups are normal, else Mann–Whitney U (two-sided)."""
    if len(a) < MIN_N or len(b) < MIN_N:
        return Comparison(measure, name, "none", NAN, NAN)
    if normal_a and normal_b:
        statistic, p = _quiet(stats.ttest_ind, a, b, equal_var=True)
        test = "student-t"
    else:
        statistic, p = _quiet(stats.mannwhitneyu, a, b, alternative="two-sided")
        test = "mann-whitney-u"
    if not math.isfinite(p):
        return Comparison(measure, name, "none", NAN, NAN)
    return Comparison(measure, name, test, statistic, p)


@dataclass(frozen=True, slots=True)
class Polarity:
    """A group's subjective scale against the scale's midpoint: positive, negative or neutral."""

    measure: str
    group: str
    n: int
    mean: float
    midpoint: float
    test: str  # one-sample-t | wilcoxon | none
    statistic: float
    p: float

    @property
    def polarity(self) -> str:
        """positive / negative (significantly above / below the midpoint), neutral (not significantly
        either, or every answer on it), `n too small` (fewer than 2 values), `not tested` (no p)."""
        if self.n < MIN_N:
            return TOO_SMALL
        if self.test == "none":
            return "neutral" if self.mean == self.midpoint else "not tested"
        if not (math.isfinite(self.p) and self.p < ALPHA):
            return "neutral"
        return "positive" if self.mean > self.midpoint else "negative"


def polarity(measure: str, group: str, x: np.ndarray, midpoint: float, normal: bool) -> Polarity:
    mean = float(np.mean(x)) if len(x) else NAN
    if len(x) < MIN_N or np.all(x == midpoint):
        return Polarity(measure, group, len(x), mean, midpoint, "none", NAN, NAN)
    if normal:
        statistic, p = _quiet(stats.ttest_1samp, x, midpoint)
        test = "one-sample-t"
    else:
        statistic, p = _quiet(stats.wilcoxon, x - midpoint, zero_method="pratt")
        test = "wilcoxon"
    if not math.isfinite(p):
        return Polarity(measure, group, len(x), mean, midpoint, "none", NAN, NAN)
    return Polarity(measure, group, len(x), mean, midpoint, test, statistic, p)


def classify(significant: Mapping[str, bool]) -> str:
    """The paper's effect classes from which of the four comparisons differ significantly."""
    ec, bc = significant["erik-control"], significant["ebps-control"]
    nc, eb = significant["enhanced-control"], significant["erik-ebps"]
    if ec and bc and nc and not eb:
        return STRONG
    if nc and (ec or bc):
        return SOFT
    if (ec or bc) and not nc:
        return TECH
    return NONE


@dataclass(frozen=True, slots=True)
class PostHoc:
    """Kruskal–Wallis over erik, ebps, control, and Dunn's p (Holm) for one pair."""

    measure: str
    comparison: str
    omnibus_h: float
    omnibus_p: float
    p: float


def posthoc(measure: str, groups: Mapping[str, np.ndarray]) -> list[PostHoc]:
    import scikit_posthocs  # imported here: it pulls in pandas, which the rest does not need

    names = [c.value for c in Condition if len(groups[c.value]) >= 2]
    pairs = [(name, a, b) for name, a, b in COMPARISONS if ENHANCED not in (a, b)]
    if len(names) < 2:
        return [PostHoc(measure, name, NAN, NAN, NAN) for name, _, _ in pairs]
    h, p_omnibus = _quiet(stats.kruskal, *(groups[n] for n in names))
    raw = [NAN] * len(pairs)
    if math.isfinite(p_omnibus):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            # Unadjusted here: scikit-posthocs' own adjustment goes through statsmodels, which runs a
            # full gc.collect() per call (a quarter of a second in a process holding figures).
            table = scikit_posthocs.posthoc_dunn([groups[n] for n in names])
        raw = [
            float(table.iloc[names.index(a), names.index(b)]) if a in names and b in names else NAN
            for _, a, b in pairs
        ]
    adjusted = holm(raw)
    return [PostHoc(measure, name, h, p_omnibus, p) for (name, _, _), p in zip(pairs, adjusted, strict=True)]


def holm(p_values: Sequence[float]) -> list[float]:
    """Holm's step-down adjustment over the finite p-values (NaN stays NaN): the i-th smallest of m is
    multiplied by m − i, capped at 1, and made monotone."""
    finite = sorted((p, i) for i, p in enumerate(p_values) if math.isfinite(p))
    out = [NAN] * len(p_values)
    running = 0.0
    for rank, (p, i) in enumerate(finite):
        running = max(running, min(1.0, (len(finite) - rank) * p))
        out[i] = running
    return out


@dataclass(frozen=True, slots=True)
class Analysis:
    """Everything the report prints, per measure."""

    table: MeasureTable
    normality: tuple[Normality, ...]
    comparisons: tuple[Comparison, ...]
    polarities: tuple[Polarity, ...]
    classes: Mapping[str, str]
    posthocs: tuple[PostHoc, ...]

    def comparison(self, measure: str, name: str) -> Comparison:
        return next(c for c in self.comparisons if c.measure == measure and c.comparison == name)


def analyse(table: MeasureTable, with_posthoc: bool = True) -> Analysis:
    normality: list[Normality] = []
    comparisons: list[Comparison] = []
    polarities: list[Polarity] = []
    classes: dict[str, str] = {}
    posthocs: list[PostHoc] = []
    for measure in table.measures:
        groups = groups_of(table.values[measure.id])
        gate = {g: shapiro(measure.id, g, groups[g]) for g in GROUPS}
        normality.extend(gate.values())
        mine = [
            compare(measure.id, name, groups[a], groups[b], gate[a].normal, gate[b].normal)
            for name, a, b in COMPARISONS
        ]
        comparisons.extend(mine)
        tested = any(c.tested for c in mine)  # an untested comparison counts as no difference
        classes[measure.id] = classify({c.comparison: c.significant for c in mine}) if tested else NOT_TESTED
        if measure.midpoint is not None:
            polarities.extend(_polarities(measure, groups, gate))
        if with_posthoc:
            posthocs.extend(posthoc(measure.id, groups))
    return Analysis(table, tuple(normality), tuple(comparisons), tuple(polarities), classes, tuple(posthocs))


def _polarities(
    measure: Measure, groups: Mapping[str, np.ndarray], gate: Mapping[str, Normality]
) -> list[Polarity]:
    assert measure.midpoint is not None
    return [polarity(measure.id, g, groups[g], measure.midpoint, gate[g].normal) for g in GROUPS]


def mean_ci95(x: Sequence[float] | np.ndarray) -> tuple[float, float]:
    """Mean and the half-width of its 95 % confidence interval (Student's t, n − 1 dof)."""
    arr = np.asarray(x, dtype=float)
    if len(arr) == 0:
        return NAN, NAN
    if len(arr) == 1:
        return float(arr[0]), NAN
    sem = float(np.std(arr, ddof=1)) / math.sqrt(len(arr))
    return float(np.mean(arr)), float(stats.t.ppf(0.975, len(arr) - 1)) * sem
