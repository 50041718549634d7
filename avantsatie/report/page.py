"""report.html: one self-contained page (inline CSS, figures as base64 PNG, no external resource), and
the figures it shows, lettered in the order shown."""

from __future__ import annotations

import datetime as dt
import math
import statistics
from collections.abc import Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass
from html import escape

from avantsatie.config import Condition
from avantsatie.game.measures import LevelMeasures
from avantsatie.report.figures import LABELS, Panel, objective_panels, subjective_panels
from avantsatie.report.inputs import ItemLike, StudyData
from avantsatie.report.measures import (
    OBJECTIVE,
    OBJECTIVE_MEASURES,
    SUBJECTIVE,
    SUBJECTIVE_SUB,
    MeasureTable,
)
from avantsatie.report.stats import (
    ALPHA,
    COMPARISONS,
    GROUPS,
    MIN_N,
    NOT_TESTED,
    Analysis,
    Comparison,
    groups_of,
    mean_ci95,
)

CSS = """
body{font-family:system-ui,sans-serif;margin:1.5em auto;max-width:72em;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:0.5em 0 1.5em}th,td{border:1px solid #bbb;padding:0.25em 0.5em}
th{background:#eee}td.num{text-align:right}td.sig{background:#80ff94}caption{text-align:left;
font-size:0.9em;color:#555;caption-side:bottom;padding-top:0.3em}img{max-width:100%;height:auto}
.small{font-size:0.85em;color:#555}.wide{overflow-x:auto}
"""

KIND_ORDER = (SUBJECTIVE, SUBJECTIVE_SUB, OBJECTIVE)
KIND_LABEL = {SUBJECTIVE: "Subjective", SUBJECTIVE_SUB: "Subjective (sub)", OBJECTIVE: "Objective"}
COMPARISON_LABEL = {
    "erik-control": "ERIK–Control",
    "ebps-control": "EBPS–Control",
    "enhanced-control": "Enhanced–Control",
    "erik-ebps": "ERIK–EBPS",
}


def p_text(p: float) -> str:
    if not math.isfinite(p):
        return "—"
    star = "*" if p < ALPHA else ""
    return f"p<0.001{star}" if p < 0.001 else f"p={p:.3f}{star}"


def _table(header: Sequence[str], rows: Iterable[str], caption: str = "") -> str:
    head = "".join(f"<th>{escape(h)}</th>" for h in header)
    cap = f"<caption>{caption}</caption>" if caption else ""
    return f"<div class='wide'><table>{cap}<tr>{head}</tr>{''.join(rows)}</table></div>"


def comparison_table(analysis: Analysis, with_posthoc: bool) -> str:
    """The paper's table: one row per measure, the four comparisons, significant cells marked; then the
    class the paper's definitions give and, optionally, the post-hoc p-values."""
    header = ["Measure type", "Measure", *(COMPARISON_LABEL[name] for name, _, _ in COMPARISONS), "Class"]
    if with_posthoc:
        header.append("Post-hoc: Kruskal–Wallis; Dunn (Holm)")
    rows = []
    for kind in KIND_ORDER:
        for m in (m for m in analysis.table.measures if m.kind == kind):
            cells = [f"<td>{KIND_LABEL[kind]}</td><td><b>{escape(m.label)}</b></td>"]
            for name, a, b in COMPARISONS:
                c = analysis.comparison(m.id, name)
                css = ' class="sig"' if c.significant else ""
                cells.append(f"<td{css}>{escape(_comparison_text(analysis, c, a, b))}</td>")
            cls = analysis.classes[m.id]
            cells.append(f"<td>{escape(cls) if cls != NOT_TESTED else '—'}</td>")
            if with_posthoc:
                cells.append(f"<td class='small'>{_posthoc_cell(analysis, m.id)}</td>")
            rows.append(f"<tr>{''.join(cells)}</tr>")
    caption = (
        "Green with an asterisk: significantly different (p &lt; 0.05). Each cell names the test the"
        " paper's rule chose: Student's t when Shapiro–Wilk finds both groups normal (p &gt; 0.05), else"
        " Mann–Whitney U, two-sided. Enhanced pools every ERIK and EBPS participant. “n too small”: a"
        f" group has fewer than {MIN_N} values; a measure with no comparison tested has no class (—)."
    )
    return _table(header, rows, caption)


def _comparison_text(analysis: Analysis, c: Comparison, a: str, b: str) -> str:
    if c.tested:
        symbol = "t" if c.test == "student-t" else "U"
        return f"({c.test}, {symbol}={c.statistic:.3g}, {p_text(c.p)})"
    groups = groups_of(analysis.table.values[c.measure])
    return "n too small" if min(len(groups[a]), len(groups[b])) < MIN_N else "not tested"


def _posthoc_cell(analysis: Analysis, measure: str) -> str:
    mine = [h for h in analysis.posthocs if h.measure == measure]
    if not mine or not math.isfinite(mine[0].omnibus_p):
        return "—"
    pairs = "; ".join(f"{h.comparison} {p_text(h.p)}" for h in mine)
    return escape(f"H={mine[0].omnibus_h:.2f}, {p_text(mine[0].omnibus_p)}; {pairs}")


def polarity_table(analysis: Analysis) -> str:
    header = ["Measure", "midpoint", *(LABELS[g] for g in GROUPS)]
    rows = []
    by_measure: dict[str, list[str]] = {}
    for p in analysis.polarities:
        if p.test == "none":
            mean = f"{p.mean:.2f} " if math.isfinite(p.mean) else ""
            text = f"{mean}{p.polarity} (n={p.n})"
        else:
            text = f"{p.mean:.2f} {p.polarity} ({p.test}, {p_text(p.p)}, n={p.n})"
        css = ' class="sig"' if p.polarity in ("positive", "negative") else ""
        by_measure.setdefault(p.measure, []).append(f"<td{css}>{escape(text)}</td>")
    for m in analysis.table.measures:
        if m.id in by_measure:
            rows.append(
                f"<tr><td><b>{escape(m.label)}</b></td><td class='num'>{m.midpoint:g}</td>"
                f"{''.join(by_measure[m.id])}</tr>"
            )
    caption = (
        "Each group's mean against the scale's midpoint (k + 1) / 2: one-sample t when Shapiro–Wilk"
        " finds the group normal, else the one-sample Wilcoxon signed-rank test (zero_method pratt)."
        " Significantly above: positive; below: negative; otherwise neutral. A group of fewer than"
        f" {MIN_N} is “n too small”: it is not tested."
    )
    return _table(header, rows, caption)


def normality_table(analysis: Analysis) -> str:
    rows = []
    for m in analysis.table.measures:
        cells = []
        for n in (n for n in analysis.normality if n.measure == m.id):
            w = "—" if not math.isfinite(n.w) else f"W={n.w:.3f}, p={n.p:.3f}"
            cells.append(f"<td>{escape(w)} (n={n.n}){' normal' if n.normal else ''}</td>")
        rows.append(f"<tr><td><b>{escape(m.label)}</b></td>{''.join(cells)}</tr>")
    return _table(["Measure", *(LABELS[g] for g in GROUPS)], rows, "Shapiro–Wilk per group.")


def mean_sd(values: Sequence[float]) -> str:
    if not values:
        return "—"
    sd = statistics.stdev(values) if len(values) > 1 else 0.0
    return f"{statistics.fmean(values):.1f} ± {sd:.1f}"


def per_level_table(study: StudyData) -> str:
    """Mean ± SD of each objective measure per condition and level, over the counted sessions."""
    cells: dict[tuple[Condition, int], list[LevelMeasures]] = {}
    for s in study.counted:
        for played in s.levels:
            cells.setdefault((s.condition, played.level), []).append(played)
    rows = []
    for condition in Condition:
        for level_no in sorted(lv for c, lv in cells if c is condition):
            got = cells[(condition, level_no)]
            values = "".join(
                f"<td class='num'>{mean_sd([float(getattr(x, key)) for x in got])}</td>"
                for key, _ in OBJECTIVE_MEASURES
            )
            rows.append(
                f"<tr><td>{LABELS[condition.value]}</td><td class='num'>{level_no}</td>"
                f"<td class='num'>{len(got)}</td>{values}</tr>"
            )
    header = ["Condition", "Level", "n", *(label for _, label in OBJECTIVE_MEASURES)]
    return _table(header, rows, "Mean ± SD per level; time in game seconds spent guessing.")


def means_table(analysis: Analysis) -> str:
    """The numbers behind the bar charts: mean ± 95 % CI half-width per measure and group."""
    rows = []
    for m in analysis.table.measures:
        groups = groups_of(analysis.table.values[m.id])
        cells = []
        for g in GROUPS:
            mean, half = mean_ci95(groups[g])
            text = "—" if not math.isfinite(mean) else f"{mean:.2f}"
            if math.isfinite(half):
                text += f" ± {half:.2f}"
            cells.append(f"<td class='num'>{text} (n={len(groups[g])})</td>")
        rows.append(f"<tr><td><b>{escape(m.label)}</b></td>{''.join(cells)}</tr>")
    return _table(["Measure", *(LABELS[g] for g in GROUPS)], rows, "Mean ± 95 % CI half-width.")


def sessions_section(study: StudyData) -> str:
    counts = {c: sum(1 for s in study.counted if s.condition is c) for c in Condition}
    answered = {c: sum(1 for s in study.counted if s.condition is c and s.answers) for c in Condition}
    rows = [
        f"<tr><td>{LABELS[c.value]}</td><td class='num'>{counts[c]}</td><td class='num'>{answered[c]}</td>"
        f"<td class='num'>{sum(1 for s in study.excluded if s.condition is c)}</td></tr>"
        for c in Condition
    ]
    out = _table(["Condition", "Sessions counted", "with a questionnaire", "excluded"], rows)
    if study.excluded:
        excluded = [
            f"<tr><td>{escape(s.participant)}</td><td>{s.condition.value}</td><td>{escape(s.exclusion)}</td>"
            f"<td class='small'>{escape(str(s.folder))}</td></tr>"
            for s in study.excluded
        ]
        out += "<h3>Excluded sessions</h3>" + _table(
            ["Participant", "Condition", "Reason", "Folder"], excluded
        )
    else:
        out += "<p>No session was excluded.</p>"
    return out


def keying_section(items: Mapping[str, ItemLike], extra_reverse: Collection[str]) -> str:
    reversed_ids = [i for i, item in items.items() if item.reverse or i in extra_reverse]
    listed = ", ".join(reversed_ids) if reversed_ids else "none"
    return (
        "<p>Subjective scores are scale means of the raw answers after inverting reverse-keyed items"
        f" (points + 1 − answer): <b>{escape(listed)}</b>. A composite (RPU, RIM, NM) is the mean of all"
        " its items; a scale is scored only for participants who answered every one of its items.</p>"
    )


@dataclass(frozen=True, slots=True)
class FigureSpec:
    """One figure of the page: its letter (in the order shown), file stem, caption and panels."""

    letter: str
    name: str
    title: str
    panels: tuple[Panel, ...]
    midline: bool

    @property
    def heading(self) -> str:
        return f"{self.letter}) {self.title}"


def figure_specs(table: MeasureTable) -> list[FigureSpec]:
    """The figures there is something to show for, lettered a, b, c … in that order."""
    measures = table.measures
    candidates = [
        (
            "scales",
            "Subjective measures: scales",
            subjective_panels([m for m in measures if m.kind == SUBJECTIVE]),
            True,
        ),
        (
            "subdimensions",
            "Subjective measures: sub-dimensions",
            subjective_panels([m for m in measures if m.kind == SUBJECTIVE_SUB]),
            True,
        ),
        (
            "objective",
            "Objective measures per session (summed over levels)",
            objective_panels(measures),
            False,
        ),
    ]
    shown = [(name, title, panels, mid) for name, title, panels, mid in candidates if panels]
    return [
        FigureSpec(chr(ord("a") + i), name, title, tuple(panels), mid)
        for i, (name, title, panels, mid) in enumerate(shown)
    ]


@dataclass(frozen=True, slots=True)
class RenderedFigure:
    """A figure as the page embeds it: base64 PNG and the CSS size to show it at."""

    spec: FigureSpec
    png_base64: str
    width_px: int
    height_px: int


def _figure(figure: RenderedFigure) -> str:
    title = escape(figure.spec.heading)
    return (
        f'<figure><img alt="{title}" width="{figure.width_px}" height="{figure.height_px}"'
        f' src="data:image/png;base64,{figure.png_base64}"></figure>'
    )


def render_page(
    study: StudyData,
    analysis: Analysis,
    items: Mapping[str, ItemLike],
    extra_reverse: Collection[str],
    sources: Sequence[str],
    with_posthoc: bool,
    figures: Sequence[RenderedFigure],
) -> str:
    measures = analysis.table.measures
    scales = [m for m in measures if m.kind == SUBJECTIVE]
    subs = [m for m in measures if m.kind == SUBJECTIVE_SUB]
    when = dt.datetime.now().astimezone().isoformat(timespec="seconds")
    body = [
        "<h1>AvantSatie study report</h1>",
        f"<p class='small'>Sessions from {escape(', '.join(sources))}; written {when}.</p>",
        "<h2>Sessions</h2>",
        sessions_section(study),
        "<h2>Comparisons</h2>",
        comparison_table(analysis, with_posthoc),
        "<h2>Means with 95 % confidence intervals</h2>",
        *(_figure(f) for f in figures),
        means_table(analysis),
    ]
    if scales or subs:
        body += [
            "<h2>Subjective scales against their midpoint</h2>",
            polarity_table(analysis),
            "<h3>Scoring</h3>",
            keying_section(items, extra_reverse),
        ]
    body += [
        "<h2>Objective measures per level</h2>",
        per_level_table(study),
        "<h2>Normality</h2>",
        normality_table(analysis),
    ]
    return (
        "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>"
        f"<title>AvantSatie study report</title><style>{CSS}</style></head><body>"
        + "\n".join(body)
        + "</body></html>\n"
    )
