"""One browser-playable video file (PyAV: FFmpeg's encoders ship in its wheel): H.264 in MP4 or VP9 in
WebM, with an optional mono sound track, every frame and sample placed at its own time in seconds.

Times are variable-rate (millisecond time base): a frame is shown from its time until the next one's, so
the file's time is the session's time however irregular the camera's frames were; a first frame later
than 0 s is preceded by a black one at 0 s (browsers start an MP4 at its first frame). The MP4 is
fragmented (a fragment per keyframe, one a second), so a recording cut short by a crash or a full disk
still plays up to its last fragment. Not thread-safe: one thread owns a `VideoFile`.
"""

from __future__ import annotations

import fractions
import math
from pathlib import Path
from typing import Any, Literal

import av
import numpy as np

Codec = Literal["h264", "vp9"]
SUFFIX: dict[str, str] = {"h264": ".mp4", "vp9": ".webm"}
AUDIO_RATE_HZ = 48_000
_MS = fractions.Fraction(1, 1000)
KEYFRAME_S = 1.0  # a keyframe at least this often: seeking in the browser lands within a second


def video_name(codec: Codec) -> str:
    """`video.mp4` or `video.webm`."""
    return "video" + SUFFIX[codec]


class VideoFile:
    """An open video file: `frame(bgr, t_s)` in time order, `sound(samples, t_s)`, then `close()`."""

    def __init__(
        self,
        path: Path,
        codec: Codec,
        size: tuple[int, int],
        *,
        fps: float,
        quality: int = 30,
        audio: bool = False,
        fast: bool = False,
    ) -> None:
        """`fast`: the encoder's fastest setting (drawn pictures, where speed matters more than size)."""
        width, height = size[0] - size[0] % 2, size[1] - size[1] % 2  # 4:2:0 needs even sides
        if width < 2 or height < 2:
            raise ValueError(f"{path}: frame size {size[0]}×{size[1]} px (expected at least 2×2)")
        self.path = path
        self.size = (width, height)
        self.frames = 0
        self.duration_s = 0.0
        options: dict[str, str] = {}
        if codec == "h264":
            options = {"movflags": "frag_keyframe+empty_moov+default_base_moof"}
        self._container: Any = av.open(str(path), "w", options=options)
        stream = self._container.add_stream("libx264" if codec == "h264" else "libvpx-vp9", rate=round(fps))
        stream.width, stream.height, stream.pix_fmt = width, height, "yuv420p"
        stream.codec_context.time_base = _MS
        gop = str(max(1, round(fps * KEYFRAME_S)))
        if codec == "h264":
            preset = "ultrafast" if fast else "veryfast"
            # No B-frames: with them the fragmented MP4 shifts every time by the first frame's gap.
            stream.options = {"preset": preset, "crf": str(min(51, quality)), "g": gop, "bf": "0"}
        else:  # real-time VP9: constant quality, the fastest speed setting
            stream.options = {
                "deadline": "realtime",
                "cpu-used": "8",
                "crf": str(quality),
                "b": "0",
                "g": gop,
            }
        self._video: Any = stream
        self._audio: Any = None
        if audio:
            self._audio = self._container.add_stream(
                "aac" if codec == "h264" else "libopus", rate=AUDIO_RATE_HZ
            )
            self._audio.layout = "mono"
        self._last_ms = -1
        self._closed = False
        self._sound_shift: int | None = None
        self._samples = 0  # sound written, in samples from t = 0
        self._audio_frame = 960 if codec == "vp9" else 1024  # Opus takes 20 ms frames, AAC 1024 samples
        self._pending = np.zeros(0, dtype=np.float32)

    @property
    def has_sound(self) -> bool:
        return self._audio is not None

    def frame(self, bgr: np.ndarray, t_s: float, *, order: Literal["bgr", "rgb"] = "bgr") -> bool:
        """Add a BGR frame (height × width × 3, uint8; `order="rgb"`: RGB, as pygame draws) shown from
        `t_s`; False (skipped) when it is not later than the last one by a millisecond, or its size is not
        the file's."""
        t_ms = round(t_s * 1000.0)
        if t_ms <= self._last_ms or not math.isfinite(t_s):
            return False
        width, height = self.size
        if bgr.shape[0] < height or bgr.shape[1] < width:
            return False
        if self.frames == 0 and t_ms > 0:  # a black lead frame: the file's time starts at 0 (MP4 would shift)
            self._encode(np.zeros((height, width, 3), dtype=np.uint8), 0, order)
        self._encode(bgr[:height, :width], t_ms, order)
        self.duration_s = t_s
        return True

    def _encode(self, pixels: np.ndarray, t_ms: int, order: Literal["bgr", "rgb"]) -> None:
        picture = av.VideoFrame.from_ndarray(np.ascontiguousarray(pixels), format=f"{order}24")
        picture.pts, picture.time_base = t_ms, _MS
        for packet in self._video.encode(picture):
            self._container.mux(packet)
        self._last_ms = t_ms
        self.frames += 1

    def sound(self, samples: np.ndarray, t_s: float) -> None:
        """Add mono float samples (−1…1, AUDIO_RATE_HZ) that began at `t_s`: silence fills a gap before
        them, and what overlaps sound already written is dropped, so the track keeps the session's time."""
        if self._audio is None:
            return
        start = round(t_s * AUDIO_RATE_HZ)
        written = self._samples + len(self._pending)
        chunk = np.asarray(samples, dtype=np.float32).ravel()
        if start > written:
            chunk = np.concatenate([np.zeros(start - written, dtype=np.float32), chunk])
        elif start < written:
            chunk = chunk[written - start :]
        self._pending = np.concatenate([self._pending, chunk])
        size = self._audio_frame
        whole = len(self._pending) // size * size
        for offset in range(0, whole, size):
            self._encode_sound(self._pending[offset : offset + size])
        self._pending = self._pending[whole:]

    def _encode_sound(self, block: np.ndarray) -> None:
        frame = av.AudioFrame.from_ndarray(block[None, :], format="flt", layout="mono")
        frame.sample_rate = AUDIO_RATE_HZ
        frame.pts, frame.time_base = self._samples, fractions.Fraction(1, AUDIO_RATE_HZ)
        self._samples += len(block)
        for packet in self._audio.encode(frame):
            self._mux_sound(packet)

    def _mux_sound(self, packet: Any) -> None:
        """The encoder's priming (AAC 1024 samples, Opus 312) starts before 0: shifted to 0 rather than
        letting the muxer shift every track by it (the pictures' times would then be off by 21 ms; the
        sound is late by as much instead, far under what a viewer notices)."""
        if self._sound_shift is None:
            self._sound_shift = max(0, -(packet.pts or 0))
        if self._sound_shift and packet.pts is not None:
            packet.pts += self._sound_shift
            packet.dts = (
                packet.dts if packet.dts is not None else packet.pts - self._sound_shift
            ) + self._sound_shift
        self._container.mux(packet)

    def close(self) -> None:
        """Flush the encoders and finish the file (idempotent)."""
        if self._closed:
            return
        self._closed = True
        try:
            if self._audio is not None:
                if len(self._pending):
                    block = np.zeros(self._audio_frame, dtype=np.float32)
                    block[: len(self._pending)] = self._pending
                    self._encode_sound(block)
                for packet in self._audio.encode(None):
                    self._mux_sound(packet)
            for packet in self._video.encode(None):
                self._container.mux(packet)
        finally:
            self._container.close()
