"""Benchmark: the 50 Hz controller with the operator console watched, against none, in one run.

Each trial runs the real program as the installation runs it (`run --sim --headless --autoplay perfect
--console 0`, real time, every device simulated), and reads the controller's own figures: ticks and
missed ticks over the measured window (from `/api/status`, read before and after it, after a 10 s
warm-up), and the tick lateness p99 of the last minute (the session's `controller_stats`, written when
the program stops). During the window, `--clients` console clients (threads here) do what the page
does while someone watches: `GET /api/status` once a second, `GET /api/camera.jpg` twice a second.
Trials of each setting alternate (none, watched, none, …) so that a busy machine loads them alike; the
table shows the median over `--repeats` and the p99 ratio against none of the same run.

    python benchmarks/console_bench.py [--seconds 30] [--repeats 2] [--clients 1,5]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from dataclasses import dataclass
from pathlib import Path

WARMUP_S = 10.0
REPO = Path(__file__).resolve().parent.parent
ENV = {
    **os.environ,
    "SDL_VIDEODRIVER": "dummy",
    "SDL_AUDIODRIVER": "dummy",
    "PYGAME_HIDE_SUPPORT_PROMPT": "1",
    "PYTHONPATH": str(REPO),
}


@dataclass
class Trial:
    clients: int
    cpu_s: float  # the program's CPU time over the window (all its threads)
    ticks: int
    missed: int
    jitter_p99_ms: float
    requests: int
    pictures: int
    failed_requests: int


class Watcher(threading.Thread):
    """One console client: the status at 1 Hz and the picture at 2 Hz, until told to stop."""

    def __init__(self, base: str, token: str, stop: threading.Event) -> None:
        super().__init__(daemon=True)
        self.base, self.token, self.stop = base, token, stop
        self.requests = self.pictures = self.failed = 0

    def _get(self, path: str) -> bytes:
        with urllib.request.urlopen(f"{self.base}{path}?token={self.token}", timeout=5) as response:
            return bytes(response.read())

    def run(self) -> None:
        tick = 0
        while not self.stop.wait(0.5):
            try:
                if self._get("/api/camera.jpg"):
                    self.pictures += 1
                if tick % 2 == 0:
                    json.loads(self._get("/api/status"))
                self.requests += 1 + (tick % 2 == 0)
            except OSError:
                self.failed += 1
            tick += 1


def controller(base: str, token: str) -> dict[str, int]:
    """The controller's counters now, from the console's own status."""
    with urllib.request.urlopen(f"{base}/api/status?token={token}", timeout=10) as response:
        counters: dict[str, int] = json.loads(response.read())["controller"]
        return counters


def cpu_s(pid: int) -> float:
    """A process's CPU time so far (user + system, every thread), from /proc."""
    fields = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def trial(folder: Path, seconds: float, clients: int) -> Trial:
    proc = subprocess.Popen(
        [
            sys.executable,
            *("-m", "avantsatie", "run", "--sim", "--headless", "--autoplay", "perfect", "--seed", "1"),
            *("--console", "127.0.0.1:0", "--session-dir", str(folder)),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        env=ENV,
    )
    assert proc.stdout is not None
    url = ""
    while not url:
        line = proc.stdout.readline()
        if not line:
            raise RuntimeError("the program ended before printing its console line")
        url = line.removeprefix("console: ").strip() if line.startswith("console: ") else ""
    threading.Thread(target=proc.stdout.read, daemon=True).start()  # keep its stdout flowing
    base, _, query = url.partition("/?")
    token = query.removeprefix("token=")
    time.sleep(WARMUP_S)  # start-up (the robot to rest, the detector loaded) is not what is measured
    before, cpu_before = controller(base, token), cpu_s(proc.pid)
    stop = threading.Event()
    watchers = [Watcher(base, token, stop) for _ in range(clients)]
    for w in watchers:
        w.start()
    time.sleep(seconds)
    stop.set()
    for w in watchers:
        w.join()
    after, cpu_after = controller(base, token), cpu_s(proc.pid)
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=120)
    (events,) = folder.glob("*/events.jsonl")
    stats = next(
        json.loads(line)
        for line in events.read_text(encoding="utf-8").splitlines()
        if '"controller_stats"' in line
    )
    return Trial(
        clients,
        cpu_after - cpu_before,
        after["ticks"] - before["ticks"],
        after["missed_ticks"] - before["missed_ticks"],
        stats["jitter_p99_ms"],
        sum(w.requests for w in watchers),
        sum(w.pictures for w in watchers),
        sum(w.failed for w in watchers),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=30.0, help="each trial's length (default 30)")
    parser.add_argument("--repeats", type=int, default=2, help="trials per setting (default 2)")
    parser.add_argument("--clients", default="1,5", help="watching clients per setting (default 1,5)")
    args = parser.parse_args()
    settings = [0, *(int(c) for c in args.clients.split(",") if c.strip())]
    results: dict[int, list[Trial]] = {c: [] for c in settings}
    with tempfile.TemporaryDirectory() as tmp:
        for repeat in range(args.repeats):
            for clients in settings:
                folder = Path(tmp) / f"{clients}-{repeat}"
                t = trial(folder, args.seconds, clients)
                results[clients].append(t)
                print(
                    f"  trial {repeat + 1} with {clients} client(s): {t.cpu_s:.1f} s CPU, {t.ticks} ticks,"
                    f" {t.missed} missed,"
                    f" p99 {t.jitter_p99_ms:.2f} ms, {t.requests} requests ({t.failed_requests} failed)",
                    file=sys.stderr,
                    flush=True,
                )
    base_p99 = statistics.median(t.jitter_p99_ms for t in results[0])
    print(
        f"\nController at 50 Hz, {args.seconds:g} s trials, median of {args.repeats}"
        f" (cores: {os.cpu_count()})\n"
    )
    print("| console clients watching | ticks | missed ticks | missed % | jitter p99 ms | p99 vs none |"
          " program CPU s/s | CPU vs none | requests / s | pictures / s | failed requests |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    base_cpu = statistics.median(t.cpu_s for t in results[0])
    for clients, trials in results.items():
        ticks = statistics.median(t.ticks for t in trials)
        missed = statistics.median(t.missed for t in trials)
        p99 = statistics.median(t.jitter_p99_ms for t in trials)
        cpu = statistics.median(t.cpu_s for t in trials)
        rate = statistics.median(t.requests for t in trials) / args.seconds
        pictures = statistics.median(t.pictures for t in trials) / args.seconds
        missed_pct = 100 * missed / max(ticks + missed, 1)
        print(
            f"| {clients or 'none'} | {ticks:.0f} | {missed:.0f} | {missed_pct:.1f} |"
            f" {p99:.2f} | {p99 / base_p99:.2f}× | {cpu / args.seconds:.3f} | {cpu / base_cpu:.3f}× |"
            f" {rate:.1f} | {pictures:.1f} | {sum(t.failed_requests for t in trials)} |"
        )
    print(f"\nload average at the end: {', '.join(f'{x:.1f}' for x in os.getloadavg())}")
    print(f"one picture (640×480 → 320 px JPEG, the face boxed): {encode_ms():.2f} ms of a worker thread")
    print(f"one status document (built and serialised, on the loop): {status_us():.0f} µs")


def status_us(repeats: int = 2000) -> float:
    """The loop-side time to build and serialise /api/status, on a day in a session (no devices: the
    day and the operator of tests/day_doubles.py, a servo driver's absence read as `missing`)."""
    from avantsatie.console.status import StatusReport

    sys.path.insert(0, str(REPO))
    from tests.day_doubles import DayUnderTest, RobotDouble

    with tempfile.TemporaryDirectory() as tmp:
        under = DayUnderTest(Path(tmp), RobotDouble(), sessions=1)
        session = under.day.open_session(0)
        report = StatusReport(under.console_sources(Path(tmp)))
        start = time.perf_counter()
        for _ in range(repeats):
            json.dumps(report.now())
        elapsed = time.perf_counter() - start
        session.log.close()
    return elapsed / repeats * 1e6


def encode_ms(repeats: int = 50) -> float:
    """The median time to make one camera picture from a smooth 640×480 frame (a photograph, not noise)."""
    import cv2
    import numpy as np

    from avantsatie.console.camera import encode

    noise = np.random.default_rng(1).integers(0, 255, (480, 640, 3), dtype=np.uint8)
    frame = np.asarray(cv2.GaussianBlur(noise, (15, 15), 5), dtype=np.uint8)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        encode(frame, (300, 200, 60, 60))
        times.append(time.perf_counter() - start)
    return statistics.median(times) * 1e3


if __name__ == "__main__":
    main()
