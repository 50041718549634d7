"""The two shipped configs stay one installation: adelino.toml is config.toml with the Adelino board's
[servos] (a key added to config.toml and forgotten there would run the paper's robot on a default)."""

from __future__ import annotations

import re

from avantsatie.config import DEFAULT_CONFIG, load_config
from tests.conftest import ADELINO_CONFIG

TABLE = re.compile(r"^\[\[?([A-Za-z0-9_.]+)\]?\]", re.MULTILINE)


def tables(text: str) -> list[tuple[str, str]]:
    """(table name, its text to the next table) in file order; the preamble before the first is left out."""
    starts = [(m.start(), m.group(1)) for m in TABLE.finditer(text)]
    ends = [s for s, _ in starts[1:]] + [len(text)]
    return [(name, text[start:end]) for (start, name), end in zip(starts, ends, strict=True)]


def outside_servos(text: str) -> list[tuple[str, str]]:
    return [(name, body) for name, body in tables(text) if name.split(".")[0] != "servos"]


def test_adelino_toml_is_config_toml_but_for_its_servos() -> None:
    dynamixel = outside_servos(DEFAULT_CONFIG.read_text(encoding="utf-8"))
    adelino = outside_servos(ADELINO_CONFIG.read_text(encoding="utf-8"))
    assert [n for n, _ in adelino] == [n for n, _ in dynamixel], "the same tables, in the same order"
    for (name, expected), (_, got) in zip(dynamixel, adelino, strict=True):
        assert got == expected, f"adelino.toml [{name}] differs from config.toml's (copy it over)"


def test_both_shipped_configs_load_with_their_protocol() -> None:
    assert load_config(DEFAULT_CONFIG).servos.protocol == "dynamixel"
    assert load_config(ADELINO_CONFIG).servos.protocol == "adelino"
