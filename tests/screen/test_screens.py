"""Every projector screen in both languages: legible, inside the screen, nothing overlapping.

The samples are the states the game shows for the configured pieces (render.sample_states), so
these are the real texts, titles and pianos a player sees.
"""

from __future__ import annotations

from pathlib import Path

import pygame
import pytest

from avantsatie.config import Config
from avantsatie.messages import DeviceStatus, ScreenKind, ScreenState
from avantsatie.music.scores import load_pieces
from avantsatie.screen.draw import CONTAINERS, CREAM, FOOTER_H, GOLD, MIN_TEXT_PX, TEAL, Drawn, draw_screen
from avantsatie.screen.layout import FontBook, Placed, overlaps
from avantsatie.screen.piano_drawing import IVORY, piano_key_rects
from avantsatie.screen.render import Sample, render_all_screens, sample_states
from avantsatie.screen.texts import LANGUAGES, ScreenTexts, load_texts

FONTS = FontBook()


@pytest.fixture(scope="module")
def samples(config: Config) -> list[Sample]:
    return sample_states(config, load_pieces(config))


def _draw(size: tuple[int, int], sample: Sample, texts: ScreenTexts) -> tuple[pygame.Surface, Drawn]:
    surface = pygame.Surface(size)
    return surface, draw_screen(surface, sample.state, sample.status, texts, FONTS, t_s=0.0)


def _describe(pairs: list[tuple[Placed, Placed]]) -> list[str]:
    return [f"{a.role} {a.text!r} {tuple(a.rect)} × {b.role} {b.text!r} {tuple(b.rect)}" for a, b in pairs]


def test_samples_cover_every_screen_kind_and_both_levels(samples: list[Sample]) -> None:
    assert {s.state.kind for s in samples} == set(ScreenKind)
    assert {s.state.level for s in samples if s.state.kind is ScreenKind.GUESSING} == {1, 2}
    assert any(not s.status.piano_connected for s in samples) and any(
        not s.status.robot_online for s in samples
    )


@pytest.mark.parametrize("size", [(1920, 1080), (1280, 720), (1024, 768)])
@pytest.mark.parametrize("language", LANGUAGES)
def test_nothing_overlaps_or_runs_off_and_text_is_legible(
    language: str, size: tuple[int, int], samples: list[Sample]
) -> None:
    texts = load_texts(language, min_pages=3)
    screen = pygame.Rect((0, 0), size)
    scale = min(size[0] / 1920, size[1] / 1080)
    content_bottom = size[1] - round(FOOTER_H * size[1] / 1080)
    for sample in samples:
        _, drawn = _draw(size, sample, texts)
        assert drawn.overflows == [], (sample.name, drawn.overflows)
        for items in (drawn.screen, drawn.overlay):
            containers = [item for item in items if item.role in CONTAINERS]
            contents = [item for item in items if item.role not in CONTAINERS]
            assert _describe(overlaps(contents)) == [], sample.name
            assert _describe(overlaps(containers)) == [], sample.name
            for item in contents:  # inside a container or clear of it, never straddling its edge
                for box in containers:
                    assert box.rect.contains(item.rect) or not box.rect.colliderect(item.rect), (
                        sample.name,
                        item,
                    )
            for item in items:
                assert screen.contains(item.rect), (sample.name, item)
                if item.role == "text":
                    assert item.size_px >= round(MIN_TEXT_PX * scale), (sample.name, item)
        for item in drawn.screen:  # the bottom band stays free for the robot-offline banner
            assert item.rect.bottom <= content_bottom, (sample.name, item)


def _texts_of(drawn: Drawn) -> str:
    return " ".join(item.text for item in drawn.screen + drawn.overlay if item.role == "text")


def test_guessing_says_which_note_in_each_language(samples: list[Sample]) -> None:
    sample = next(s for s in samples if s.state.kind is ScreenKind.GUESSING and s.state.note_number == 3)
    _, en = _draw((1920, 1080), sample, load_texts("en"))
    _, pt = _draw((1920, 1080), sample, load_texts("pt"))
    assert "Discover the 3rd note!" in _texts_of(en)
    assert "Descobre a 3.ª nota!" in _texts_of(pt)
    assert "Level 1 of 2" in _texts_of(en) and "Parte" in _texts_of(pt)


def _key_colour(surface: pygame.Surface, drawn: Drawn, state: ScreenState, note: int) -> tuple[int, int, int]:
    piano = next(item.rect for item in drawn.screen if item.role == "piano")
    keys = piano_key_rects(piano, *state.piano_range)
    key = keys.rect(note)
    point = (key.centerx, key.bottom - key.height // 6) if note in keys.white else key.center
    return tuple(surface.get_at(point))[:3]  # type: ignore[return-value]


def _near(a: tuple[int, int, int], b: tuple[int, int, int], tolerance: int = 30) -> bool:
    return all(abs(x - y) <= tolerance for x, y in zip(a, b, strict=True))


def test_replay_lights_each_note_in_turn(config: Config) -> None:
    piece = load_pieces(config)[1]
    part = piece.parts[0]  # has black keys (F#5, C#5)
    texts = load_texts("en")
    for i, note in enumerate(part.notes):
        state = ScreenState(
            ScreenKind.REPLAY,
            level=2,
            level_count=2,
            part=1,
            part_count=4,
            notes=part.notes,
            highlight=i,
            part_length=len(part.notes),
            piano_range=(60, 84),
        )
        surface, drawn = _draw((1920, 1080), Sample("r", state), texts)
        assert _near(_key_colour(surface, drawn, state, note), GOLD), (i, note)
        others = [n for n in (60, 62, 71, 72, 83) if n not in part.notes]
        assert all(_near(_key_colour(surface, drawn, state, n), IVORY) for n in others)


def test_repeat_lights_the_next_key_to_step_on(config: Config) -> None:
    notes = load_pieces(config)[0].parts[1].notes  # G4 F4 E4 D4
    state = ScreenState(
        ScreenKind.REPEAT, level=1, level_count=2, part=2, part_count=4, notes=notes, highlight=2
    )
    surface, drawn = _draw((1920, 1080), Sample("r", state), load_texts("pt"))
    assert _near(_key_colour(surface, drawn, state, notes[2]), TEAL)
    assert _near(_key_colour(surface, drawn, state, notes[0]), IVORY)
    assert "É a tua vez!" in _texts_of(drawn)


def test_start_marks_the_start_key(samples: list[Sample]) -> None:
    sample = samples[0]
    assert sample.state.kind is ScreenKind.START
    surface, drawn = _draw((1920, 1080), sample, load_texts("en"))
    start = sample.state.start_note
    octave_c = start - start % 12
    state = ScreenState(ScreenKind.START, piano_range=(octave_c, octave_c + 16))
    assert _near(_key_colour(surface, drawn, state, start), GOLD)
    assert _near(_key_colour(surface, drawn, state, start + 2), IVORY)
    assert "Step on a D to start!" in _texts_of(drawn)


def test_full_replay_reveals_title_and_composer(samples: list[Sample]) -> None:
    sample = next(s for s in samples if s.state.kind is ScreenKind.FULL_REPLAY and s.state.level == 2)
    _, drawn = _draw((1920, 1080), sample, load_texts("pt"))
    words = _texts_of(drawn)
    assert "Gymnopédie No. 1" in words and "de Erik Satie" in words


def test_overlays_cover_any_screen(samples: list[Sample]) -> None:
    state = samples[0].state
    texts = load_texts("en")
    _, plain = _draw((1920, 1080), Sample("s", state), texts)
    _, down = _draw(
        (1920, 1080), Sample("s", state, DeviceStatus(piano_connected=False, detail="port gone")), texts
    )
    _, offline = _draw((1920, 1080), Sample("s", state, DeviceStatus(robot_online=False)), texts)
    assert plain.overlay == []
    assert "The piano is disconnected" in _texts_of(down) and "port gone" in _texts_of(down)
    assert "Adelino is resting" in _texts_of(offline) and "disconnected" not in _texts_of(offline)
    blind = DeviceStatus(camera_connected=False, camera_detail="camera: no frame for 1 s")
    _, camera = _draw((1920, 1080), Sample("s", state, blind), texts)
    assert "Adelino cannot see" in _texts_of(camera) and "resting" not in _texts_of(camera)


def test_text_colours_stand_out_from_the_background() -> None:
    # Contrast of the main text colours against the darkest and lightest background (WCAG ≥ 7 is AAA).
    def luminance(c: tuple[int, int, int]) -> float:
        def channel(v: int) -> float:
            s = v / 255
            return s / 12.92 if s <= 0.03928 else ((s + 0.055) / 1.055) ** 2.4

        r, g, b = (channel(v) for v in c)
        return 0.2126 * r + 0.7152 * g + 0.0722 * b

    from avantsatie.screen.draw import BG_BOTTOM, BG_TOP

    for colour in (CREAM, GOLD, TEAL):
        for bg in (BG_TOP, BG_BOTTOM):
            ratio = (luminance(colour) + 0.05) / (luminance(bg) + 0.05)
            assert ratio >= 7, (colour, bg, ratio)


def test_render_all_screens_writes_every_sample_as_png(
    config: Config, tmp_path: Path, samples: list[Sample]
) -> None:
    small = config.model_copy(
        update={"screen": config.screen.model_copy(update={"width": 960, "height": 540})}
    )
    files = render_all_screens(small, tmp_path, "pt")
    assert [f.stem for f in files] == [s.name for s in samples]
    for file in files[:3] + files[-3:]:
        assert pygame.image.load(str(file)).get_size() == (960, 540)
