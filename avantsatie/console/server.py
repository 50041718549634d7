"""The operator console's web server, in the installation's own process (`[console]`, `run --console`).

GET /?token=T → the page; GET /api/status?token=T → the status JSON; GET /api/camera.jpg?token=T → the
camera's view (204 while it gives no frame); POST /api/action?token=T with `{"action": ...}` → 200 once
done, 400 for an unknown action (naming the actions), 409 when it does not apply (saying why), 403 from
another origin. Anything without the token → 403.

Never in the robot's way: the handlers only read what is in memory; the files (disk, plan) and the JPEG
are read and encoded in worker threads, at bounded rates however many clients poll; a client that goes
away mid-request cancels only its own handler (a robot action runs as the app's task, not the handler's).
"""

from __future__ import annotations

import asyncio
import json
import logging
import socket
from collections.abc import Callable
from dataclasses import dataclass, field

from aiohttp import web

from avantsatie import web as shared
from avantsatie.console.camera import Snapshots
from avantsatie.console.page import CSP, console_page
from avantsatie.console.status import StatusReport
from avantsatie.messages import FaceTarget
from avantsatie.operator import ACTIONS, CONSOLE, NotApplicable, Operator, UnknownAction

log = logging.getLogger(__name__)

HEADERS = shared.headers(CSP)
API_HEADERS = shared.headers("default-src 'none'; frame-ancestors 'none'")
ACTION_TIMEOUT_S = 30.0  # resting or waking the robot takes the bus a few seconds


@dataclass
class Console:
    """What the console serves: the status, the camera's pictures, the operator; one token per run."""

    report: StatusReport
    snapshots: Snapshots
    face: Callable[[], FaceTarget | None]
    operator: Operator
    token: str = field(default_factory=shared.new_token)

    @property
    def path(self) -> str:
        return f"/?token={self.token}"


KEY: web.AppKey[Console] = web.AppKey("console", Console)


def _json(data: object, status: int = 200) -> web.Response:
    return web.Response(
        text=json.dumps(data), status=status, content_type="application/json", headers=API_HEADERS
    )


async def _forbidden(request: web.Request) -> web.StreamResponse:
    return _json({"error": "forbidden: open the console with the link `run` printed (its token)"}, 403)


async def _page(request: web.Request) -> web.StreamResponse:
    return shared.text_response(console_page(), extra=HEADERS)


async def _status(request: web.Request) -> web.StreamResponse:
    return _json(await request.app[KEY].report.status())


async def _camera(request: web.Request) -> web.StreamResponse:
    console = request.app[KEY]
    jpeg = await console.snapshots.picture(console.face())
    if jpeg is None:
        return web.Response(status=204, headers=API_HEADERS)
    return web.Response(body=jpeg, content_type="image/jpeg", headers=API_HEADERS)


async def _action(request: web.Request) -> web.StreamResponse:
    console = request.app[KEY]
    if not shared.same_origin(request):
        return _json({"error": "refused: an action must come from the console's own page (same origin)"}, 403)
    try:
        body = await request.json()
    except (ValueError, UnicodeDecodeError):
        body = None
    action = body.get("action") if isinstance(body, dict) else None
    if not isinstance(action, str):
        return _json({"error": 'expected a JSON object {"action": ...}', "actions": list(ACTIONS)}, 400)
    try:
        done = console.operator.act(action, CONSOLE)
    except UnknownAction as err:
        return _json({"error": str(err), "actions": list(ACTIONS)}, 400)
    except NotApplicable as why:
        return _json({"error": str(why), "action": action}, 409)
    detail = done.detail
    if done.finished is not None:
        try:  # shielded: a client that goes away does not stop the robot half-way
            detail = await asyncio.wait_for(asyncio.shield(done.finished), ACTION_TIMEOUT_S)
        except TimeoutError:
            return _json({"error": f"still under way after {ACTION_TIMEOUT_S:g} s", "action": action}, 504)
    return _json({"action": action, "detail": detail})


def build_app(console: Console) -> web.Application:
    """The aiohttp application serving `console`."""
    token = shared.token_required(lambda request: request.app[KEY].token, _forbidden)
    app = web.Application(middlewares=[token], client_max_size=4 * 1024)
    app[KEY] = console
    app.router.add_get("/", _page)
    app.router.add_get("/api/status", _status)
    app.router.add_get("/api/camera.jpg", _camera)
    app.router.add_post("/api/action", _action)
    return app


async def serve(console: Console, sock: socket.socket) -> None:
    """Serve the console on the bound socket until cancelled."""
    await shared.serve(build_app(console), sock)


def console_url(sock: socket.socket, host: str, console: Console) -> str:
    """The link to print: the address a phone can reach (the LAN address for 0.0.0.0), the real port."""
    port = sock.getsockname()[1]
    return f"http://{shared.reachable_address(host)}:{port}{console.path}"
