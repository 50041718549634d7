"""The events of a session as a timeline a researcher can click: each guess with its note, Hot / Cold /
correct and the posture the robot showed for it; screens; nods; the operator's actions; device faults."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

POSTURE_WITHIN_S = 0.5  # a `robot` event this soon after a guess is the posture shown for it


@dataclass(frozen=True, slots=True)
class Item:
    """One mark on the timeline: when (session s), what kind, and its one-line label."""

    t_s: float
    kind: str  # guess, screen, nod, operator, level, session, fault, recording
    label: str
    tone: str = ""  # hot, cold, correct (guesses), for the page's colours

    def as_dict(self) -> dict[str, Any]:
        return {"t": round(self.t_s, 3), "kind": self.kind, "label": self.label, "tone": self.tone}


def timeline(events: Sequence[dict[str, Any]]) -> list[Item]:
    """Every event worth seeking to, in time order."""
    items: list[Item] = []
    for i, e in enumerate(events):
        kind, t = e.get("type"), float(e.get("t", 0.0))
        if kind == "guess":
            posture = _posture_after(events, i, t)
            label = (
                f"L{e.get('level')} P{e.get('part')} #{e.get('note_number')}: {e.get('played_name')}"
                f" ({e.get('assessment', '').title()}, {e.get('distance')} st)"
                + (f" → {posture}" if posture else "")
            )
            items.append(Item(t, "guess", label, str(e.get("assessment", ""))))
        elif kind == "screen":
            where = f" L{e['level']} P{e['part']}" if e.get("level") else ""
            note = f" #{e['note_number']}" if e.get("note_number") else ""
            items.append(Item(t, "screen", f"screen: {e.get('kind')}{where}{note}"))
        elif kind == "robot" and e.get("nod"):
            items.append(Item(t, "nod", "nod"))
        elif kind == "operator":
            items.append(Item(t, "operator", f"operator: {e.get('action')} ({e.get('detail')})"))
        elif kind in ("level_start", "level_end"):
            what = "starts" if kind == "level_start" else f"ends ({e.get('wrong_total')} wrong)"
            items.append(Item(t, "level", f"level {e.get('level')} {e.get('piece')} {what}"))
        elif kind in ("game_start", "start_key", "game_over", "session_end"):
            items.append(Item(t, "session", kind.replace("_", " ") + _reason(e)))
        elif kind in ("robot_offline", "piano_disconnected", "piano_connected"):
            items.append(
                Item(t, "fault", f"{kind.replace('_', ' ')}: {e.get('reason') or e.get('detail', '')}")
            )
    return sorted(items, key=lambda item: item.t_s)


def _posture_after(events: Sequence[dict[str, Any]], index: int, t: float) -> str:
    for e in events[index + 1 :]:
        if float(e.get("t", 0.0)) - t > POSTURE_WITHIN_S:
            break
        if e.get("type") == "robot":
            return str(e.get("expression", ""))
        if e.get("type") == "guess":
            break
    return ""


def _reason(event: dict[str, Any]) -> str:
    return f": {event['reason']}" if event.get("reason") else ""


def session_end_s(events: Sequence[dict[str, Any]]) -> float:
    """The session's last event time (its length in session seconds)."""
    return max((float(e.get("t", 0.0)) for e in events), default=0.0)
