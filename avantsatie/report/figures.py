"""The report's figures: means with 95 % CIs per measure and group (the paper's bar charts), drawn with
matplotlib's Agg backend (no display): PNG for the page, PDF or SVG for a paper (`report --format`).

Sized for print and for the page at 100 % zoom: the page shows each PNG at its size in inches × 96 CSS
pixels (drawn at twice that for sharp screens), and no text is smaller than 9 pt at that size. One axes per
panel of measures that share a unit and a range, the groups' bars side by side for each measure, each bar
with its n; a CI is clipped to the scale's range and the clipped end marked."""

from __future__ import annotations

import base64
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # after choosing the backend
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from avantsatie.report.measures import OBJECTIVE, Measure, MeasureTable
from avantsatie.report.stats import GROUPS, groups_of, mean_ci95

COLOURS = {"erik": "#9ebbe0", "ebps": "#a5d6a7", "control": "#ef9a9a", "enhanced": "#c9b8e8"}
EDGES = {"erik": "#2f5597", "ebps": "#2e7d32", "control": "#b03a3a", "enhanced": "#5e4596"}
LABELS = {"erik": "C-ERIK", "ebps": "C-EBPS", "control": "C-Control", "enhanced": "C-Enhanced"}
WIDTH = 0.2
TEXT_PT = 9.0  # the smallest text in a figure, at the size it is embedded
TITLE_PT = 11.0
CSS_PX_PER_IN = 96  # how large a browser shows an inch of figure at 100 % zoom
PNG_SCALE = 2  # the PNG has twice the pixels it is shown at
MAX_WIDTH_IN = 10.5
HEIGHT_IN = 4.0  # the page's column (72em of 16 px) is 12 in


@dataclass(frozen=True, slots=True)
class Panel:
    """Measures that share one y axis: its label with the unit, and the range values can take."""

    measures: tuple[Measure, ...]
    ylabel: str
    low: float
    high: float | None  # None: unbounded above (counts, seconds)


def scale_points(measure: Measure) -> int:
    """k of a k-point scale, from its midpoint (k + 1) / 2."""
    assert measure.midpoint is not None
    return round(2 * measure.midpoint - 1)


def subjective_panels(measures: Sequence[Measure]) -> list[Panel]:
    """One panel per response format (6-point Likert, 7-point IOS, 9-point RoSAS), in catalogue order."""
    by_points: dict[int, list[Measure]] = {}
    for m in measures:
        by_points.setdefault(scale_points(m), []).append(m)
    return [
        Panel(tuple(ms), f"mean score (1–{k}, {k}-point scale)", 1.0, float(k)) for k, ms in by_points.items()
    ]


def objective_panels(measures: Sequence[Measure]) -> list[Panel]:
    """Time guessing in seconds; the wrong guesses as counts, both per session (summed over levels)."""
    time = tuple(m for m in measures if m.kind == OBJECTIVE and m.id == "time_s")
    counts = tuple(m for m in measures if m.kind == OBJECTIVE and m.id != "time_s")
    panels = [Panel(time, "time guessing per session (s)", 0.0, None)] if time else []
    if counts:
        panels.append(Panel(counts, "wrong guesses per session (count)", 0.0, None))
    return panels


@dataclass(frozen=True, slots=True)
class Bar:
    """One group's bar for one measure: mean, the CI's ends after clipping, and which end was clipped."""

    n: int
    mean: float
    low: float
    high: float
    clipped_low: bool
    clipped_high: bool


def bar(values: Sequence[float] | np.ndarray, low: float, high: float | None) -> Bar:
    """The mean with its 95 % CI clipped to [low, high]: a CI past the scale's end says nothing there."""
    mean, half = mean_ci95(values)
    n = len(values)
    if not math.isfinite(mean):
        return Bar(n, math.nan, math.nan, math.nan, False, False)
    if not math.isfinite(half):
        return Bar(n, mean, mean, mean, False, False)
    top = math.inf if high is None else high
    lo, hi = mean - half, mean + half
    return Bar(n, mean, max(lo, low), min(hi, top), lo < low, hi > top)


def draw_panel(ax: Axes, table: MeasureTable, panel: Panel, midline: bool) -> bool:
    """Each measure a cluster of one bar per group (from the scale's lowest value), its clipped CI and its
    n; a dashed mark at the scale's midpoint. True when some CI was clipped."""
    x = np.arange(len(panel.measures))
    bars = [
        [bar(groups_of(table.values[m.id])[g], panel.low, panel.high) for m in panel.measures] for g in GROUPS
    ]
    tops = [b.high for row in bars for b in row if math.isfinite(b.high)]
    top = panel.high if panel.high is not None else max([1.0, *tops]) * 1.12
    ax.set_ylim(panel.low, top + (0.06 * (top - panel.low) if panel.high is not None else 0.0))
    clipped = False
    for k, group in enumerate(GROUPS):
        row = bars[k]
        xs = x + (k - 1.5) * WIDTH
        heights = [0.0 if not math.isfinite(b.mean) else b.mean - panel.low for b in row]
        ax.bar(
            xs,
            heights,
            WIDTH,
            bottom=panel.low,
            color=COLOURS[group],
            edgecolor=EDGES[group],
            linewidth=0.8,
            label=LABELS[group],
        )
        ci = [(xi, b) for xi, b in zip(xs, row, strict=True) if math.isfinite(b.mean) and b.high > b.low]
        if ci:  # one errorbar artist per group: a figure of many measures draws in a fraction of the time
            ax.errorbar(
                [xi for xi, _ in ci],
                [b.mean for _, b in ci],
                yerr=[[b.mean - b.low for _, b in ci], [b.high - b.mean for _, b in ci]],
                fmt="none",
                ecolor="#222",
                elinewidth=0.9,
                capsize=2.5,
            )
        for xi, b in zip(xs, row, strict=True):
            for end, at, marker in ((b.clipped_low, b.low, "v"), (b.clipped_high, b.high, "^")):
                if end:
                    clipped = True
                    ax.plot(xi, at, marker=marker, color="#222", markersize=5, clip_on=False)
            ax.text(
                xi,
                panel.low,
                f" n={b.n}",
                rotation=90,
                ha="center",
                va="bottom",
                fontsize=TEXT_PT,
                color="#222",
                bbox={"facecolor": "white", "alpha": 0.75, "edgecolor": "none", "pad": 0.8},
            )
    if midline:
        for i, m in enumerate(panel.measures):
            if m.midpoint is not None:
                ax.hlines(
                    m.midpoint,
                    i - 2 * WIDTH,
                    i + 2 * WIDTH,
                    colors="black",
                    linestyles="dashed",
                    linewidth=0.9,
                )
    ax.set_xticks(x, [m.label for m in panel.measures], fontsize=TEXT_PT + 1)
    ax.set_xlim(-0.5, len(panel.measures) - 0.5)
    ax.set_ylabel(panel.ylabel, fontsize=TEXT_PT)
    ax.tick_params(axis="y", labelsize=TEXT_PT)
    ax.spines[["top", "right"]].set_visible(False)
    return clipped


def bar_figure(table: MeasureTable, panels: Sequence[Panel], title: str, midline: bool = False) -> Figure:
    """The panels side by side, widths by their number of measures, the legend below, `title` on top."""
    widths = [max(1, len(p.measures)) for p in panels]
    width_in = min(MAX_WIDTH_IN, 1.4 + 0.95 * sum(widths) + 0.9 * len(panels))
    fig, axes = plt.subplots(
        1, len(panels), figsize=(width_in, HEIGHT_IN), squeeze=False, gridspec_kw={"width_ratios": widths}
    )
    clipped = False
    for ax, panel in zip(axes[0], panels, strict=True):
        clipped |= draw_panel(ax, table, panel, midline)
    notes = ["bars: mean; whiskers: 95 % CI"]
    if midline:
        notes.append("dashed: the scale's midpoint")
    if clipped:
        notes.append("▲▼: CI clipped at the scale's end")
    fig.legend(
        *axes[0][0].get_legend_handles_labels(),
        fontsize=TEXT_PT,
        loc="lower center",
        ncol=len(GROUPS),
        frameon=False,
        title="; ".join(notes),
        title_fontsize=TEXT_PT,
    )
    fig.suptitle(title, fontsize=TITLE_PT, x=0.01, ha="left")
    # Margins in inches, not tight_layout's extra draw: room for the y label and ticks on the left of
    # each panel, the title above, the tick labels and the legend below.
    fig.subplots_adjust(
        left=0.85 / width_in,
        right=1 - 0.15 / width_in,
        top=1 - 0.6 / HEIGHT_IN,
        bottom=1.15 / HEIGHT_IN,
        wspace=0.95 * len(panels) / max(1.0, width_in - 1.0),
    )
    return fig


def png_base64(fig: Figure) -> tuple[str, int, int]:
    """The figure as base64 PNG, and the CSS size (px) to show it at: inches × 96 (drawn at twice)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=CSS_PX_PER_IN * PNG_SCALE)
    w_in, h_in = fig.get_size_inches()
    return (
        base64.b64encode(buffer.getvalue()).decode("ascii"),
        round(w_in * CSS_PX_PER_IN),
        round(h_in * CSS_PX_PER_IN),
    )


def vector(fig: Figure, fmt: str) -> bytes:
    """The figure as PDF or SVG (text kept as text in SVG, fonts embedded in PDF)."""
    buffer = io.BytesIO()
    with matplotlib.rc_context({"svg.fonttype": "none", "pdf.fonttype": 42}):
        fig.savefig(buffer, format=fmt)
    return buffer.getvalue()
