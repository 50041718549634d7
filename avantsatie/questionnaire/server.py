"""The questionnaire web server: one page, for one session's participant, behind an access token
(the server code it shares with the operator console is avantsatie/web.py).

GET /?token=T → the form; POST /?token=T → 422 with the form listing what is missing, or the answers
stored (303 to the thanks page); 409 once submitted, until `questionnaire reopen`. Anything without the
token → 403. Every page forbids loading anything from elsewhere (Content-Security-Policy).
"""

from __future__ import annotations

import logging
import socket
from collections.abc import Callable
from dataclasses import dataclass, field

from aiohttp import web

from avantsatie import web as shared
from avantsatie.questionnaire import page, store
from avantsatie.questionnaire.order import item_order, sections_for
from avantsatie.questionnaire.submission import check_form

log = logging.getLogger(__name__)

HEADERS = shared.headers(
    "default-src 'none'; style-src 'unsafe-inline'; img-src data:;"
    " form-action 'self'; base-uri 'none'; frame-ancestors 'none'"
)


@dataclass(slots=True)
class Questionnaire:
    """What the server serves: one session, one language, one token. `started_utc` is when the form
    was first sent; `on_submit` is told where the answers were written."""

    session: store.SessionInfo
    lang: str
    token: str = field(default_factory=shared.new_token)
    started_utc: str | None = None
    on_submit: Callable[[str], None] | None = None

    @property
    def path(self) -> str:
        return f"/?token={self.token}"


KEY: web.AppKey[Questionnaire] = web.AppKey("questionnaire", Questionnaire)


def _html(text: str, status: int = 200) -> web.Response:
    return shared.text_response(text, status=status, extra=HEADERS)


async def _forbidden(request: web.Request) -> web.StreamResponse:
    return _html(page.message_page(request.app[KEY].lang, "forbidden"), status=403)


async def _get(request: web.Request) -> web.StreamResponse:
    q = request.app[KEY]
    if store.is_submitted(q.session.folder):
        key = "thanks" if request.query.get("done") else "closed"
        return _html(page.message_page(q.lang, key), status=200 if key == "thanks" else 409)
    if q.started_utc is None:
        q.started_utc = store.utc_now()
    return _html(page.form_page(sections_for(q.session.participant), q.lang, q.path))


async def _post(request: web.Request) -> web.StreamResponse:
    q = request.app[KEY]
    if store.is_submitted(q.session.folder):
        return _html(page.message_page(q.lang, "closed"), status=409)
    fields = await request.post()
    checked = check_form({k: v for k, v in fields.items() if isinstance(v, str)})
    sections = sections_for(q.session.participant)
    if not checked.complete:
        log.info("incomplete submission: %d missing, %d invalid", len(checked.missing), len(checked.invalid))
        text = page.form_page(sections, q.lang, q.path, checked.answers, checked.missing, checked.invalid)
        return _html(text, status=422)
    submitted = store.utc_now()
    data = store.record(
        q.session,
        checked.answers,
        q.lang,
        item_order(q.session.participant),
        q.started_utc or submitted,
        submitted,
    )
    try:
        path = store.write_once(q.session.folder, data)
    except FileExistsError:
        return _html(page.message_page(q.lang, "closed"), status=409)
    if q.on_submit is not None:
        q.on_submit(str(path))
    raise web.HTTPSeeOther(f"{q.path}&done=1", headers=HEADERS)


def build_app(questionnaire: Questionnaire) -> web.Application:
    """The aiohttp application serving `questionnaire`."""
    token = shared.token_required(lambda request: request.app[KEY].token, _forbidden)
    app = web.Application(middlewares=[token], client_max_size=64 * 1024)
    app[KEY] = questionnaire
    app.router.add_get("/", _get)
    app.router.add_post("/", _post)
    return app


bind = shared.bind  # the questionnaire's command binds before it prints the URL


async def serve(questionnaire: Questionnaire, sock: socket.socket) -> None:
    """Serve `questionnaire` on the bound socket until cancelled."""
    await shared.serve(build_app(questionnaire), sock, shutdown_timeout_s=60.0)
