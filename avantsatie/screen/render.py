"""Every projector screen to PNG, headless: what `python -m avantsatie screens --out DIR` writes.

The states are those the game shows for the configured pieces (levels 1 and 2 from the real
scores), so the pictures are what a player sees, including the device overlays.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from avantsatie.config import Config
from avantsatie.messages import DeviceStatus, ScreenKind, ScreenState
from avantsatie.music.keys import KeyLayout
from avantsatie.music.scores import Piece, load_pieces
from avantsatie.notes import parse_pitch_class
from avantsatie.screen.texts import texts_for

logger = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class Sample:
    """One picture: a file name, the game state and the devices' status."""

    name: str
    state: ScreenState
    status: DeviceStatus = field(default_factory=DeviceStatus)


def start_note(config: Config) -> int:
    """The start pitch class nearest the middle of the floor piano (the key the icon shows)."""
    layout = KeyLayout(config.piano)
    pc = parse_pitch_class(config.game.start_pitch_class)
    middle = (config.piano.lowest_midi + config.piano.highest_midi) // 2
    return min((n for n in layout.notes if n % 12 == pc), key=lambda n: abs(n - middle), default=middle)


def sample_states(config: Config, pieces: tuple[Piece, ...]) -> list[Sample]:
    """Every screen kind, a few guessing/replay variants on levels 1 and 2, and the overlays."""
    piano_range = (config.piano.lowest_midi, config.piano.highest_midi)
    common: dict[str, Any] = {"start_note": start_note(config), "piano_range": piano_range}
    pages = config.game.instruction_pages
    samples = [Sample("01_start", ScreenState(ScreenKind.START, **common))]
    samples += [
        Sample(
            f"02_instructions_{p}", ScreenState(ScreenKind.INSTRUCTIONS, page=p, page_count=pages, **common)
        )
        for p in range(1, pages + 1)
    ]
    n_levels = len(pieces)
    for level, piece in enumerate(pieces[:2], start=1):
        inside: dict[str, Any] = {
            **common,
            "level": level,
            "level_count": n_levels,
            "part_count": len(piece.parts),
        }
        last_part = len(piece.parts)
        for part_no in sorted({1, last_part}):
            part = piece.parts[part_no - 1]
            for found in sorted({0, len(part.notes) // 2, len(part.notes) - 1}):
                samples.append(
                    Sample(
                        f"l{level}_p{part_no}_guessing_{found + 1}",
                        ScreenState(
                            ScreenKind.GUESSING,
                            part=part_no,
                            note_number=found + 1,
                            part_length=len(part.notes),
                            found=part.notes[:found],
                            **inside,
                        ),
                    )
                )
        part = max(
            piece.parts, key=lambda p: (any(n % 12 in (1, 3, 6, 8, 10) for n in p.notes), len(p.notes))
        )
        part_no = piece.parts.index(part) + 1
        for i in sorted({0, len(part.notes) - 1}):
            samples.append(
                Sample(
                    f"l{level}_p{part_no}_replay_{i + 1}",
                    ScreenState(
                        ScreenKind.REPLAY,
                        part=part_no,
                        notes=part.notes,
                        highlight=i,
                        part_length=len(part.notes),
                        **inside,
                    ),
                )
            )
        samples.append(
            Sample(
                f"l{level}_p{part_no}_repeat_2",
                ScreenState(
                    ScreenKind.REPEAT,
                    part=part_no,
                    notes=part.notes,
                    highlight=min(1, len(part.notes) - 1),
                    part_length=len(part.notes),
                    **inside,
                ),
            )
        )
        samples.append(
            Sample(
                f"l{level}_full_replay",
                ScreenState(
                    ScreenKind.FULL_REPLAY,
                    part=last_part,
                    notes=piece.notes,
                    highlight=len(piece.notes) // 3,
                    title=piece.title,
                    composer=piece.composer,
                    part_length=piece.note_count,
                    **inside,
                ),
            )
        )
        samples.append(
            Sample(
                f"l{level}_level_complete",
                ScreenState(
                    ScreenKind.LEVEL_COMPLETE,
                    part=last_part,
                    title=piece.title,
                    composer=piece.composer,
                    **inside,
                ),
            )
        )
    samples.append(Sample("99_closing", ScreenState(ScreenKind.CLOSING, **common)))
    first = pieces[0]
    guessing = next(s.state for s in samples if s.state.kind is ScreenKind.GUESSING)
    samples.append(
        Sample(
            "overlay_piano_disconnected",
            guessing,
            DeviceStatus(piano_connected=False, detail=f"MIDI input '{config.piano.port_pattern}' not found"),
        )
    )
    samples.append(Sample("overlay_robot_offline", guessing, DeviceStatus(robot_online=False)))
    samples.append(Sample("overlay_out_of_order", guessing, DeviceStatus(out_of_order=True)))
    samples.append(
        Sample(
            "overlay_camera_down",
            guessing,
            DeviceStatus(camera_connected=False, camera_detail="camera: no frame for 1 s"),
        )
    )
    samples.append(
        Sample(
            "overlay_both",
            ScreenState(
                ScreenKind.REPEAT,
                level=1,
                level_count=n_levels,
                part=1,
                part_count=len(first.parts),
                notes=first.parts[0].notes,
                highlight=0,
                **common,
            ),
            DeviceStatus(piano_connected=False, robot_online=False, detail="FloorPiano MIDI 1: unplugged"),
        )
    )
    return samples


def render_all_screens(config: Config, out_dir: Path, language: str | None = None) -> list[Path]:
    """Render every screen at config.screen.width × height to `out_dir/<name>.png`; returns the files.

    Raises:
        ConfigError: the texts or the scores are invalid.
    """
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    import pygame

    from avantsatie.screen.draw import draw_screen
    from avantsatie.screen.layout import FontBook

    texts = texts_for(config, language)
    pieces = load_pieces(config)
    out_dir.mkdir(parents=True, exist_ok=True)
    pygame.font.init()
    fonts = FontBook()
    surface = pygame.Surface((config.screen.width, config.screen.height))
    written = []
    for sample in sample_states(config, pieces):
        draw_screen(surface, sample.state, sample.status, texts, fonts, t_s=0.2)
        path = out_dir / f"{sample.name}.png"
        pygame.image.save(surface, str(path))
        written.append(path)
    logger.info("wrote %d screens (%s) to %s", len(written), texts.language, out_dir)
    return written
