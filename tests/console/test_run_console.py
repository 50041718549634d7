"""`run` with the console, through the real program: the link it prints, the status as the session moves,
actions in the session's events, a port in use refused before anything moves."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

from avantsatie.game.session import read_events
from tests.conftest import ADELINO_CONFIG, FAST_GAME, SHORT_SCORES, SUBPROCESS_ENV, WriteConfig

RUN = ["run", "--sim", "--headless", "--autoplay", "perfect", "--seed", "1"]


class Running:
    """The program under test, its console's link, and HTTP to it."""

    def __init__(self, proc: subprocess.Popen[str], url: str) -> None:
        self.proc = proc
        self.url = url
        self.base, _, query = url.partition("/?")
        self.token = query.removeprefix("token=")

    def get(self, path: str, token: bool = True) -> tuple[int, Any]:
        url = f"{self.base}{path}" + (f"?token={self.token}" if token else "")
        try:
            with urllib.request.urlopen(url, timeout=10) as response:
                return response.status, json.loads(response.read())
        except urllib.error.HTTPError as err:
            return err.code, json.loads(err.read())

    def act(self, action: str) -> tuple[int, dict[str, Any]]:
        request = urllib.request.Request(
            f"{self.base}/api/action?token={self.token}",
            data=json.dumps({"action": action}).encode(),
            headers={"Content-Type": "application/json", "Origin": self.base},
            method="POST",
        )
        try:
            with urllib.request.urlopen(request, timeout=60) as response:
                return response.status, json.loads(response.read())
        except urllib.error.HTTPError as err:
            return err.code, json.loads(err.read())

    def status_until(self, test: Callable[[dict[str, Any]], bool], timeout_s: float = 90) -> dict[str, Any]:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            code, status = self.get("/api/status")
            assert code == 200
            if test(status):
                return status
            time.sleep(0.2)
        raise AssertionError(f"the status never passed the test: {status}")


@contextmanager
def running(args: list[str]) -> Iterator[Running]:
    proc = subprocess.Popen(
        [sys.executable, "-m", "avantsatie", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=SUBPROCESS_ENV,
    )
    try:
        assert proc.stdout is not None
        for _ in range(10):
            line = proc.stdout.readline()
            if line.startswith("console: "):
                break
        else:
            raise AssertionError(f"no console line; stderr: {proc.stderr.read() if proc.stderr else ''}")
        yield Running(proc, line.removeprefix("console: ").strip())
    finally:
        if proc.poll() is None:
            proc.terminate()
        proc.communicate(timeout=60)


@pytest.mark.slow
def test_the_console_watches_and_steers_a_session(tmp_path: Path, write_config: WriteConfig) -> None:
    config = write_config(FAST_GAME, scores=SHORT_SCORES)
    root = tmp_path / "sessions"
    args = [
        *RUN,
        "--config",
        str(config),
        "--speed",
        "3",
        "--console",
        "127.0.0.1:0",
        "--session-dir",
        str(root),
    ]
    with running(args) as run:
        assert run.url.startswith("http://127.0.0.1:") and len(run.token) >= 20
        assert run.get("/api/status", token=False)[0] == 403
        status = run.status_until(lambda s: s["session"] is not None and s["session"]["screen"] != "start")
        assert status["devices"]["servos"]["state"] == "ok"
        assert [j["temperature_c"] is not None for j in status["devices"]["servos"]["joints"]] == [True] * 5
        assert status["controller"]["rate_hz"] == 50.0 and status["disk"]["free_gb"] > 0
        assert run.act("resume") == (409, {"error": "not paused", "action": "resume"})
        assert run.act("pause") == (200, {"action": "pause", "detail": "paused"})
        assert run.status_until(lambda s: s["session"]["paused"])["session"]["paused"] is True
        assert run.act("rest") == (200, {"action": "rest", "detail": "resting, torque off"})
        assert run.get("/api/status")[1]["devices"]["servos"]["state"] == "resting"
        assert run.act("wake") == (200, {"action": "wake", "detail": "awake"})
        assert run.act("resume")[0] == 200
        assert run.act("abort") == (200, {"action": "abort", "detail": "session aborted"})
        assert run.proc.wait(timeout=60) == 0
    (folder,) = [p.parent for p in root.glob("*/events.jsonl")]
    events = read_events(folder)
    ops = [(e["action"], e["detail"], e["source"]) for e in events if e["type"] == "operator"]
    assert ops == [
        ("resume", "not paused", "console"),
        ("pause", "paused", "console"),
        ("rest", "resting, torque off", "console"),
        ("rest", "resting, torque off", "console"),
        ("wake", "waking", "console"),
        ("wake", "awake", "console"),
        ("resume", "resumed", "console"),
        ("abort", "session aborted", "console"),
    ]
    assert json.loads((folder / "summary.json").read_text())["outcome"] == "aborted"


@pytest.mark.slow
def test_the_console_from_the_config_on_the_adelino_board(tmp_path: Path, write_config: WriteConfig) -> None:
    console_on = {
        'enabled = false\nhost = "127.0.0.1"\nport = 8766': 'enabled = true\nhost = "127.0.0.1"\nport = 0'
    }
    config = write_config(
        {**FAST_GAME, **console_on}, scores=SHORT_SCORES, name="adelino.toml", base=ADELINO_CONFIG
    )
    root = tmp_path / "sessions"
    with running([*RUN, "--config", str(config), "--session-dir", str(root)]) as run:
        status = run.status_until(lambda s: s["devices"]["servos"]["state"] == "ok")
        servos = status["devices"]["servos"]
        assert servos["protocol"] == "adelino" and servos["board"]["link"] == "ok"
        assert all(j["temperature_c"] is None and j["voltage_v"] is None for j in servos["joints"])
        assert all(j["online"] for j in servos["joints"])
        run.proc.terminate()
        assert run.proc.wait(timeout=60) == 143


def test_a_console_port_in_use_stops_run_before_anything_moves(tmp_path: Path) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen(1)
        port = taken.getsockname()[1]
        root = tmp_path / "sessions"
        proc = subprocess.run(
            [sys.executable, "-m", "avantsatie", *RUN, "--console", str(port), "--session-dir", str(root)],
            capture_output=True,
            text=True,
            timeout=120,
            env=SUBPROCESS_ENV,
        )
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().splitlines() == [
        f"--console: cannot listen on 127.0.0.1:{port}: Address already in use"
    ]
    assert not list(root.glob("*/events.jsonl"))  # no session was opened


@pytest.mark.parametrize("value", ["abc", "70000", ":8766", "host:"])
def test_a_bad_console_address_is_one_line(value: str) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "avantsatie", "run", "--sim", "--console", value],
        capture_output=True,
        text=True,
        timeout=60,
        env=SUBPROCESS_ENV,
    )
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "expected [HOST:]PORT" in proc.stderr
