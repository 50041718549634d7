"""Typed, frozen messages that cross task boundaries (docs/design.md §3).

Latest-value signals (RobotIntent, FaceTarget, ScreenState) are overwritten, never queued;
events (NoteEvent) are queued and never dropped.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

Vec3 = tuple[float, float, float]


class Expression(enum.Enum):
    """The robot's expressive posture: the hint it gives about the last guess."""

    NEUTRAL = "neutral"
    WARM = "warm"
    COLD = "cold"


class GazeKind(enum.Enum):
    """What the robot looks at (compound gaze)."""

    FACE = "face"
    KEY = "key"
    SCREEN = "screen"
    REST = "rest"


@dataclass(frozen=True, slots=True)
class GazeTarget:
    """A gaze target; `note` is the MIDI note of the key for KEY, else None."""

    kind: GazeKind
    note: int | None = None


FACE = GazeTarget(GazeKind.FACE)
SCREEN = GazeTarget(GazeKind.SCREEN)
REST = GazeTarget(GazeKind.REST)


@dataclass(frozen=True, slots=True)
class RobotIntent:
    """What the game wants of the robot now. A nod is triggered each time `nod_seq` increases."""

    gaze: GazeTarget = FACE
    expression: Expression = Expression.NEUTRAL
    nod_seq: int = 0


@dataclass(frozen=True, slots=True)
class NoteEvent:
    """A key event from the piano. `on` is False for note-off and note-on with velocity 0."""

    note: int
    velocity: int
    channel: int  # 1..16
    on: bool
    t: float  # game seconds when it arrived


@dataclass(frozen=True, slots=True)
class FaceTarget:
    """The tracked face in the robot frame; `visible` False once the tracker reports it lost."""

    position_m: Vec3
    t: float
    visible: bool = True


@dataclass(frozen=True, slots=True)
class BodyMotion:
    """Bodies moving in the camera's view at `t`: horizontal unit bearings from the lens at `origin_m`
    (robot frame), largest first, and the lens's horizontal forward axis (depth is measured along it)."""

    origin_m: Vec3
    forward: Vec3
    bearings: tuple[Vec3, ...]
    t: float


@dataclass(frozen=True, slots=True)
class HeadPose:
    """A (simulated) person's head in the robot frame: where the eyes are and where the face points.

    `yaw_rad` turns about +Y (0 faces −Z, towards the robot and the screen; positive turns towards +X);
    `pitch_rad` is the head's, negative when looking down. The simulated camera renders the face with
    this pose. `eye_pitch_rad` is the eyes' pitch in the head: the gaze is pitched by both together.
    """

    eyes_m: Vec3
    yaw_rad: float = 0.0
    pitch_rad: float = 0.0
    eye_pitch_rad: float = 0.0

    @property
    def gaze_pitch_rad(self) -> float:
        """Where the eyes look, up or down (negative: down): the head's pitch plus the eyes' in it."""
        return self.pitch_rad + self.eye_pitch_rad


class ScreenKind(enum.Enum):
    """One projector screen per game state."""

    START = "start"
    INSTRUCTIONS = "instructions"
    GUESSING = "guessing"
    REPLAY = "replay"
    REPEAT = "repeat"
    FULL_REPLAY = "full_replay"
    LEVEL_COMPLETE = "level_complete"
    CLOSING = "closing"


@dataclass(frozen=True, slots=True)
class ScreenState:
    """Everything a screen needs to draw one game state; fields not used by a kind keep defaults.

    Notes are MIDI numbers. `highlight` indexes `notes` (the key lit on REPLAY/REPEAT/FULL_REPLAY).
    """

    kind: ScreenKind
    level: int = 0  # 1-based; 0 outside levels
    level_count: int = 0
    part: int = 0  # 1-based
    part_count: int = 0
    note_number: int = 0  # GUESSING: which note to discover, 1-based
    part_length: int = 0
    found: tuple[int, ...] = ()  # GUESSING: notes of this part found so far
    notes: tuple[int, ...] = ()  # REPLAY/REPEAT/FULL_REPLAY: the notes shown on the piano
    highlight: int | None = None
    title: str = ""
    composer: str = ""
    page: int = 0  # INSTRUCTIONS: 1-based
    page_count: int = 0
    start_note: int = 62  # START: the key on the icon
    piano_range: tuple[int, int] = (60, 84)


@dataclass(frozen=True, slots=True)
class DeviceStatus:
    """Overlays the screen shows whatever the game state: a device that is down."""

    piano_connected: bool = True
    robot_online: bool = True
    detail: str = field(default="")
    camera_connected: bool = True  # the webcam delivers frames (the robot follows the piano without it)
    camera_detail: str = ""
    out_of_order: bool = False  # a full sessions folder: the whole screen says it is out of order
