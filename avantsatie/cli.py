"""`python -m avantsatie`: run the game, check the config, render screens, list devices, simulate.

Logging is configured here and nowhere else.
"""

from __future__ import annotations

import argparse
import importlib.util
import logging
import logging.handlers
import os
import socket
import sys
from pathlib import Path
from typing import NoReturn

from avantsatie.config import DEFAULT_CONFIG, Condition, Config, load_config
from avantsatie.errors import EXIT_CONFIG, ConfigError, is_disk_full
from avantsatie.music.scores import Piece, load_pieces
from avantsatie.preflight import real_robot_speed, speed_factor, unwritable_folder
from avantsatie.sim.player import Strategy

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

DESCRIPTION = """\
AvantSatie: a floor-piano discovery game with Adelino, an expressive robot that hints by posture.

With no hardware attached, run everything on simulated devices:
  python -m avantsatie run --sim                       # a window, if there is a display
  python -m avantsatie run --sim --headless --autoplay trial-and-error --speed 20
  python -m avantsatie check                           # validate config.toml and every score
"""


class _Parser(argparse.ArgumentParser):
    """A bad command line is bad input like a bad config: one line (no usage block), exit 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_CONFIG, f"{self.prog}: {message} (see {self.prog} --help)\n")


def _add_config(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--config",
        type=Path,
        default=None,
        metavar="FILE",
        help=f"configuration file (default: ./config.toml if present, else {DEFAULT_CONFIG})",
    )
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-vv: debug)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="avantsatie", description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    run = sub.add_parser(
        "run",
        help="play the game (the default command)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Play the game. Each device is real or simulated as config.toml says;\n"
        "--sim simulates them all. Ends after the closing screen (exit 0).\n"
        "Exit codes: 0 completed, 1 a task failed, 2 bad config, 130 SIGINT,"
        " 143 SIGTERM.",
    )
    _add_config(run)
    run.add_argument(
        "--condition",
        choices=[c.value for c in Condition],
        default=None,
        help="study condition (default: study.condition in the config)",
    )
    run.add_argument("--participant", default="anon", metavar="ID", help="participant id for the session log")
    run.add_argument("--sim", action="store_true", help="use simulated piano, camera and servos")
    run.add_argument(
        "--servo-port",
        default=None,
        metavar="PORT",
        help="drive the real servo bus on this serial port, even with --sim",
    )
    run.add_argument("--headless", action="store_true", help="no window (SDL dummy video driver)")
    run.add_argument(
        "--autoplay",
        type=_visitors,
        default=None,
        metavar="STRATEGY",
        help="a simulated player plays the whole game: trial-and-error, hints (reads the"
        " robot's posture), perfect, or leaver (a few guesses, then walks away); needs --sim."
        " A comma-separated list takes turns, one per session (e.g. leaver,perfect)",
    )
    run.add_argument("--seed", type=int, default=None, help="random seed of the simulated world")
    run.add_argument(
        "--session-dir",
        type=Path,
        default=None,
        metavar="DIR",
        help="where to write the session folder (default: study.sessions_dir)",
    )
    run.add_argument(
        "--speed",
        type=speed_factor,
        default=1.0,
        metavar="X",
        help="run the whole simulated world X times faster (simulation only: never with a real servo bus)",
    )
    run.add_argument(
        "--language",
        choices=["en", "pt"],
        default=None,
        help="language of the screens (default: game.language in the config)",
    )
    run.add_argument(
        "--record",
        type=Path,
        default=None,
        metavar="DIR",
        help="with --headless: write the screens as PNG frames to DIR",
    )

    from avantsatie.study.commands import add_sessions_parser, add_study_parser

    run.add_argument(
        "--sessions",
        type=int,
        default=1,
        metavar="N",
        help="play N sessions one after another in this process, each its own folder (0: until stopped)",
    )
    run.add_argument(
        "--study",
        type=Path,
        default=None,
        metavar="DIR",
        help="take each session's participant and condition from DIR/assignment.csv (`study new`)",
    )
    run.add_argument(
        "--no-video",
        action="store_true",
        help="film no session of this run, whatever [recording] video says (servo_goals.csv is still"
        " written)",
    )
    run.add_argument(
        "--console",
        type=_console_address,
        default=None,
        metavar="[HOST:]PORT",
        help="serve the operator's console (status, camera, actions; a phone's browser) on PORT; HOST"
        " 0.0.0.0 lets the local network in (default: [console] host, this computer only). `run`"
        " prints its link with a new access token. Without it, [console] enabled = true does the same",
    )
    add_study_parser(sub)
    add_sessions_parser(sub)
    from avantsatie.review.command import add_parser as add_review

    add_review(sub)

    simulate = sub.add_parser(
        "simulate",
        help="many simulated sessions per condition in virtual time, and a table of the measures",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Simulated studies: N simulated participants per condition play the whole game\n"
        "through the real robot stack (controller, ERIK/EBPS/Control, motion filter, simulated servos)\n"
        "in virtual time, on every core. `hints` players watch the robot's body and learn what its\n"
        "changes mean; in the control condition there is nothing to learn. Prints mean ± SD of the\n"
        "measures per condition and level, and Mann–Whitney tests of wrong_total.\n"
        "Example: python -m avantsatie simulate --participants 19 --session-dir sim-study",
    )
    _add_config(simulate)
    simulate.add_argument(
        "--participants", type=int, default=10, metavar="N", help="per condition (default 10)"
    )
    simulate.add_argument(
        "--conditions",
        default="erik,ebps,control",
        metavar="LIST",
        help="comma-separated conditions (default erik,ebps,control)",
    )
    simulate.add_argument(
        "--strategy",
        choices=[s.value for s in Strategy],
        default=Strategy.HINTS.value,
        help="how the simulated players guess (default hints)",
    )
    simulate.add_argument("--seed", type=int, default=1, help="first seed; participant i uses seed + i")
    simulate.add_argument(
        "--session-dir",
        type=Path,
        default=None,
        metavar="DIR",
        help="also write every simulated session folder under DIR (`report DIR` reads them)",
    )
    simulate.add_argument(
        "--jobs", type=int, default=None, metavar="N", help="worker processes (default: one per core)"
    )
    simulate.add_argument(
        "--csv",
        action="store_true",
        help="CSV on stdout (one row per session and level) instead of the tables",
    )

    screens = sub.add_parser(
        "screens",
        help="render every projector screen to PNG files, headless",
        description="Render every screen (start, instructions, guessing, replay, repeat, full replay, level"
        " complete, closing, and the 'piano disconnected' / 'robot offline' / 'out of order' overlays)"
        " to PNG.",
    )
    _add_config(screens)
    screens.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for the PNG files")
    screens.add_argument(
        "--lang", choices=["en", "pt"], default=None, help="language (default: game.language in the config)"
    )

    ebps = sub.add_parser(
        "ebps",
        help="the EBPS posture table (the ebps condition): `ebps build` derives it from ERIK",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="EBPS, example-based posture synthesis: per expression, one posture per gaze direction\n"
        "(azimuth -70..70 in 10 degree steps x elevation 0 and 80), interpolated at run time.\n"
        "`ebps build` derives the table from ERIK into a TOML file an animator can then edit by\n"
        "hand (one line per posture). Rebuild after changing [robot.expressions].",
    )
    ebps_sub = ebps.add_subparsers(dest="ebps_command", metavar="ACTION", required=True)
    build = ebps_sub.add_parser("build", help="derive the table from ERIK (with a progress bar)")
    _add_config(build)
    build.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="FILE",
        help="where to write it (default: robot.ebps_table in the config)",
    )

    devices = sub.add_parser(
        "devices",
        help="list the MIDI ports, cameras and serial ports this machine has, and what the config uses",
    )
    _add_config(devices)

    from avantsatie.questionnaire.command import add_parser as add_questionnaire

    add_questionnaire(sub)

    from avantsatie.report.command import add_parser as add_report

    add_report(sub)

    init = sub.add_parser(
        "init",
        help="write an editable config.toml and the pieces it names into a folder",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Start an installation folder: DIR/config.toml (the default configuration, every key\n"
        "commented) and the pieces it names under DIR/assets/scores/. Edit them, add a piece there and its\n"
        "name to game.pieces, then: python -m avantsatie check --config DIR/config.toml\n"
        "Run from DIR, `python -m avantsatie` uses ./config.toml; sessions go to DIR/sessions.",
    )
    init.add_argument("dir", type=Path, metavar="DIR", help="the folder to write (created if missing)")
    init.add_argument("--force", action="store_true", help="overwrite an existing DIR/config.toml")

    check = sub.add_parser(
        "check", help="validate the config and every score; exit 2 with one line per problem"
    )
    _add_config(check)

    from avantsatie.devices.servos.adelino_calibrate import add_servos_parser

    add_servos_parser(sub, _add_config)

    from avantsatie.robot.urdf import add_parser as add_robot

    add_robot(sub, _add_config)
    return parser


def _visitors(text: str) -> tuple[Strategy, ...]:
    """`--autoplay` value: one strategy, or a comma-separated list taken in turn per session."""
    try:
        visitors = tuple(Strategy(item.strip()) for item in text.split(",") if item.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} (expected one of {', '.join(s.value for s in Strategy)}, or a comma-separated list)"
        ) from None
    if not visitors:
        raise argparse.ArgumentTypeError("empty (expected a strategy)")
    return visitors


class _DayLogHandler(logging.handlers.TimedRotatingFileHandler):
    """The day log; a record it cannot write on a full disk is dropped without a traceback (the run's own
    line on stderr says the folder is full); any other write error is said once, in one line."""

    _told = False

    def handleError(self, record: logging.LogRecord) -> None:
        error = sys.exc_info()[1]
        if error is None or is_disk_full(error) or self._told:
            return
        self._told = True
        print(f"avantsatie: day log {self.baseFilename}: {error}", file=sys.stderr, flush=True)


def _console_address(text: str) -> tuple[str | None, int]:
    """`--console` value: PORT, HOST:PORT or [IPv6]:PORT (no host: the config's)."""
    host, sep, port = text.rpartition(":")
    try:
        number = int(port)
    except ValueError:
        number = -1
    if not 0 <= number <= 65535 or (sep and not host):
        raise argparse.ArgumentTypeError(f"{text!r} (expected [HOST:]PORT, e.g. 8766 or 0.0.0.0:8766)")
    return (host.strip("[]") if sep else None), number


def _bind_console(
    args: argparse.Namespace, config: Config
) -> tuple[tuple[str, int] | None, socket.socket | None]:
    """Where the console listens and its socket (None, None: no console); OSError when it cannot listen,
    ImportError without aiohttp (the `console` extra)."""
    if args.console is None and not config.console.enabled:
        return None, None
    from avantsatie.web import bind

    host, port = args.console if args.console is not None else (None, config.console.port)
    address = (host or config.console.host, port)
    return address, bind(*address)


def configure_day_log(folder: Path) -> Path:
    """One log file per day in the sessions folder (rotated at midnight, 60 days kept), at INFO."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "avantsatie.log"
    handler = _DayLogHandler(path, when="midnight", backupCount=60, encoding="utf-8")
    handler.setLevel(logging.INFO)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    for console in root.handlers:  # the console keeps the level -v asked for
        if console.level == logging.NOTSET:
            console.setLevel(root.level)
    root.addHandler(handler)
    root.setLevel(min(root.level, logging.INFO))
    return path


def configure_logging(verbose: int) -> None:
    level = logging.WARNING if verbose == 0 else logging.INFO if verbose == 1 else logging.DEBUG
    logging.basicConfig(
        level=level, format="%(asctime)s %(levelname)s %(name)s: %(message)s", stream=sys.stderr
    )


def _config_path(arg: Path | None) -> Path:
    if arg is not None:
        return arg
    local = Path.cwd() / "config.toml"
    return local if local.exists() else DEFAULT_CONFIG


def load_all(path: Path | None) -> tuple[Config, tuple[Piece, ...]]:
    """Config, every score and the screen texts, or ConfigError with every problem found.

    The one validation of `check`, `run`, `simulate` and `screens`: the config's keys (config.py), its
    cross-section and device checks (validate.py), the scores, the screen texts, the EBPS table.
    """
    from avantsatie.robot.ebps import load_table
    from avantsatie.screen.texts import check_texts
    from avantsatie.validate import config_problems

    config = load_config(_config_path(path))
    problems: list[str] = config_problems(config)
    pieces: tuple[Piece, ...] = ()
    try:
        pieces = load_pieces(config)
    except ConfigError as err:
        problems.extend(err.problems)
    problems.extend(check_texts(config))
    try:
        load_table(config.resolve(config.robot.ebps_table), config.robot)
    except ConfigError as err:
        problems.extend(err.problems)
    if problems:
        raise ConfigError(problems)
    return config, pieces


def _report(err: ConfigError) -> int:
    for line in err.problems:
        print(line, file=sys.stderr)
    return EXIT_CONFIG


def cmd_check(args: argparse.Namespace) -> int:
    try:
        config, pieces = load_all(args.config)
    except ConfigError as err:
        return _report(err)
    notes = sum(p.note_count for p in pieces)
    print(
        f"{config.source}: ok — {len(pieces)} pieces ({', '.join(p.title for p in pieces)}), {notes} notes,"
        f" {len(config.robot.joints)} joints, condition {config.study.condition.value},"
        f" piano {config.piano.lowest_note}–{config.piano.highest_note}"
    )
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from avantsatie.app import RunOptions, run_app

    try:
        config, pieces = load_all(args.config)
    except ConfigError as err:
        return _report(err)
    if args.sim:
        config = config.all_sim()
    session_root = args.session_dir if args.session_dir is not None else config.study.sessions_dir
    refusal = _run_refusal(args, config, config.output_path(session_root))
    if refusal is not None:
        print(refusal, file=sys.stderr)
        return EXIT_CONFIG
    if args.sessions < 0:
        print(f"--sessions must be 0 (until stopped) or more, got {args.sessions}", file=sys.stderr)
        return EXIT_CONFIG
    if args.study is not None:
        from avantsatie.study.plan import StudyPlan, next_unused

        try:
            if next_unused(StudyPlan.open(args.study).rows()) is None:
                print(
                    f"{args.study / 'assignment.csv'}: no unused row left (expected one:"
                    " `study status` shows them, `study reopen` puts one back)",
                    file=sys.stderr,
                )
                return EXIT_CONFIG
        except ConfigError as err:
            return _report(err)
    try:
        console, console_sock = _bind_console(args, config)
    except OSError as err:
        where = "--console" if args.console is not None else f"[console] in {config.source}"
        print(f"{where}: cannot listen on {_host_port(args, config)}: {err.strerror or err}", file=sys.stderr)
        return EXIT_CONFIG
    except ImportError as err:
        print(
            f"the operator console needs aiohttp: pip install 'avantsatie[console]' ({err})", file=sys.stderr
        )
        return EXIT_CONFIG
    if args.headless:
        os.environ["SDL_VIDEODRIVER"] = "dummy"
        os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
    session_root = args.session_dir if args.session_dir is not None else config.study.sessions_dir
    configure_day_log(config.output_path(session_root))
    visitors = args.autoplay or ()
    options = RunOptions(
        condition=Condition(args.condition) if args.condition else config.study.condition,
        participant=args.participant,
        headless=args.headless,
        autoplay=visitors[0] if visitors else None,
        visitors=visitors,
        seed=args.seed,
        session_root=session_root,
        speed=args.speed,
        record_dir=args.record,
        servo_port=args.servo_port,
        language=args.language,
        sessions=args.sessions,
        study_dir=args.study,
        no_video=args.no_video,
        console=console,
    )
    return run_app(config, pieces, options, console_sock)


def _host_port(args: argparse.Namespace, config: Config) -> str:
    host, port = args.console if args.console is not None else (None, config.console.port)
    return f"{host or config.console.host}:{port}"


def _run_refusal(args: argparse.Namespace, config: Config, session_root: Path) -> str | None:
    """The first reason not to start `run` with these options (one line), or None; before anything moves."""
    if (line := real_robot_speed(config, args.servo_port, args.speed)) is not None:
        return line
    if args.autoplay and config.piano.backend.value != "sim":
        return '--autoplay needs the simulated piano: add --sim (or set piano.backend = "sim")'
    if args.speed != 1.0 and not args.sim:
        return "--speed needs --sim: real devices run in real time"
    if (line := unwritable_folder(session_root, "--session-dir")) is not None:
        return line
    if args.record is not None:
        return unwritable_folder(args.record, "--record")
    if config.recording.video and not args.no_video and importlib.util.find_spec("av") is None:
        return (
            f"{config.source}: [recording] video = true needs PyAV (pip install 'avantsatie[recording]'),"
            " or run --no-video"
        )
    return None


def cmd_simulate(args: argparse.Namespace) -> int:
    try:
        config, pieces = load_all(args.config)
        conditions = [Condition(c.strip()) for c in args.conditions.split(",") if c.strip()]
    except ConfigError as err:
        return _report(err)
    except ValueError as err:
        print(
            f"--conditions: {err} (expected a comma-separated list of erik, ebps, control)", file=sys.stderr
        )
        return EXIT_CONFIG
    if args.participants < 1:
        print(f"--participants must be at least 1, got {args.participants}", file=sys.stderr)
        return EXIT_CONFIG

    if args.jobs is not None and args.jobs < 1:
        print(f"--jobs must be at least 1, got {args.jobs}", file=sys.stderr)
        return EXIT_CONFIG
    from avantsatie.sim.cli import run_simulate

    return run_simulate(config, pieces, conditions, args)


def cmd_screens(args: argparse.Namespace) -> int:
    os.environ["SDL_VIDEODRIVER"] = "dummy"
    from avantsatie.screen.render import render_all_screens

    try:
        config, _ = load_all(args.config)
        paths = render_all_screens(config, args.out, args.lang)
    except ConfigError as err:
        return _report(err)
    print(f"{len(paths)} screens written to {args.out}")
    return 0


def cmd_ebps(args: argparse.Namespace) -> int:
    from avantsatie.robot.ebps import ProgressBar, ebps_build_main

    try:
        config = load_config(_config_path(args.config))
    except ConfigError as err:
        return _report(err)
    path = ebps_build_main(config, args.out, ProgressBar())
    print(f"EBPS table written to {path}")
    return 0


def cmd_devices(args: argparse.Namespace) -> int:
    from avantsatie.devices.inventory import format_inventory, inventory

    try:
        config = load_config(_config_path(args.config))
    except ConfigError as err:
        return _report(err)
    print(f"config: {config.source}")
    print(format_inventory(inventory(config)))
    return 0


def cmd_init(args: argparse.Namespace) -> int:
    from avantsatie.init import init_installation

    try:
        written = init_installation(args.dir, force=args.force)
    except ConfigError as err:
        return _report(err)
    for path in written:
        print(f"wrote {path}")
    print(f"next: python -m avantsatie check --config {written[0]}")
    return 0


def cmd_questionnaire(args: argparse.Namespace) -> int:
    from avantsatie.questionnaire.command import cmd_questionnaire as run

    return run(args)


def cmd_report(args: argparse.Namespace) -> int:
    from avantsatie.report.command import cmd_report as run

    return run(args)


def cmd_servos(args: argparse.Namespace) -> int:
    from avantsatie.devices.servos.adelino_calibrate import cmd_servos as run

    return run(args, _config_path)


def cmd_study(args: argparse.Namespace) -> int:
    from avantsatie.study.commands import cmd_study as run_study

    return run_study(args)


def cmd_sessions(args: argparse.Namespace) -> int:
    from avantsatie.study.commands import cmd_sessions as run_sessions

    return run_sessions(args)


def cmd_robot(args: argparse.Namespace) -> int:
    from avantsatie.robot import Chain
    from avantsatie.robot.urdf import joints_toml, write_urdf

    try:
        if args.robot_command == "joints":
            print(joints_toml(Chain.from_urdf(args.urdf, args.base_link, args.tip_link)), end="")
            return 0
        config = load_config(_config_path(args.config))
    except ConfigError as err:
        return _report(err)
    print(f"URDF written to {write_urdf(config, args.out)}")
    return 0


def cmd_review(args: argparse.Namespace) -> int:
    from avantsatie.review.command import cmd_review as run

    return run(args, lambda: load_all(args.config))


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    if not argv or (argv[0].startswith("-") and argv[0] not in ("-h", "--help")):
        argv.insert(0, "run")
    args = parser.parse_args(argv)
    configure_logging(getattr(args, "verbose", 0))
    handlers = {
        "run": cmd_run,
        "check": cmd_check,
        "simulate": cmd_simulate,
        "devices": cmd_devices,
        "screens": cmd_screens,
        "ebps": cmd_ebps,
        "questionnaire": cmd_questionnaire,
        "report": cmd_report,
        "init": cmd_init,
        "servos": cmd_servos,
        "study": cmd_study,
        "sessions": cmd_sessions,
        "robot": cmd_robot,
        "review": cmd_review,
    }
    return handlers[args.command](args)
