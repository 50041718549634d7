"""The report's CSV files (docs/design.md §8 ◆), as text: built in memory so that nothing reaches OUT
before everything has been computed."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Sequence

from avantsatie.report.inputs import SessionRecord
from avantsatie.report.stats import Analysis

MEASURES_HEADER = ("participant", "condition", "level", "time_s", "wrong_hot", "wrong_cold", "wrong_total")
NORMALITY_HEADER = ("measure", "group", "shapiro_w", "p")
COMPARISONS_HEADER = ("measure", "comparison", "test", "statistic", "p")
POLARITY_HEADER = ("measure", "group", "n", "mean", "midpoint", "test", "statistic", "p", "polarity")
CLASSES_HEADER = ("measure", "class")
POSTHOC_HEADER = ("measure", "comparison", "omnibus", "omnibus_statistic", "omnibus_p", "test", "p")


def number(value: float) -> str:
    """Six significant digits; an undefined value (no test) is an empty cell."""
    return "" if not math.isfinite(value) else f"{value:.6g}"


def _csv(header: Sequence[str], rows: Iterable[Sequence[object]]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    return buffer.getvalue()


def measures_csv(sessions: Sequence[SessionRecord]) -> str:
    """One row per counted session and level, as played."""
    return _csv(
        MEASURES_HEADER,
        (
            (
                s.participant,
                s.condition.value,
                m.level,
                round(m.time_s, 6),
                m.wrong_hot,
                m.wrong_cold,
                m.wrong_total,
            )
            for s in sessions
            if s.counted
            for m in s.levels
        ),
    )


def normality_csv(analysis: Analysis) -> str:
    return _csv(
        NORMALITY_HEADER, ((n.measure, n.group, number(n.w), number(n.p)) for n in analysis.normality)
    )


def comparisons_csv(analysis: Analysis) -> str:
    return _csv(
        COMPARISONS_HEADER,
        ((c.measure, c.comparison, c.test, number(c.statistic), number(c.p)) for c in analysis.comparisons),
    )


def polarity_csv(analysis: Analysis) -> str:
    return _csv(
        POLARITY_HEADER,
        (
            (
                p.measure,
                p.group,
                p.n,
                number(p.mean),
                number(p.midpoint),
                p.test,
                number(p.statistic),
                number(p.p),
                p.polarity,
            )
            for p in analysis.polarities
        ),
    )


def classes_csv(analysis: Analysis) -> str:
    return _csv(CLASSES_HEADER, analysis.classes.items())


def posthoc_csv(analysis: Analysis) -> str:
    return _csv(
        POSTHOC_HEADER,
        (
            (
                h.measure,
                h.comparison,
                "kruskal-wallis",
                number(h.omnibus_h),
                number(h.omnibus_p),
                "dunn-holm",
                number(h.p),
            )
            for h in analysis.posthocs
        ),
    )
