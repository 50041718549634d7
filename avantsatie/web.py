"""The program's small web servers (the questionnaire, the operator console): what they share.

aiohttp, because the program is one asyncio process and aiohttp is an asyncio server and HTTP stack
in one well-kept package (no separate ASGI server to run, a test server in the same event loop).
Each server is reached by a link that carries an access token: a request without it is refused (403)
before any handler runs. Every response forbids loading anything from elsewhere and being framed.
"""

from __future__ import annotations

import asyncio
import secrets
import socket
from collections.abc import Awaitable, Callable, Mapping

from aiohttp import web
from aiohttp.typedefs import Middleware

Handler = Callable[[web.Request], Awaitable[web.StreamResponse]]

BASE_HEADERS = {
    "Referrer-Policy": "no-referrer",
    "Cache-Control": "no-store",
    "X-Content-Type-Options": "nosniff",
}


def headers(csp: str) -> dict[str, str]:
    """The security headers every response of a server carries, with its Content-Security-Policy."""
    return {"Content-Security-Policy": csp, **BASE_HEADERS}


def new_token() -> str:
    """A fresh access token (144 random bits, URL-safe)."""
    return secrets.token_urlsafe(18)


def token_required(token: Callable[[web.Request], str], forbidden: Handler) -> Middleware:
    """A middleware: the request's `?token=` must be the app's (`token(request)`), else `forbidden`."""

    @web.middleware
    async def middleware(request: web.Request, handler: Handler) -> web.StreamResponse:
        given = request.query.get("token", "")
        if not secrets.compare_digest(given.encode(), token(request).encode()):
            return await forbidden(request)
        return await handler(request)

    return middleware


def same_origin(request: web.Request) -> bool:
    """A state-changing request did not come from another site's page: a browser names the page's
    origin (`Origin`, and `Sec-Fetch-Site`) on every POST, and it must be this server's. A request with
    neither comes from no browser (a script that holds the token), where no other site can be behind it."""
    fetch_site = request.headers.get("Sec-Fetch-Site")
    if fetch_site is not None and fetch_site not in ("same-origin", "none"):
        return False
    origin = request.headers.get("Origin")
    if origin is None:
        return True
    scheme, _, rest = origin.partition("://")
    return scheme in ("http", "https") and rest.rstrip("/") == request.host


def reachable_address(host: str) -> str:
    """The address to put in a URL: the machine's LAN address when listening on every interface."""
    if host not in ("0.0.0.0", "::", ""):
        return f"[{host}]" if ":" in host else host
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        try:
            probe.connect(("10.254.254.254", 1))  # a UDP connect sends nothing: it picks the interface
            return str(probe.getsockname()[0])
        except OSError:
            return socket.gethostname()


def bind(host: str, port: int) -> socket.socket:
    """A listening socket on host:port (port 0: any free port); OSError if it cannot be had."""
    family, kind, proto, _, address = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)[0]
    sock = socket.socket(family, kind, proto)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(address)
        sock.listen(16)
    except OSError:
        sock.close()
        raise
    sock.setblocking(False)
    return sock


async def serve(app: web.Application, sock: socket.socket, *, shutdown_timeout_s: float = 1.0) -> None:
    """Serve `app` on the bound socket until cancelled (then close it; open requests get
    `shutdown_timeout_s` to finish)."""
    runner = web.AppRunner(app, access_log=None, shutdown_timeout=shutdown_timeout_s)
    await runner.setup()
    try:
        await web.SockSite(runner, sock).start()
        await asyncio.Event().wait()
    finally:
        await runner.cleanup()


def text_response(
    text: str, *, status: int = 200, content_type: str = "text/html", extra: Mapping[str, str]
) -> web.Response:
    """A UTF-8 text response with the server's headers."""
    return web.Response(text=text, status=status, content_type=content_type, charset="utf-8", headers=extra)
