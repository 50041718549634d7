"""Benchmark: `python -m avantsatie report` over a synthetic study (target: 1 000 sessions in ≤ 10 s).

The study is written to a temporary folder first (not timed): session folders by the game's own
SessionLog and questionnaire.json by the questionnaire's own store, every item answered, a few abandoned
sessions among them. Then the command runs as a researcher runs it, in a fresh process (imports of
scipy, matplotlib and scikit-posthocs included), once with and once without the post-hoc column; and
in-process, phase by phase, to show where the time goes.

    python benchmarks/report_bench.py [--sessions 1000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from avantsatie.report.command import build_report, catalogue, render_figures, write_outputs
from avantsatie.report.inputs import load_study
from avantsatie.report.measures import measure_table
from avantsatie.report.synthetic import write_study


def run_command(study: Path, out: Path, *extra: str) -> tuple[float, float]:
    """(wall seconds, CPU seconds) of one run; CPU time does not grow when other work shares the cores."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "avantsatie", "report", str(study), "--out", str(out), "--force", *extra],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def phases(study: Path, out: Path) -> list[tuple[str, float]]:
    from avantsatie.report import page, stats

    cat = catalogue()
    times = []
    t = time.perf_counter()
    data = load_study([study], cat.items)
    times.append(("read sessions + questionnaires", time.perf_counter() - t))
    t = time.perf_counter()
    table = measure_table(data.sessions, cat.scales, cat.items)
    analysis = stats.analyse(table, with_posthoc=False)
    times.append(("measures + the paper's tests", time.perf_counter() - t))
    t = time.perf_counter()
    for measure in table.measures:
        stats.posthoc(measure.id, stats.groups_of(table.values[measure.id]))
    times.append(("post-hoc (Kruskal–Wallis + Dunn)", time.perf_counter() - t))
    t = time.perf_counter()
    rendered, _ = render_figures(analysis)
    page.render_page(data, analysis, cat.items, (), [str(study)], False, rendered)
    times.append(("report.html (3 figures)", time.perf_counter() - t))
    t = time.perf_counter()
    write_outputs(out, build_report([study], cat, with_posthoc=False).files)
    times.append(("whole build + write, warm", time.perf_counter() - t))
    return times


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--sessions", type=int, default=1000, help="completed sessions in all (default 1000)")
    parser.add_argument("--repeat", type=int, default=3, help="runs of the command per variant (median)")
    args = parser.parse_args()
    per_condition = max(1, round(args.sessions / 3))
    with tempfile.TemporaryDirectory() as scratch:
        root = Path(scratch) / "study"
        start = time.perf_counter()
        folders = write_study(root, per_condition, seed=7, abandoned=max(1, per_condition // 50))
        setup = time.perf_counter() - start
        out = Path(scratch) / "out"
        print(
            f"{len(folders)} session folders ({3 * per_condition} completed), written in {setup:.1f} s;"
            f" {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}"
        )
        print()
        print("| run (fresh process, median) | wall s | CPU s | target |")
        print("|---|---|---|---|")
        for label, extra in (("report (with post-hoc)", ()), ("report --no-posthoc", ("--no-posthoc",))):
            runs = [run_command(root, out, *extra) for _ in range(args.repeat)]
            wall = statistics.median(w for w, _ in runs)
            cpu = statistics.median(c for _, c in runs)
            print(f"| {label} | {wall:.2f} | {cpu:.2f} | ≤ 10 |")
        print()
        print("| phase (in process, imports done) | seconds |")
        print("|---|---|")
        for label, seconds in phases(root, out):
            print(f"| {label} | {seconds:.2f} |")


if __name__ == "__main__":
    main()
