"""The study's objective measures per level (docs/design.md §5), and their recount from a session's events."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass
from typing import Any


@dataclass(frozen=True, slots=True)
class LevelMeasures:
    """Measured during Guessing only: time spent guessing and the wrong guesses, Hot and Cold."""

    level: int
    piece: str
    time_s: float = 0.0
    wrong_hot: int = 0
    wrong_cold: int = 0
    correct: int = 0

    @property
    def wrong_total(self) -> int:
        return self.wrong_hot + self.wrong_cold

    def as_dict(self) -> dict[str, Any]:
        data = asdict(self)
        data["time_s"] = round(self.time_s, 6)
        data["wrong_total"] = self.wrong_total
        return data


def recount(events: Iterable[Mapping[str, Any]]) -> list[LevelMeasures]:
    """Rebuild the measures from events.jsonl alone: `guess` events and guessing start/end times."""
    levels: dict[int, dict[str, Any]] = {}
    open_since: dict[int, float] = {}
    for event in events:
        kind = event.get("type")
        if kind == "level_start":
            levels[event["level"]] = {
                "piece": event["piece"],
                "time_s": 0.0,
                "hot": 0,
                "cold": 0,
                "correct": 0,
            }
        elif kind == "guessing_start":
            open_since[event["level"]] = event["t"]
        elif kind == "guessing_end":
            start = open_since.pop(event["level"])
            levels[event["level"]]["time_s"] += event["t"] - start
        elif kind == "guess":
            key = {"correct": "correct", "hot": "hot", "cold": "cold"}[event["assessment"]]
            levels[event["level"]][key] += 1
    return [
        LevelMeasures(level, d["piece"], d["time_s"], d["hot"], d["cold"], d["correct"])
        for level, d in sorted(levels.items())
    ]
