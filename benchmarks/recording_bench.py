"""Benchmark: what recording a session costs, recording on against off in the same run.

Part 1, the whole program: `run --sim --headless --autoplay hints` in real time for SECONDS, with
`[recording] video = false` and with `video = true` (every frame of the simulated camera's 1280×720, the
twin microphone's tones in the same file), in turn (off, on, off, on, … for TRIALS pairs: the other load
of a shared machine falls on both alike), stopped by SIGINT; from each session: the 50 Hz controller's
missed ticks and p99 jitter (`controller_stats`), the process's CPU, the frames recorded and their rate in
session time, the file's size per minute; and the medians.

Part 2, `review` of the filmed session (its robot and screen videos drawn at 5 fps, 800 px wide): the
CPU seconds per minute of session.

Part 3, the encoder alone on webcam-like pictures (a photograph panned across a 1280×720 frame with
sensor noise, 30 fps; the simulated camera's flat colours compress far better than a room does): CPU
per frame and size per minute, H.264 and VP9.

    python benchmarks/recording_bench.py [--seconds 60] [--trials 2] [--camera 1280x720]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from avantsatie.config import DEFAULT_CONFIG

ENV = {
    **os.environ,
    "SDL_VIDEODRIVER": "dummy",
    "SDL_AUDIODRIVER": "dummy",
    "PYGAME_HIDE_SUPPORT_PROMPT": "1",
}


def run_session(
    root: Path, video: bool, seconds: float, camera: tuple[int, int]
) -> tuple[dict[str, float], Path]:
    text = DEFAULT_CONFIG.read_text(encoding="utf-8")
    text = text.replace("\nvideo = false", f"\nvideo = {'true' if video else 'false'}")
    text = text.replace('\naudio_device = ""', '\naudio_device = "default"')
    text = text.replace("width = 1280\nheight = 720\n", f"width = {camera[0]}\nheight = {camera[1]}\n")
    config = root / f"config-{video}.toml"
    text = text.replace(
        'scores_dir = "assets/scores"', f'scores_dir = "{DEFAULT_CONFIG.parent / "assets/scores"}"'
    )
    text = text.replace(
        'ebps_table = "assets/robot/ebps.toml"',
        f'ebps_table = "{DEFAULT_CONFIG.parent}/assets/robot/ebps.toml"',
    )
    config.write_text(text, encoding="utf-8")
    sessions = root / f"s-{video}"
    cmd = [sys.executable, "-m", "avantsatie", "run", "--config", str(config), "--sim", "--headless",
           "--autoplay", "hints", "--seed", "5", "--session-dir", str(sessions)]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=ENV)
    time.sleep(seconds)
    proc.send_signal(signal.SIGINT)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    (folder,) = [p for p in sessions.iterdir() if p.is_dir()]
    events = [json.loads(line) for line in (folder / "events.jsonl").read_text().splitlines() if line]
    stats = next(e for e in events if e["type"] == "controller_stats")
    recording = next(e for e in events if e["type"] == "recording")
    end_s = events[-1]["t"]
    out = {
        "missed": stats["missed_ticks"],
        "ticks": stats["ticks"],
        "p99_ms": stats["jitter_p99_ms"],
        "cpu_s": usage.ru_utime + usage.ru_stime,
        "session_s": end_s,
        "frames": recording.get("frames", 0),
        "dropped": recording.get("dropped", 0),
    }
    path = folder / "video.mp4"
    if path.is_file():
        with open(folder / "video_frames.csv", encoding="utf-8") as f:
            times = [float(line.split(",")[1]) for line in list(f)[1:]]
        span = times[-1] - times[0] if len(times) > 1 else 0.0
        out["fps"] = (len(times) - 1) / span if span else 0.0
        out["mb_per_min"] = path.stat().st_size / 1e6 / (recording["duration_s"] / 60.0)
    return out, folder


def review_cpu_s(folder: Path, out: Path, session_s: float) -> float:
    """`review` of `folder` (a subprocess, its defaults): CPU seconds per session minute."""
    cmd = [sys.executable, "-m", "avantsatie", "review", str(folder), "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV)
    _, status, usage = os.wait4(proc.pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"review of {folder} failed")
    return (usage.ru_utime + usage.ru_stime) / (session_s / 60.0)


def natural_frames(count: int, size: tuple[int, int]) -> list[np.ndarray]:
    from skimage import data, transform

    photo = (transform.resize(data.astronaut(), (size[1], size[0] + 200)) * 255).astype(np.uint8)[:, :, ::-1]
    rng = np.random.default_rng(1)
    frames = []
    for k in range(count):
        shift = round(100 + 60 * np.sin(k / 40))
        noisy = photo[:, shift : shift + size[0]].astype(np.int16) + rng.normal(0, 3, (size[1], size[0], 3))
        frames.append(np.clip(noisy, 0, 255).astype(np.uint8))
    return frames


def encode_alone(codec: str, frames: list[np.ndarray], fps: float, root: Path) -> tuple[float, float]:
    from avantsatie.recording.encoder import VideoFile, video_name

    path = root / video_name(codec)  # type: ignore[arg-type]
    video = VideoFile(path, codec, (frames[0].shape[1], frames[0].shape[0]), fps=fps)  # type: ignore[arg-type]
    start = resource.getrusage(resource.RUSAGE_SELF)
    for k, frame in enumerate(frames):
        video.frame(frame, k / fps)
    video.close()
    end = resource.getrusage(resource.RUSAGE_SELF)
    cpu = (end.ru_utime + end.ru_stime) - (start.ru_utime + start.ru_stime)
    return cpu / len(frames) * 1000.0, path.stat().st_size / 1e6 / (len(frames) / fps / 60.0)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seconds", type=float, default=60.0, help="real seconds per session (default 60)")
    parser.add_argument(
        "--camera", default="1280x720", metavar="WxH", help="the camera's size (default 1280x720)"
    )
    parser.add_argument("--trials", type=int, default=2, help="pairs of sessions, off then on (default 2)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        width, height = (int(v) for v in args.camera.lower().split("x"))
        runs: dict[str, list[dict[str, float]]] = {"off": [], "on": []}
        filmed = Path(tmp)
        for k in range(args.trials):
            for name in ("off", "on"):
                root = Path(tmp) / f"{name}{k}"
                root.mkdir()
                result, folder = run_session(root, name == "on", args.seconds, (width, height))
                runs[name].append(result)
                filmed = folder if name == "on" else filmed
        print(
            f"Whole program, {args.seconds:.0f} s real time each, {args.trials} × off then on,"
            f" simulated camera {args.camera} at 30 fps, 50 Hz; load average at the end"
            f" {os.getloadavg()[0]:.1f}"
        )
        print(f"{'recording':<10} {'ticks':>6} {'missed':>7} {'p99 jitter':>11} {'CPU s':>6} {'frames':>7}"
              f" {'dropped':>7} {'fps':>5} {'MB/min':>7}")  # fmt: skip
        rows = [
            (f"{name} {k + 1}", r)
            for k in range(args.trials)
            for name in ("off", "on")
            for r in [runs[name][k]]
        ]
        median = {name: {key: statistics.median(r.get(key, 0.0) for r in runs[name]) for key in runs["on"][0]}
                  for name in ("off", "on")}  # fmt: skip
        rows += [("off median", median["off"]), ("on median", median["on"])]
        for name, r in rows:
            fps, mb = r.get("fps", 0.0), r.get("mb_per_min", 0.0)
            print(
                f"{name:<10} {r['ticks']:>6.0f} {r['missed']:>7.0f} {r['p99_ms']:>8.2f} ms"
                f" {r['cpu_s']:>6.1f} {r['frames']:>7.0f} {r['dropped']:>7.0f} {fps:>5.1f} {mb:>7.2f}"
            )
        off, on = median["off"], median["on"]
        extra_cpu_ms = (on["cpu_s"] - off["cpu_s"]) / max(1, on["frames"]) * 1000.0
        print(f"recording's CPU per frame (on − off, whole process): {extra_cpu_ms:.1f} ms")
        review_s = review_cpu_s(filmed, root / "review", on["session_s"])
        print(
            f"\nreview of the filmed session ({on['session_s']:.0f} s): {review_s:.1f} CPU s a session minute"
        )
        fps = 30.0
        frames = natural_frames(int(20 * fps), (1280, 720))
        print("\nEncoder alone, webcam-like 1280x720 at 30 fps (a photograph panned, sensor noise), 20 s")
        print(f"{'codec':<6} {'CPU ms/frame':>12} {'MB/min':>7}")
        for codec in ("h264", "vp9"):
            cpu_ms, mb = encode_alone(codec, frames, fps, root)
            print(f"{codec:<6} {cpu_ms:>12.1f} {mb:>7.1f}")


if __name__ == "__main__":
    main()
