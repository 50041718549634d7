"""`python -m avantsatie questionnaire serve | reopen | template`: argparse setup and handlers."""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import csv
import signal
import sys
from collections.abc import Coroutine
from pathlib import Path

from avantsatie.errors import EXIT_CONFIG, EXIT_SIGINT, EXIT_SIGTERM, ConfigError
from avantsatie.questionnaire import store
from avantsatie.questionnaire.items import ITEMS, LANGUAGES

LOCAL_HOST = "127.0.0.1"
DEFAULT_PORT = 8765

DESCRIPTION = """\
The post-game questionnaire (RPU, RIM, AIL, Networked Minds PMU/CP, IOS, RoSAS, Almere PA),
shuffled per participant, as one web page for one session folder.

  questionnaire serve --session DIR     serve it; the first line printed is the URL to open
                                        (with its access token), on this computer only unless --host
  questionnaire reopen --session DIR    allow a second submission (the first is kept aside)
  questionnaire template --out FILE     a CSV header (participant, then every item id) for paper forms
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the `questionnaire` command and its actions."""
    parser = sub.add_parser(
        "questionnaire",
        help="the post-game questionnaire as a web page for one session; paper-form template",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=DESCRIPTION,
    )
    actions = parser.add_subparsers(dest="questionnaire_command", metavar="ACTION", required=True)
    serve = actions.add_parser(
        "serve",
        help="serve the questionnaire of one session folder until Ctrl-C",
        description="Serve the questionnaire for the participant of a session folder (read from its"
        " summary.json). The first line of output is the URL to open, with a per-run access token;"
        " requests without it get 403. Answers go to DIR/questionnaire.json, once.",
    )
    serve.add_argument("--session", type=Path, required=True, metavar="DIR", help="the session folder")
    serve.add_argument("--lang", choices=LANGUAGES, default="en", help="language of the page (default en)")
    serve.add_argument(
        "--host",
        default=LOCAL_HOST,
        metavar="H",
        help=f"address to listen on (default {LOCAL_HOST}: this computer only; 0.0.0.0 lets a tablet on"
        " the lab's network connect)",
    )
    serve.add_argument(
        "--port", type=int, default=DEFAULT_PORT, metavar="P", help=f"port (default {DEFAULT_PORT}; 0 = any)"
    )
    reopen = actions.add_parser(
        "reopen",
        help="let a submitted questionnaire be answered again",
        description="Move DIR/questionnaire.json aside (to questionnaire.reopened-<time>.json, kept) so"
        " that `serve` accepts a new submission.",
    )
    reopen.add_argument("--session", type=Path, required=True, metavar="DIR", help="the session folder")
    template = actions.add_parser(
        "template",
        help="write a CSV header for paper forms: participant, then every item id",
        description="Write a CSV file whose header is `participant` then every item id, in the catalogue's"
        " order, for typing in answers from paper forms (report --questionnaires reads it).",
    )
    template.add_argument("--out", type=Path, required=True, metavar="FILE", help="the CSV file to write")


def _fail(err: ConfigError) -> int:
    for line in err.problems:
        print(line, file=sys.stderr)
    return EXIT_CONFIG


def cmd_serve(args: argparse.Namespace) -> int:
    from avantsatie.questionnaire.server import Questionnaire, bind, serve
    from avantsatie.web import reachable_address

    try:
        session = store.read_session(args.session)
    except ConfigError as err:
        return _fail(err)
    if not 0 <= args.port <= 65535:
        print(f"--port: {args.port} (expected 0..65535)", file=sys.stderr)
        return EXIT_CONFIG
    try:
        sock = bind(args.host, args.port)
    except OSError as err:
        print(
            f"--host/--port: cannot listen on {args.host}:{args.port}: {err.strerror or err}", file=sys.stderr
        )
        return EXIT_CONFIG
    port = sock.getsockname()[1]

    def submitted(path: str) -> None:
        print(f"answers written to {path}", flush=True)

    q = Questionnaire(session, args.lang, on_submit=submitted)
    print(f"http://{reachable_address(args.host)}:{port}{q.path}", flush=True)
    if args.host == LOCAL_HOST:
        print(
            f"listening on {LOCAL_HOST} only (this computer); --host 0.0.0.0 lets a tablet connect",
            flush=True,
        )
    else:
        print(f"listening on {args.host}: reachable from the network by anyone with the link", flush=True)
    print(
        f"participant {session.participant} ({session.condition}), language {args.lang}; Ctrl-C stops",
        flush=True,
    )
    if store.is_submitted(session.folder):
        print(
            f"already submitted: {store.answers_path(session.folder)} (questionnaire reopen to redo)",
            flush=True,
        )
    return _run_until_signal(serve(q, sock))


def _run_until_signal(main: Coroutine[None, None, None]) -> int:
    """Run the server coroutine until SIGINT or SIGTERM; the exit code says which."""
    stopped_by: list[int] = []

    async def runner() -> None:
        loop = asyncio.get_running_loop()
        task = asyncio.ensure_future(main)

        def stop(code: int) -> None:
            stopped_by.append(code)
            task.cancel()

        loop.add_signal_handler(signal.SIGINT, stop, EXIT_SIGINT)
        loop.add_signal_handler(signal.SIGTERM, stop, EXIT_SIGTERM)
        with contextlib.suppress(asyncio.CancelledError):
            await task

    asyncio.run(runner())
    return stopped_by[0] if stopped_by else 0


def cmd_reopen(args: argparse.Namespace) -> int:
    try:
        store.read_session(args.session)
        kept = store.reopen(args.session)
    except ConfigError as err:
        return _fail(err)
    print(f"reopened: the previous answers are kept in {kept}")
    return 0


def cmd_template(args: argparse.Namespace) -> int:
    try:
        with open(args.out, "w", newline="", encoding="utf-8") as f:
            csv.writer(f).writerow(["participant", *(item.id for item in ITEMS)])
    except OSError as err:
        print(
            f"{args.out}: cannot write: {err.strerror or err} (expected a writable file path)",
            file=sys.stderr,
        )
        return EXIT_CONFIG
    print(f"{args.out}: participant + {len(ITEMS)} item columns")
    return 0


def cmd_questionnaire(args: argparse.Namespace) -> int:
    handlers = {"serve": cmd_serve, "reopen": cmd_reopen, "template": cmd_template}
    return handlers[args.questionnaire_command](args)
