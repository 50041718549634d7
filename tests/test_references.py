"""The repository stands alone (docs/design.md §9 ◆): every file its code, configs and docs name is in it.

Every tracked text file is scanned for the names of files — a path under one of the repository's own
top-level folders (`docs/robot.md`, `avantsatie/data/adelino.toml`), a Markdown file (`README.md`,
`erik.md`), a Markdown link's target — and for pointers that can only lead out of the repository (the
research notes, a design document or a `shared/` folder beside it). A name resolves relative to the file
that holds it or to the repository root; the test fails naming each one that does not.
"""

from __future__ import annotations

import re
import subprocess
from collections.abc import Iterator
from pathlib import Path

from tests.conftest import REPO

TEXT_SUFFIXES = {
    ".py",
    ".md",
    ".toml",
    ".txt",
    ".cfg",
    ".ini",
    ".yml",
    ".yaml",
    ".json",
    ".sh",
    ".html",
    ".css",
}
TEXT_NAMES = {"Makefile", "run", ".gitignore"}
TOP_FOLDERS = ("avantsatie", "tests", "benchmarks", "docs", ".ci")
FILE_SUFFIXES = r"(?:py|md|toml|txt|csv|json|png|html|cfg|ini|yml|yaml)"
# A path inside one of the repository's folders, or a Markdown file named without a folder. A path under
# a folder this repository does not have (`specs/project_overview.md`) is another repository's file, cited
# with that repository; so is a name followed by its repository in parentheses, `x.md (owner/repo)`.
FILE_NAME = re.compile(
    r"(?<![\w/.-])((?:\.\./|\./)*(?:"
    + "|".join(re.escape(t) for t in TOP_FOLDERS)
    + r")/[\w./-]*\."
    + FILE_SUFFIXES
    + r"|(?:\.\./|\./)*[\w.-]+\.md)(?![\w/-])(?! \([\w-]+/[\w.-]+\))"
)
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)\s]*)?\)")
# Pointers that lead out of the repository whatever follows them.
OUTSIDE = re.compile(r"(?<![\w/])(?:research/|research §|DESIGN\.md|\.\./shared\b|/work/shared|seed/\d)")
SKIP = {Path(__file__).resolve()}


def tracked_text_files() -> list[Path]:
    try:
        out = subprocess.run(
            ["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=True, text=True
        ).stdout
        names = [n for n in out.split("\0") if n]
    except (OSError, subprocess.CalledProcessError):  # not a git checkout (an sdist): every file then
        names = [
            str(p.relative_to(REPO))
            for p in REPO.rglob("*")
            if p.is_file()
            and not any(part.startswith(".") and part != ".ci" for part in p.relative_to(REPO).parts)
        ]
    files = [REPO / n for n in names]
    return [
        f
        for f in files
        if f.is_file() and (f.suffix in TEXT_SUFFIXES or f.name in TEXT_NAMES) and f.resolve() not in SKIP
    ]


def names_in(line: str, markdown: bool = True) -> Iterator[str]:
    for match in FILE_NAME.finditer(line):
        if not OUTSIDE.match(match.group(1)):  # reported once, as a pointer out
            yield match.group(1)
    for match in LINK.finditer(line) if markdown else ():
        target = match.group(1)
        if "://" not in target and not target.startswith("mailto:") and not OUTSIDE.match(target):
            yield target


def placeholder(name: str) -> bool:
    """A pattern or a placeholder, not a file: `assets/scores/*.toml`, `DIR/config.toml`, `<name>.md`."""
    return any(c in name for c in "*<>{}$") or name.split("/")[0].isupper()


def resolves(name: str, holder: Path) -> bool:
    name = name.rstrip(".,;:")
    return (holder.parent / name).exists() or (REPO / name).exists()


def missing_references() -> list[str]:
    problems = []
    for path in tracked_text_files():
        rel = path.relative_to(REPO)
        try:
            lines = path.read_text(encoding="utf-8").splitlines()
        except UnicodeDecodeError:
            continue
        for number, line in enumerate(lines, start=1):
            for match in OUTSIDE.finditer(line):
                problems.append(f"{rel}:{number}: {match.group(0)!r} points outside the repository")
            for name in names_in(line, path.suffix == ".md"):
                if not placeholder(name) and not resolves(name, path):
                    problems.append(f"{rel}:{number}: {name!r} is not in the repository")
    return problems


def test_every_file_the_repository_names_is_in_it() -> None:
    problems = missing_references()
    assert not problems, "\n" + "\n".join(problems)


def test_the_check_finds_what_it_is_for(tmp_path: Path) -> None:
    """The patterns themselves: a pointer out and a missing file are caught, real names pass."""
    assert OUTSIDE.search("see research/erik.md §1.7") and OUTSIDE.search("(DESIGN.md §8 ◆)")
    assert OUTSIDE.search("../shared/DESIGN.md") and OUTSIDE.search("what research §1.1.2 lists")
    assert not OUTSIDE.search("a researcher runs a study")
    assert list(names_in("[docs/robot.md](docs/robot.md#x) and avantsatie/data/adelino.toml")) == [
        "docs/robot.md",
        "docs/robot.md",
        "avantsatie/data/adelino.toml",
        "docs/robot.md",
    ]
    assert resolves("docs/robot.md", REPO / "README.md") and resolves("erik.md", REPO / "docs" / "robot.md")
    assert not resolves("docs/nothing.md", REPO / "README.md")
    assert placeholder("DIR/config.toml") and placeholder("assets/scores/*.toml")
    # another repository's files, cited as such, are not this repository's to hold
    assert (
        list(names_in("`specs/project_overview.md` gives …, docs/en/dxl/protocol2.md (ROBOTIS-GIT/emanual)"))
        == []
    )
    assert list(names_in("the Nutty Motion Filter (erik.md §1.8)")) == ["erik.md"]
    assert list(names_in("x = f[0](args)", markdown=False)) == []
