"""`python -m avantsatie review SESSION --out DIR`: DIR/review.html and its videos (webcam, robot, screen),
written whole: into a fresh folder, swapped in for DIR at the end (an earlier review only with --force)."""

from __future__ import annotations

import argparse
import shutil
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from avantsatie.config import Config
from avantsatie.errors import EXIT_CONFIG, ConfigError
from avantsatie.files import folder_replaced
from avantsatie.music.scores import Piece

WEBCAM_MIME = {".mp4": "video/mp4", ".webm": "video/webm"}
VIDEOS = ("webcam", "robot", "screen")
REVIEW_FILES = frozenset({"review.html"} | {f"{video}{suffix}" for video in VIDEOS for suffix in WEBCAM_MIME})


def add_parser(sub: argparse._SubParsersAction) -> None:
    review = sub.add_parser(
        "review",
        help="a session seen again: webcam, robot and screen videos in sync over a clickable event timeline",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Write DIR/review.html and its videos beside it: the webcam's video (when the session\n"
        "was filmed, [recording] video = true), the robot drawn from servo_goals.csv, and the projector\n"
        "screen drawn from the events, side by side and in sync (the session's time); under them every\n"
        "guess (note, Hot/Cold, the posture shown), screen, nod and operator action: click one to seek\n"
        "every video there. Open the page in a browser; it needs no network.\n"
        "DIR is written whole: a new or empty DIR is filled; one that holds an earlier review is refused\n"
        "unless --force, which replaces it whole (no file of the earlier review is left); one that holds\n"
        "anything else is always refused.\n"
        "Example: python -m avantsatie review sessions/20261213-142501_P07_erik --out review-P07",
    )
    review.add_argument("session", type=Path, metavar="SESSION", help="a session folder (holds events.jsonl)")
    review.add_argument("--out", type=Path, required=True, metavar="DIR", help="where to write review.html")
    review.add_argument(
        "--force",
        action="store_true",
        help="replace the earlier review in DIR whole (without it, a DIR holding a review is refused)",
    )
    review.add_argument("--fps", type=float, default=5.0, help="frames per second of the drawn videos (5)")
    review.add_argument(
        "--width", type=int, default=800, metavar="PX", help="width of the drawn videos (800; 16:9)"
    )
    review.add_argument(
        "--config",
        type=Path,
        default=None,
        metavar="FILE",
        help="the configuration the session ran with (default: ./config.toml if present, else the"
        " packaged one)",
    )
    review.add_argument("--lang", choices=["en", "pt"], default=None, help="language of the drawn screens")


def _error(line: str) -> int:
    print(line, file=sys.stderr)
    return EXIT_CONFIG


def cmd_review(args: argparse.Namespace, load: Callable[[], tuple[Config, tuple[Piece, ...]]]) -> int:
    from avantsatie.game.session import SessionFileError, read_events

    folder: Path = args.session
    if not (folder / "events.jsonl").is_file():
        return _error(
            f"{folder}: no events.jsonl (expected a session folder, e.g. sessions/<date>_<id>_<cond>)"
        )
    if not 1.0 <= args.fps <= 60.0:
        return _error(f"--fps: {args.fps:g} (expected 1 to 60)")
    if not 320 <= args.width <= 3840:
        return _error(f"--width: {args.width} (expected 320 to 3840 px)")
    try:
        events = read_events(folder)
        config, pieces = load()
    except SessionFileError as err:
        return _error(str(err))
    except ConfigError as err:
        return _error(err.problems[0])
    if not events:
        return _error(f"{folder / 'events.jsonl'}: no events (expected a session's events)")
    problem = out_problem(args.out, args.force)
    if problem is not None:
        return _error(problem)
    try:
        with folder_replaced(args.out) as fresh:
            page = write_review(folder, events, config, pieces, fresh, args.fps, args.width, args.lang)
    except ValueError as err:
        return _error(str(err))
    except OSError as err:
        return _error(f"--out {args.out}: {err.strerror} (expected a folder this user can write)")
    print(f"review written to {args.out / page.name}")
    return 0


def out_problem(out: Path, force: bool) -> str | None:
    """Why DIR cannot take the review, or None: it is new, empty, or (with --force) an earlier review."""
    if not out.exists():
        return None
    if not out.is_dir():
        return f"--out {out}: not a folder (expected a folder to write the review to)"
    names = sorted(p.name for p in out.iterdir())
    foreign = [n for n in names if n not in REVIEW_FILES]
    if foreign:
        listed = ", ".join(foreign[:3]) + (", …" if len(foreign) > 3 else "")
        expected = "expected a new or empty folder, or an earlier review"
        return f"--out {out}: holds {listed}, not a review ({expected})"
    if names and not force:
        return f"--out {out}: holds an earlier review (expected --force to replace it whole, or another DIR)"
    return None


def write_review(
    folder: Path,
    events: list[dict[str, Any]],
    config: Config,
    pieces: tuple[Piece, ...],
    out: Path,
    fps: float,
    width: int,
    language: str | None,
) -> Path:
    """The page and its videos in `out`; the page's path."""
    from avantsatie.recording.encoder import Codec
    from avantsatie.review.page import Clip, review_html
    from avantsatie.review.render import headless, render_robot, render_screens
    from avantsatie.review.screens import replay_screens
    from avantsatie.review.timeline import session_end_s, timeline
    from avantsatie.robot.ebps import ProgressBar

    headless()
    size = (width - width % 2, round(width * 9 / 16) // 2 * 2)
    end_s = session_end_s(events)
    clips: list[Clip] = []
    notes: list[str] = []
    webcam = next((p for p in (folder / "video.mp4", folder / "video.webm") if p.is_file()), None)
    if webcam is not None:
        target = out / f"webcam{webcam.suffix}"
        shutil.copyfile(webcam, target)
        clips.append(Clip(target.name, "webcam", WEBCAM_MIME[webcam.suffix]))
    else:
        notes.append("not filmed")
    codec: Codec = "vp9" if webcam is not None and webcam.suffix == ".webm" else "h264"
    suffix = ".webm" if codec == "vp9" else ".mp4"
    if (folder / "servo_goals.csv").is_file():
        render_robot(
            folder, events, config, out / f"robot{suffix}", end_s=end_s, fps=fps, size=size, codec=codec,
            progress=ProgressBar("review: robot  "),
        )  # fmt: skip
        clips.append(Clip(f"robot{suffix}", "robot (from servo_goals.csv)", WEBCAM_MIME[suffix]))
    else:
        notes.append("no servo_goals.csv")
    shown = replay_screens(events, config, pieces)
    render_screens(
        shown, config, out / f"screen{suffix}", end_s=end_s, fps=fps, size=size, codec=codec,
        language=language, progress=ProgressBar("review: screen "),
    )  # fmt: skip
    clips.append(Clip(f"screen{suffix}", "projector screen (from the events)", WEBCAM_MIME[suffix]))
    start = next((e for e in events if e.get("type") == "session_start"), {})
    title = f"{start.get('participant', '?')} · {start.get('condition', '?')} · {folder.name}"
    subtitle = f"{end_s:.0f} s of session time" + (f" ({', '.join(notes)})" if notes else "")
    page = out / "review.html"
    page.write_text(review_html(title, subtitle, clips, timeline(events)), encoding="utf-8")
    return page
