"""Per-language screen texts (assets/screens/<lang>.toml), validated, with ordinals per language.

Every text is a template whose `{placeholders}` the game fills in; the schema below says which
placeholders each text may use and which it must use, so a typo in a translation is a start-up
error naming the file and the key, never a blank or a crash on screen.
"""

from __future__ import annotations

import string
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from avantsatie.config import PACKAGE_DATA, Config, read_toml
from avantsatie.errors import ConfigError

TEXTS_DIR = PACKAGE_DATA / "assets" / "screens"
LANGUAGES = ("en", "pt")


@dataclass(frozen=True, slots=True)
class Slot:
    """What a text may use: `allowed` placeholders, of which `required` must appear."""

    allowed: frozenset[str] = frozenset()
    required: frozenset[str] = frozenset()


def _slot(allowed: str = "", required: str = "") -> Slot:
    return Slot(frozenset(allowed.split()), frozenset(required.split()))


_LEVEL = "level level_count part part_count"
# section → key → what the text may contain. Instruction pages and note names are checked apart.
SCHEMA: dict[str, dict[str, Slot]] = {
    "common": {
        "level": _slot(_LEVEL, "level"),
        "part": _slot(_LEVEL, "part"),
    },
    "start": {
        "title": _slot(),
        "prompt": _slot("key", "key"),
        "hint": _slot("key"),
    },
    "instructions": {
        "page": _slot("page page_count", "page"),
    },
    "guessing": {
        "prompt": _slot("ordinal", "ordinal"),
        "found": _slot("found part_length", "found"),
    },
    "replay": {
        "heading": _slot(_LEVEL),
        "body": _slot(_LEVEL),
    },
    "repeat": {
        "heading": _slot(_LEVEL),
        "body": _slot(_LEVEL),
    },
    "full_replay": {
        "heading": _slot(_LEVEL),
        "composer": _slot("composer", "composer"),
        "body": _slot(_LEVEL),
    },
    "level_complete": {
        "heading": _slot("level level_count", "level"),
        "next": _slot("next_level level_count", "next_level"),
        "last": _slot("level level_count"),
    },
    "closing": {
        "heading": _slot(),
        "body": _slot(),
    },
    "overlays": {
        "piano_disconnected": _slot(),
        "piano_disconnected_body": _slot(),
        "robot_offline": _slot(),
        "camera_down": _slot(),
        "out_of_order": _slot(),
        "out_of_order_body": _slot(),
    },
    "operator": {
        "paused": _slot(),
        "paused_body": _slot("key", "key"),
        "help_title": _slot(),
        "help_help": _slot("key", "key"),
        "help_pause": _slot("key", "key"),
        "help_robot": _slot("key", "key"),
        "help_abort": _slot("key", "key"),
        "help_next": _slot("key", "key"),
        "help_quit": _slot("key", "key"),
        "session": _slot("session participant condition", "session participant"),
    },
}
_TOP_KEYS = {"language", "note_names", *SCHEMA}
_PAGE_KEYS = {"title", "body"}


def ordinal_en(n: int) -> str:
    """1st, 2nd, 3rd, 4th … 11th, 12th, 13th … 21st, 22nd …"""
    if 11 <= n % 100 <= 13:
        return f"{n}th"
    return f"{n}{ {1: 'st', 2: 'nd', 3: 'rd'}.get(n % 10, 'th') }"


def ordinal_pt(n: int) -> str:
    """Portuguese feminine ordinal (a nota is feminine): 1.ª, 2.ª, … (Acordo Ortográfico form)."""
    return f"{n}.ª"


ORDINALS: dict[str, Callable[[int], str]] = {"en": ordinal_en, "pt": ordinal_pt}


@dataclass(frozen=True, slots=True)
class InstructionPage:
    title: str
    body: str


@dataclass(frozen=True, slots=True)
class ScreenTexts:
    """The validated texts of one language; `text()` fills a template in."""

    language: str
    templates: Mapping[str, str]  # "section.key" → template
    pages: tuple[InstructionPage, ...]
    note_names: tuple[str, ...]  # 12 names, C first
    source: Path

    def text(self, name: str, /, **values: Any) -> str:
        """The text `section.key` with its placeholders filled in (extra values are ignored).

        Raises:
            KeyError: a placeholder the schema allows was not given (a bug in the caller).
        """
        return self.templates[name].format_map(values)

    def ordinal(self, n: int) -> str:
        return ORDINALS[self.language](n)

    def note(self, midi: int) -> str:
        """Name of the note's pitch class in this language (no octave), e.g. `Ré` for 62 in Portuguese."""
        return self.note_names[midi % 12]

    def all_strings(self) -> list[str]:
        """Every text as it could appear (templates and pages), for glyph and layout checks."""
        out = list(self.templates.values()) + list(self.note_names)
        for page in self.pages:
            out += [page.title, page.body]
        return out


def _placeholders(template: str) -> set[str] | None:
    """Names used in `{…}`; None when the braces are malformed."""
    try:
        return {name for _, name, _, _ in string.Formatter().parse(template) if name is not None}
    except ValueError:
        return None


def parse_texts(file: Path, data: dict[str, Any], min_pages: int = 1) -> ScreenTexts:
    """Validate one language file's data.

    Raises:
        ConfigError: one `FILE: location: what (expected …)` line per problem.
    """
    problems: list[str] = []

    def bad(where: str, what: str) -> None:
        problems.append(f"{file}: {where}: {what}")

    for key in sorted(set(data) - _TOP_KEYS):
        bad(key, f"unknown key (expected one of: {', '.join(sorted(_TOP_KEYS))})")

    language = data.get("language")
    if language not in ORDINALS:
        bad("language", f"{language!r} is not a supported language (expected one of: {', '.join(ORDINALS)})")
        language = "en"

    templates: dict[str, str] = {}
    for section, slots in SCHEMA.items():
        table = data.get(section)
        if not isinstance(table, dict):
            what = "missing" if table is None else f"{table!r} is not a table"
            bad(section, f"{what} (expected a [{section}] table with keys: {', '.join(slots)})")
            continue
        for key in sorted(set(table) - set(slots) - ({"pages"} if section == "instructions" else set())):
            bad(f"{section}.{key}", f"unknown key (expected one of: {', '.join(slots)})")
        for key, slot in slots.items():
            where = f"{section}.{key}"
            value = table.get(key)
            if value is None:
                bad(where, "missing (expected a text)")
                continue
            if not isinstance(value, str) or not value.strip():
                bad(where, f"{value!r} is not a text (expected a non-empty string)")
                continue
            used = _placeholders(value)
            if used is None:
                bad(
                    where,
                    f"{value!r} has unbalanced braces (expected {{name}} placeholders, or {{{{ for a brace)",
                )
                continue
            for name in sorted(used - slot.allowed):
                allowed = ", ".join(f"{{{n}}}" for n in sorted(slot.allowed)) or "no placeholders"
                bad(where, f"uses {{{name}}}, which the game does not fill in here (expected {allowed})")
            for name in sorted(slot.required - used):
                bad(where, f"does not use {{{name}}} (expected it in the text: the game fills it in)")
            templates[where] = value

    pages = _parse_pages(data.get("instructions"), min_pages, bad)

    names = data.get("note_names")
    if not (
        isinstance(names, list) and len(names) == 12 and all(isinstance(n, str) and n.strip() for n in names)
    ):
        bad(
            "note_names",
            f'{names!r} is not 12 names (expected 12 note names from C to B, e.g. ["C", "C#", …])',
        )
        names = []

    if problems:
        raise ConfigError(problems)
    return ScreenTexts(
        language=str(language),
        templates=templates,
        pages=pages,
        note_names=tuple(str(n) for n in names),
        source=file,
    )


def _parse_pages(table: Any, min_pages: int, bad: Callable[[str, str], None]) -> tuple[InstructionPage, ...]:
    if not isinstance(table, dict):
        return ()
    raw = table.get("pages")
    if not isinstance(raw, list) or not raw:
        bad(
            "instructions.pages",
            "missing or empty (expected [[instructions.pages]] tables with title and body)",
        )
        return ()
    pages: list[InstructionPage] = []
    for i, page in enumerate(raw):
        where = f"instructions.pages[{i}]"
        if not isinstance(page, dict):
            bad(where, f'{page!r} is not a table (expected title = "…" and body = "…")')
            continue
        for key in sorted(set(page) - _PAGE_KEYS):
            bad(f"{where}.{key}", f"unknown key (expected one of: {', '.join(sorted(_PAGE_KEYS))})")
        ok = True
        for key in sorted(_PAGE_KEYS):
            value = page.get(key)
            if not isinstance(value, str) or not value.strip():
                what = "missing" if value is None else f"{value!r} is not a text"
                bad(f"{where}.{key}", f"{what} (expected a non-empty string)")
                ok = False
            elif _placeholders(value):
                bad(f"{where}.{key}", "uses placeholders (expected plain text: pages are shown as written)")
                ok = False
        if ok:
            pages.append(InstructionPage(title=page["title"], body=page["body"]))
    if len(raw) < min_pages:
        bad(
            "instructions.pages",
            f"{len(raw)} pages (expected at least {min_pages}, the game's instruction_pages in the config)",
        )
    return tuple(pages)


def texts_file(language: str, folder: Path = TEXTS_DIR) -> Path:
    return folder / f"{language}.toml"


def load_texts(language: str, folder: Path = TEXTS_DIR, min_pages: int = 1) -> ScreenTexts:
    """Read and validate `<folder>/<language>.toml`.

    Raises:
        ConfigError: the file is missing or invalid, one line per problem.
    """
    if language not in LANGUAGES:
        expected = ", ".join(LANGUAGES)
        raise ConfigError(
            [f"{folder}: language: {language!r} is not a screen language (expected one of: {expected})"]
        )
    file = texts_file(language, folder)
    texts = parse_texts(file, read_toml(file), min_pages)
    if texts.language != language:
        raise ConfigError(
            [f"{file}: language: says {texts.language!r} (expected {language!r}, the file's name)"]
        )
    return texts


def texts_for(config: Config, language: str | None = None, folder: Path = TEXTS_DIR) -> ScreenTexts:
    """The texts of `language` (default: the config's game.language), with enough instruction pages."""
    return load_texts(language or config.game.language, folder, config.game.instruction_pages)


def check_texts(config: Config, folder: Path = TEXTS_DIR) -> list[str]:
    """Problems in every language's texts (for `python -m avantsatie check`); empty when all is well."""
    problems: list[str] = []
    for language in LANGUAGES:
        try:
            load_texts(language, folder, config.game.instruction_pages)
        except ConfigError as err:
            problems.extend(err.problems)
    return problems
