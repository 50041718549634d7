"""The console's server over HTTP (aiohttp's test server, in the test's event loop), on a Day and its
Operator without devices (tests/day_doubles.py): the token, the status, the actions, the camera's view."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
from aiohttp.test_utils import TestClient, TestServer

from avantsatie.config import Condition
from avantsatie.console import camera as console_camera
from avantsatie.console.camera import CameraTap, Snapshots
from avantsatie.console.server import Console, build_app, console_url
from avantsatie.console.status import FaultBook, StatusReport
from avantsatie.devices.camera.feed import CameraFrame
from avantsatie.devices.camera.model import CameraModel
from avantsatie.game.session import read_events
from avantsatie.messages import DeviceStatus, FaceTarget
from avantsatie.study.plan import StudyPlan
from avantsatie.web import bind
from tests.day_doubles import DayUnderTest, RobotDouble


@dataclass
class Served:
    client: TestClient[Any, Any]
    console: Console
    under: DayUnderTest
    tap: CameraTap
    faults: FaultBook
    device: list[DeviceStatus]
    face: list[FaceTarget | None]

    def url(self, path: str) -> str:
        return f"{path}?token={self.console.token}"

    @property
    def origin(self) -> dict[str, str]:
        return {"Origin": f"http://{self.client.host}:{self.client.port}"}

    async def act(self, action: object, headers: dict[str, str] | None = None) -> tuple[int, dict[str, Any]]:
        response = await self.client.post(
            self.url("/api/action"),
            json={"action": action},
            headers=self.origin if headers is None else headers,
        )
        return response.status, await response.json()

    async def status(self) -> dict[str, Any]:
        response = await self.client.get(self.url("/api/status"))
        assert response.status == 200
        body: dict[str, Any] = await response.json()
        return body


async def serve(tmp_path: Path, disk_warn_gb: float = 0.0) -> AsyncIterator[Served]:
    under = DayUnderTest(tmp_path / "sessions", RobotDouble(), sessions=1)
    config = under.config.model_copy(
        update={"console": under.config.console.model_copy(update={"disk_warn_gb": disk_warn_gb})}
    )
    tap, faults = CameraTap(), FaultBook()
    device = [DeviceStatus()]
    face: list[FaceTarget | None] = [None]
    sources = under.console_sources(
        tmp_path, config=config, device_status=lambda: device[0], camera=tap, faults=faults
    )
    console = Console(StatusReport(sources), Snapshots(tap, config.camera), lambda: face[0], under.operator)
    client: TestClient[Any, Any] = TestClient(TestServer(build_app(console)))
    await client.start_server()
    try:
        yield Served(client, console, under, tap, faults, device, face)
    finally:
        for task in under.tasks:
            task.cancel()
        await client.close()


@pytest.fixture
async def served(tmp_path: Path) -> AsyncIterator[Served]:
    async for s in serve(tmp_path):
        yield s


async def playing(s: Served) -> asyncio.Task[None]:
    """The day's first session open and playing (its start screen)."""
    s.under.day.open_session(0)
    task = asyncio.create_task(s.under.day.run(s.under.spawn))
    s.under.tasks.append(task)
    await s.under.clock.advance(1.0)
    return task


async def test_without_the_token_403(served: Served) -> None:
    token = served.console.token
    for path in ("/", "/api/status", "/api/camera.jpg", "/?token=wrong", f"/api/status?token={token[:-1]}"):
        assert (await served.client.get(path)).status == 403, path
    response = await served.client.post("/api/action", json={"action": "pause"}, headers=served.origin)
    assert response.status == 403
    assert (await served.client.get(served.url("/"))).status == 200


async def test_the_page_loads_nothing_from_elsewhere(served: Served) -> None:
    response = await served.client.get(served.url("/"))
    csp = response.headers["Content-Security-Policy"]
    assert "default-src 'none'" in csp and "script-src 'sha256-" in csp and "unsafe-eval" not in csp
    html = await response.text()
    assert "http://" not in html and "https://" not in html
    for action in ("pause", "resume", "rest", "wake", "abort", "next"):
        assert f'data-action="{action}"' in html


async def test_the_status_between_and_in_a_session(served: Served) -> None:
    status = await served.status()
    assert status["session"] is None and status["study"] is None and status["controller"] is None
    devices = status["devices"]
    assert [devices[d]["state"] for d in ("piano", "camera", "servos")] == ["ok", "missing", "missing"]
    assert [j["joint"] for j in devices["servos"]["joints"]] == [
        j.name for j in served.under.config.robot.joints
    ]
    assert all(j["temperature_c"] is None and j["voltage_v"] is None for j in devices["servos"]["joints"])
    assert status["today"] == {"sessions": 0, "by_outcome": {}, "faults": 0, "faults_by_device": {}}
    assert status["disk"]["free_gb"] > 0 and status["disk"]["warning"] is None
    await playing(served)
    served.device[0] = DeviceStatus(piano_connected=False, detail="unplugged")
    served.faults.record("piano", "unplugged")
    served.tap(None)
    status = await served.status()
    session = status["session"]
    assert {k: session[k] for k in ("participant", "condition", "screen", "level", "paused")} == {
        "participant": "anon",
        "condition": "erik",
        "screen": "start",
        "level": 0,
        "paused": False,
    }
    assert session["elapsed_s"] == 1.0  # the session's clock (a ManualClock moved by 1 s)
    piano = status["devices"]["piano"]
    assert piano["state"] == "offline" and piano["last_fault"]["reason"] == "unplugged"
    assert status["devices"]["camera"]["state"] == "offline"
    assert status["today"]["faults_by_device"] == {"piano": 1}


async def test_the_disk_warns_below_its_threshold(tmp_path: Path) -> None:
    async for s in serve(tmp_path, disk_warn_gb=1e9):  # no disk has a billion GB free
        disk = (await s.status())["disk"]
        assert disk["warn_below_gb"] == 1e9 and "GB free where the sessions are written" in disk["warning"]


async def test_actions_answer_what_they_did_or_why_not(served: Served) -> None:
    code, body = await served.act("pause")
    assert (code, body["error"]) == (409, "no session is playing")
    await playing(served)
    code, body = await served.act("dance")
    assert code == 400 and body["actions"] == ["pause", "resume", "rest", "wake", "abort", "next"]
    assert "pause, resume, rest, wake, abort, next" in body["error"]
    code, body = await served.act(None)
    assert code == 400
    response = await served.client.post(served.url("/api/action"), data=b"{not json", headers=served.origin)
    assert response.status == 400
    assert (await served.act("resume")) == (409, {"error": "not paused", "action": "resume"})
    assert (await served.act("pause")) == (200, {"action": "pause", "detail": "paused"})
    assert (await served.status())["session"]["paused"] is True
    assert (await served.act("rest")) == (200, {"action": "rest", "detail": "resting, torque off"})
    assert (await served.status())["devices"]["servos"]["state"] == "resting"
    assert (await served.act("wake")) == (200, {"action": "wake", "detail": "awake"})
    assert (await served.act("resume")) == (200, {"action": "resume", "detail": "resumed"})
    assert (await served.act("next"))[0] == 409  # the start screen: already waiting
    assert (await served.act("abort")) == (200, {"action": "abort", "detail": "session aborted"})
    current = served.under.day.current
    assert current is not None
    ops = [(e["action"], e["detail"]) for e in read_events(current.log.folder) if e["type"] == "operator"]
    assert ops == [
        ("resume", "not paused"),
        ("pause", "paused"),
        ("rest", "resting, torque off"),
        ("rest", "resting, torque off"),
        ("wake", "waking"),
        ("wake", "awake"),
        ("resume", "resumed"),
        ("next", "already waiting for the next participant"),
        ("abort", "session aborted"),
    ]
    assert {e["source"] for e in read_events(current.log.folder) if e["type"] == "operator"} == {"console"}


async def test_an_action_from_another_origin_is_refused(served: Served) -> None:
    await playing(served)
    refused = (
        {"Origin": "http://evil.example"},
        {"Origin": "null"},
        {"Origin": f"http://{served.client.host}:{(served.client.port or 0) + 1}"},
        {"Sec-Fetch-Site": "cross-site"},
        {**served.origin, "Sec-Fetch-Site": "same-site"},
    )
    for headers in refused:
        code, body = await served.act("pause", headers=headers)
        assert code == 403 and "same origin" in body["error"], headers
    assert (await served.client.get(served.url("/api/action"))).status == 405  # actions only by POST
    current = served.under.day.current
    assert current is not None and not current.clock.paused
    # No browser at all (a lab's script with the token): no other site can be behind it.
    assert (await served.act("pause", headers={}))[0] == 200


async def test_stalled_clients_do_not_hold_up_the_others(served: Served) -> None:
    stalled = []
    for _ in range(20):  # half a request each, never finished, never read
        _, writer = await asyncio.open_connection(served.client.host, served.client.port)
        writer.write(b"GET /api/status?token=" + served.console.token.encode() + b" HTTP/1.1\r\nHost: x\r\n")
        stalled.append(writer)
    try:
        status = await asyncio.wait_for(served.status(), 10)
        assert status["today"]["sessions"] == 0
    finally:
        for writer in stalled:
            writer.close()


async def test_the_link_for_every_interface_carries_a_reachable_address(served: Served) -> None:
    sock = bind("0.0.0.0", 0)
    try:
        url = console_url(sock, "0.0.0.0", served.console)
    finally:
        sock.close()
    host = url.removeprefix("http://").split(":", 1)[0]
    assert host and host != "0.0.0.0" and url.endswith(f"/?token={served.console.token}")
    local = bind("127.0.0.1", 0)
    try:
        port = local.getsockname()[1]
        assert console_url(local, "127.0.0.1", served.console).startswith(f"http://127.0.0.1:{port}/?token=")
    finally:
        local.close()


async def test_the_status_counts_the_study_plan(tmp_path: Path) -> None:
    plan = StudyPlan.create(tmp_path / "study", 3, list(Condition), seed=1)
    under = DayUnderTest(tmp_path / "sessions", RobotDouble(), sessions=0, plan=plan)
    under.day.open_session(0)  # takes the first row
    study = (await StatusReport(under.console_sources(tmp_path)).status())["study"]
    plan.close()
    assert {k: study[k] for k in ("done", "running", "left")} == {"done": 0, "running": 1, "left": 2}


class FakeTime:
    def __init__(self) -> None:
        self.now = 1000.0

    def monotonic(self) -> float:
        return self.now


async def test_the_camera_picture_only_while_watched_at_most_twice_a_second(
    served: Served, monkeypatch: pytest.MonkeyPatch
) -> None:
    fake = FakeTime()
    monkeypatch.setattr(console_camera, "time", fake)
    config = served.under.config.camera
    frame = np.full((config.height, config.width, 3), 90, np.uint8)
    served.tap(CameraFrame(frame, 0.0))
    assert served.tap.latest() is None  # nobody watching: no frame held
    assert (await served.client.get(served.url("/api/camera.jpg"))).status == 204
    served.tap(CameraFrame(frame, 0.0))  # watched now
    first = await served.client.get(served.url("/api/camera.jpg"))
    assert first.status == 200 and first.content_type == "image/jpeg"
    picture = cv2.imdecode(np.frombuffer(await first.read(), np.uint8), cv2.IMREAD_COLOR)
    assert picture is not None and picture.shape[1] == console_camera.WIDTH_PX
    fake.now += 0.2
    again = await served.client.get(served.url("/api/camera.jpg"))
    assert await again.read() == await first.read() and served.console.snapshots.encoded == 1
    fake.now += 0.4
    await served.client.get(served.url("/api/camera.jpg"))
    assert served.console.snapshots.encoded == 2
    fake.now += console_camera.WATCH_S + 1
    served.tap(CameraFrame(frame, 0.0))
    assert served.tap.latest() is None  # the client went away: frames are let go


async def test_the_tracked_face_is_boxed_where_the_tracker_saw_it(served: Served) -> None:
    config = served.under.config.camera
    model = CameraModel.from_config(config)
    eyes = model.locate(400.0, 200.0, 60.0, config.face_width_m)  # a 60 px face, its eyes at (400, 200)
    box = served.console.snapshots.face_box(FaceTarget(eyes, 0.0))
    assert box is not None
    x, y, w, h = box
    assert abs(w - 60) <= 1 and abs(x + w / 2 - 400) <= 1 and abs(y + 0.38 * w - 200) <= 1
    frame = np.zeros((config.height, config.width, 3), np.uint8)
    picture = cv2.imdecode(np.frombuffer(console_camera.encode(frame, box), np.uint8), cv2.IMREAD_COLOR)
    assert picture is not None
    scale = console_camera.WIDTH_PX / config.width
    edge = picture[round((y + h / 2) * scale), round(x * scale)]
    assert edge[1] > 150 and edge[0] < 120  # the box's left edge is drawn green
    assert picture[round((y + h / 2) * scale), round((x + w / 2) * scale)][1] < 40  # inside stays dark


async def test_a_vanished_client_does_not_stop_the_robot_half_way(served: Served) -> None:
    await playing(served)
    robot = served.under.robot
    robot.hold = asyncio.Event()  # resting takes a while
    request = asyncio.create_task(served.act("rest"))
    while "rest" not in robot.calls:
        await asyncio.sleep(0.01)
    request.cancel()  # the phone went away mid-request
    await asyncio.gather(request, return_exceptions=True)
    robot.hold.set()
    (rest,) = [t for t in served.under.tasks if t.get_name() == "operator-rest"]
    assert await rest == "resting, torque off"
    assert robot.resting and not served.under.operator.robot_busy
    current = served.under.day.current
    assert current is not None
    ops = [(e["action"], e["detail"]) for e in read_events(current.log.folder) if e["type"] == "operator"]
    assert ops == [("rest", "resting, torque off"), ("rest", "resting, torque off")]  # asked, done
