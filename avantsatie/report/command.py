"""`python -m avantsatie report DIR [DIR…] [--questionnaires CSV] --out OUT`: argparse setup, handler,
and writing OUT only once everything has been read and computed."""

from __future__ import annotations

import argparse
import importlib.util
import re
import sys
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from avantsatie.errors import EXIT_CONFIG
from avantsatie.files import folder_replaced
from avantsatie.report.inputs import InputError, ItemLike, load_study
from avantsatie.report.measures import ScaleLike, measure_table

if TYPE_CHECKING:  # scipy and matplotlib load only once the input is known to be good
    from avantsatie.report.page import RenderedFigure
    from avantsatie.report.stats import Analysis

FORMATS = ("pdf", "svg")  # the vector formats of `--format` (matplotlib writes both)

DESCRIPTION = """\
The paper's analysis of a study, from its session folders.

Reads every session folder (a folder with summary.json) under the DIRs, and each one's
questionnaire.json where there is one, or the answers of paper forms in --questionnaires CSV
(`participant`, then item ids, as `questionnaire template` writes; an empty cell is unanswered).
Only completed sessions are counted; incomplete and abandoned ones are listed with their reason.

Writes to OUT:
  measures.csv     participant,condition,level,time_s,wrong_hot,wrong_cold,wrong_total
  normality.csv    Shapiro–Wilk per measure and group (erik, ebps, control, enhanced)
  comparisons.csv  erik-control, ebps-control, enhanced-control (erik and ebps pooled), erik-ebps:
                   student-t when both groups are normal (p > 0.05), else mann-whitney-u, two-sided
  polarity.csv     each subjective scale per group against its midpoint (one-sample t or Wilcoxon)
  classes.csv      Strong E-D / Soft E-D / T-D / none, by the paper's definitions (empty: no
                   comparison of the measure could be tested)
  posthoc.csv      Kruskal–Wallis and Dunn (Holm) over erik, ebps, control (unless --no-posthoc)
  report.html      one self-contained page: the comparison table, bar charts with 95 % CIs, the
                   polarity table, the per-level table, the sessions counted and excluded
  figure_*.pdf     with --format pdf (or .svg with svg): each figure of the page as a vector file
                   for a paper, e.g. figure_a_scales.pdf (a, b, c: the figures shown, in order)

OUT is written whole, or not at all: a new or empty OUT is filled; an OUT that holds an earlier
report is refused unless --force, which replaces it whole (no file of the earlier run is left);
an OUT that holds anything else is always refused.
Bad input: one line per problem, `FILE: location: problem (expected …)`, exit 2, nothing written.
Example: python -m avantsatie report sessions/ --out report/ --format pdf
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the `report` command."""
    parser = sub.add_parser(
        "report",
        help="the paper's analysis of the session folders: CSV tables and one HTML page",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=DESCRIPTION,
    )
    parser.add_argument("dirs", nargs="+", type=Path, metavar="DIR", help="folders of session folders")
    parser.add_argument(
        "--questionnaires",
        type=Path,
        default=None,
        metavar="CSV",
        help="answers typed from paper forms (participant, then item ids)",
    )
    parser.add_argument(
        "--out", type=Path, required=True, metavar="OUT", help="folder to write the report to"
    )
    parser.add_argument(
        "--reverse",
        default="",
        metavar="IDS",
        help="also reverse-key these items (comma-separated), e.g. TU1,TU2,TU4 for the reading of TU in"
        " which needing the screen means a less intuitive game",
    )
    parser.add_argument(
        "--no-posthoc", action="store_true", help="leave out the Kruskal–Wallis + Dunn post-hoc column"
    )
    parser.add_argument(
        "--format",
        choices=FORMATS,
        default=None,
        help="also write each figure as a vector file (pdf or svg) beside report.html",
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="replace the earlier report in OUT whole (without it, an OUT holding a report is refused)",
    )


@dataclass(frozen=True, slots=True)
class Report:
    """Every output file's contents, and how many sessions were counted and excluded."""

    files: Mapping[str, str | bytes]
    counted: int
    excluded: int


@dataclass(frozen=True, slots=True)
class Catalogue:
    items: Mapping[str, ItemLike]
    scales: Sequence[ScaleLike]


def catalogue() -> Catalogue:
    """The questionnaire's item and scale catalogue (avantsatie.questionnaire.items)."""
    from avantsatie.questionnaire.items import ITEMS, SCALES

    return Catalogue({item.id: item for item in ITEMS}, SCALES)


def build_report(
    dirs: Sequence[Path],
    cat: Catalogue,
    questionnaires: Path | None = None,
    reverse: Collection[str] = (),
    with_posthoc: bool = True,
    figure_format: str | None = None,
) -> Report:
    """Every output, computed in memory; InputError before anything is computed on bad input."""
    study = load_study(dirs, cat.items, questionnaires)
    # scipy and matplotlib only once the input is known to be good: bad input answers at once.
    from avantsatie.report import page, tables
    from avantsatie.report.stats import analyse

    analysis = analyse(measure_table(study.sessions, cat.scales, cat.items, reverse), with_posthoc)
    files: dict[str, str | bytes] = {
        "measures.csv": tables.measures_csv(study.sessions),
        "normality.csv": tables.normality_csv(analysis),
        "comparisons.csv": tables.comparisons_csv(analysis),
        "polarity.csv": tables.polarity_csv(analysis),
        "classes.csv": tables.classes_csv(analysis),
    }
    if with_posthoc:
        files["posthoc.csv"] = tables.posthoc_csv(analysis)
    rendered, vectors = render_figures(analysis, figure_format)
    files.update(vectors)
    files["report.html"] = page.render_page(
        study, analysis, cat.items, reverse, [str(d) for d in dirs], with_posthoc, rendered
    )
    return Report(files, len(study.counted), len(study.excluded))


def render_figures(
    analysis: Analysis, figure_format: str | None = None
) -> tuple[list[RenderedFigure], dict[str, bytes]]:
    """The page's figures as embedded PNGs, and (with a format) each as a vector file, named by letter."""
    import matplotlib.pyplot as plt

    from avantsatie.report import figures, page

    rendered, vectors = [], {}
    for spec in page.figure_specs(analysis.table):
        fig = figures.bar_figure(analysis.table, spec.panels, spec.heading, spec.midline)
        try:
            rendered.append(page.RenderedFigure(spec, *figures.png_base64(fig)))
            if figure_format is not None:
                vectors[figure_file(spec.letter, spec.name, figure_format)] = figures.vector(
                    fig, figure_format
                )
        finally:
            plt.close(fig)
    return rendered, vectors


REPORT_FILES = frozenset(
    (
        "measures.csv",
        "normality.csv",
        "comparisons.csv",
        "polarity.csv",
        "classes.csv",
        "posthoc.csv",
        "report.html",
    )
)
FIGURE_FILE = re.compile(r"figure_[a-z]_[a-z]+\.(pdf|svg)")


def figure_file(letter: str, name: str, fmt: str) -> str:
    return f"figure_{letter}_{name}.{fmt}"


def is_report_file(name: str) -> bool:
    """A file some run of `report` writes (whatever its options)."""
    return name in REPORT_FILES or FIGURE_FILE.fullmatch(name) is not None


def out_problem(out: Path, force: bool) -> str | None:
    """Why OUT cannot take the report, or None: it is new, empty, or (with --force) an earlier report."""
    if not out.exists():
        return None
    if not out.is_dir():
        return f"{out}: not a folder (expected a folder to write the report to)"
    names = sorted(p.name for p in out.iterdir())
    foreign = [n for n in names if not is_report_file(n)]
    if foreign:
        listed = ", ".join(foreign[:3]) + (", …" if len(foreign) > 3 else "")
        return f"{out}: holds {listed}, not a report (expected a new or empty folder, or an earlier report)"
    if names and not force:
        return f"{out}: holds an earlier report (expected --force to replace it whole, or another OUT)"
    return None


def write_outputs(out: Path, files: Mapping[str, str | bytes]) -> None:
    """The report written whole into a fresh folder, then swapped in for OUT (files.folder_replaced)."""
    with folder_replaced(out) as fresh:
        for name, content in files.items():
            data = content.encode("utf-8") if isinstance(content, str) else content
            (fresh / name).write_bytes(data)


def _reverse_ids(text: str, cat: Catalogue) -> tuple[list[str], list[str]]:
    ids = [t.strip() for t in text.split(",") if t.strip()]
    problems = [
        f"--reverse: {i!r}: unknown item id (expected ids of the questionnaire catalogue)"
        for i in ids
        if i not in cat.items
    ]
    return ids, problems


STUDY_MODULES = ("scipy", "matplotlib", "scikit_posthocs")


def missing_study_extra() -> list[str]:
    """The `study` extra's modules this Python cannot import (found without importing them)."""
    return [name for name in STUDY_MODULES if importlib.util.find_spec(name) is None]


def cmd_report(args: argparse.Namespace) -> int:
    missing = missing_study_extra()
    if missing:
        print(
            f"report: {', '.join(missing)} not installed (expected the study extra:"
            " pip install 'avantsatie[study]', which make install includes)",
            file=sys.stderr,
        )
        return EXIT_CONFIG
    cat = catalogue()
    reverse, problems = _reverse_ids(args.reverse, cat)
    problem = out_problem(args.out, args.force)
    if problem is not None:
        problems.append(problem)
    if args.questionnaires is not None and not args.questionnaires.is_file():
        problems.append(f"{args.questionnaires}: missing (expected a CSV of questionnaire answers)")
    try:
        if problems:
            raise InputError(problems)
        report = build_report(args.dirs, cat, args.questionnaires, reverse, not args.no_posthoc, args.format)
    except InputError as err:
        for line in err.problems:
            print(line, file=sys.stderr)
        return EXIT_CONFIG
    write_outputs(args.out, report.files)
    print(
        f"{report.counted} sessions counted, {report.excluded} excluded;"
        f" report written to {args.out / 'report.html'}"
    )
    return 0
