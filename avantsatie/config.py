"""The installation's configuration: frozen pydantic models of config.toml, and `load_config()`.

Every model forbids unknown keys and non-finite numbers, so a typo or a `nan` is an error that
names the file and the key, never a silent default. Angles are degrees here (`_deg`), radians
everywhere else; properties with `_rad` do the conversion at this edge.
"""

from __future__ import annotations

import enum
import hashlib
import importlib.resources
import math
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    field_validator,
    model_validator,
)

from avantsatie.errors import ConfigError
from avantsatie.notes import NoteNameError, parse_note, parse_pitch_class
from avantsatie.robot.erik.parameters import ErikParameters

# What ships inside the package (importlib.resources): the default config and the assets it names.
PACKAGE_DATA = Path(str(importlib.resources.files("avantsatie") / "data")).resolve()
DEFAULT_CONFIG = PACKAGE_DATA / "config.toml"

Vec3 = tuple[float, float, float]
PositiveFloat = Annotated[float, Field(gt=0)]
NonNegativeFloat = Annotated[float, Field(ge=0)]


class Model(BaseModel):
    """Base of every config model: frozen, unknown keys rejected, NaN and inf rejected."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class Backend(enum.StrEnum):
    """Which implementation of a device to use."""

    REAL = "real"
    SIM = "sim"


class Condition(enum.StrEnum):
    """The study's between-subjects conditions."""

    ERIK = "erik"
    EBPS = "ebps"
    CONTROL = "control"


def _note(value: Any) -> str:
    if not isinstance(value, str):
        raise ValueError(f"expected a note name like 'C4', got {value!r}")
    try:
        parse_note(value)
    except NoteNameError as err:
        raise ValueError(str(err)) from None
    return value


class GameConfig(Model):
    language: Literal["en", "pt"] = "en"
    pieces: tuple[str, ...] = ("ode_to_joy", "gymnopedie_1")
    scores_dir: Path = Path("assets/scores")
    start_pitch_class: str = "D"
    hot_threshold_semitones: Annotated[int, Field(ge=0, le=24)] = 2
    feedback_delay_s: NonNegativeFloat = 1.2
    feedback_lock_s: NonNegativeFloat = 1.0
    simultaneous_window_s: NonNegativeFloat = 0.15
    instruction_pages: Annotated[int, Field(ge=1, le=12)] = 3
    instruction_page_s: PositiveFloat = 7.0
    level_transition_s: PositiveFloat = 4.0
    replay_gap_s: NonNegativeFloat = 0.25
    closing_s: PositiveFloat = 8.0
    # No note for this long while the game waits for the player ends the session as abandoned.
    abandon_after_s: PositiveFloat = 120.0

    @field_validator("start_pitch_class")
    @classmethod
    def _pitch_class(cls, value: str) -> str:
        try:
            parse_pitch_class(value)
        except NoteNameError:
            raise ValueError(
                f"{value!r} is not a pitch class (expected a letter A–G, optional # or b)"
            ) from None
        return value

    @field_validator("pieces")
    @classmethod
    def _unique_pieces(cls, pieces: tuple[str, ...]) -> tuple[str, ...]:
        if not pieces:
            raise ValueError("the piece order is empty (expected at least one piece)")
        seen: set[str] = set()
        for piece in pieces:
            if piece in seen:
                raise ValueError(f"piece {piece!r} appears twice (expected each piece once)")
            seen.add(piece)
        return pieces


class StudyConfig(Model):
    condition: Condition = Condition.ERIK
    sessions_dir: Path = Path("sessions")


class OperatorConfig(Model):
    """The operator's keys on the projector window (pause, abort, robot rest, next participant)."""

    enabled: bool = False


class ConsoleConfig(Model):
    """The operator's console: the installation watched and steered from a phone's browser (`run
    --console`); off unless enabled. `disk_warn_gb`: below this much free space where the sessions are
    written, the console warns (recordings fill a disk)."""

    enabled: bool = False
    host: str = "127.0.0.1"
    port: Annotated[int, Field(ge=0, le=65535)] = 8766
    disk_warn_gb: NonNegativeFloat = 5.0


class KeyGeometry(Model):
    """Where the floor piano lies, in the robot frame (origin at the robot's base, +Y up, +Z forward)."""

    lowest_key_center_m: Vec3 = (-1.75, 0.0, 1.6)
    key_direction: Vec3 = (1.0, 0.0, 0.0)
    white_key_width_m: PositiveFloat = 0.25
    white_key_depth_m: PositiveFloat = 0.7
    black_key_depth_m: PositiveFloat = 0.4

    @field_validator("key_direction")
    @classmethod
    def _unit(cls, value: Vec3) -> Vec3:
        norm = math.sqrt(sum(c * c for c in value))
        if norm < 1e-9:
            raise ValueError("key_direction is a zero vector (expected a direction such as [1, 0, 0])")
        x, y, z = value
        return (x / norm, y / norm, z / norm)


class PianoTwinConfig(Model):
    """What the simulated floor piano does as a mat piano does (docs/robot.md, "The floor piano")."""

    # Each step on a key and each step off it bounces this many times (off-on on a press, on-off on a
    # release): a mat switch's contacts chatter as the foot lands and lifts.
    chatter_bounces: Annotated[int, Field(ge=0, le=10)] = 1


class PianoConfig(Model):
    backend: Backend = Backend.SIM
    port_pattern: str = "FloorPiano"
    channel: Annotated[int, Field(ge=0, le=16)] = 0
    lowest_note: str = "C4"
    highest_note: str = "C6"
    reconnect_poll_s: PositiveFloat = 1.0
    # A note-on of a key within this long of that key's last event (on or off) is its switch chattering:
    # ignored, logged as `note_ignored` with reason "chatter". A foot re-stepping one key takes longer.
    debounce_s: Annotated[float, Field(ge=0, le=2)] = 0.25
    geometry: KeyGeometry = KeyGeometry()
    sim: PianoTwinConfig = PianoTwinConfig()

    @field_validator("lowest_note", "highest_note")
    @classmethod
    def _notes(cls, value: Any) -> str:
        return _note(value)

    @model_validator(mode="after")
    def _range(self) -> PianoConfig:
        if parse_note(self.lowest_note) >= parse_note(self.highest_note):
            raise ValueError(
                f"lowest_note {self.lowest_note} is not below highest_note {self.highest_note}"
                " (expected lowest_note < highest_note)"
            )
        return self

    @property
    def lowest_midi(self) -> int:
        return parse_note(self.lowest_note)

    @property
    def highest_midi(self) -> int:
        return parse_note(self.highest_note)


class JointConfig(Model):
    """One revolute joint of the robot's serial chain.

    `segment_m` is the offset to the next joint; `pointing` is the segment's direction for ERIK (its
    local +Y, the line of action) when a bracket puts the next pivot off that line; omitted, the
    offset's own direction.
    """

    name: str
    axis: Vec3
    segment_m: Vec3
    pointing: Vec3 | None = None
    min_deg: float = -90.0
    max_deg: float = 90.0

    @model_validator(mode="after")
    def _check(self) -> JointConfig:
        if math.sqrt(sum(c * c for c in self.axis)) < 1e-9:
            raise ValueError("axis is a zero vector (expected a rotation axis such as [0, 1, 0])")
        if self.pointing is not None and math.sqrt(sum(c * c for c in self.pointing)) < 1e-9:
            raise ValueError("pointing is a zero vector (expected a direction such as [0, 1, 0])")
        if self.min_deg >= self.max_deg:
            raise ValueError(f"min_deg {self.min_deg} is not below max_deg {self.max_deg}")
        return self

    @property
    def min_rad(self) -> float:
        return math.radians(self.min_deg)

    @property
    def max_rad(self) -> float:
        return math.radians(self.max_deg)


class ExpressionsConfig(Model):
    """The three expressive postures, joint angles in chain order (degrees)."""

    neutral_deg: tuple[float, ...]
    warm_deg: tuple[float, ...]
    cold_deg: tuple[float, ...]


class FilterConfig(Model):
    """Per-joint motion-filter limits (Nutty Motion Filter, docs/erik.md) as effective limits."""

    velocity_deg_s: PositiveFloat = 240.0
    acceleration_deg_s2: PositiveFloat = 1500.0
    jerk_deg_s3: PositiveFloat = 30000.0
    smoothness: Annotated[float, Field(ge=0, le=1)] = 0.9
    responsiveness: Annotated[float, Field(ge=0, lt=1)] = 0.9
    # The NMF's stabiliser H(σ, ρ) is off by default (as in the author's JS): it is a dead band that lags a
    # walking player by ~11° and halves the breathing at σ = ρ = 0.9 (avantsatie/robot/motion_filter.py).
    stabilizer: bool = False
    order: Literal[1, 2, 3] = 3
    overshoot: bool = False
    preset: Literal["", "slow", "fast_smooth", "fast", "loose", "pendular"] = ""


class NodConfig(Model):
    """The affirmative nod: per-joint offsets (degrees) at key times, added on top of the posture."""

    times_s: tuple[NonNegativeFloat, ...] = (0.0, 0.2, 0.4, 0.6, 0.85)
    offsets_deg: tuple[tuple[float, ...], ...] = (
        (0.0, 0.0, 0.0, 0.0, 0.0),
        (0.0, 12.0, 5.0, 0.0, 0.0),
        (0.0, -1.0, -1.0, 0.0, 0.0),
        (0.0, 7.0, 3.0, 0.0, 0.0),
        (0.0, 0.0, 0.0, 0.0, 0.0),
    )

    @model_validator(mode="after")
    def _keys(self) -> NodConfig:
        if len(self.times_s) < 2 or self.times_s[0] != 0.0:
            raise ValueError("times_s must start at 0 with at least 2 keys (expected e.g. [0.0, 0.2, 0.4])")
        if any(b <= a for a, b in zip(self.times_s, self.times_s[1:], strict=False)):
            raise ValueError(f"times_s {list(self.times_s)} is not increasing (expected increasing times)")
        if len(self.offsets_deg) != len(self.times_s):
            raise ValueError(
                f"offsets_deg has {len(self.offsets_deg)} rows (expected {len(self.times_s)}, one per time)"
            )
        return self


class BreathingConfig(Model):
    """Animacy (docs/erik.md): per joint, two slow incommensurate sinusoids added to the posture."""

    enabled: bool = True
    frequencies_hz: tuple[PositiveFloat, PositiveFloat] = (0.25, 0.41)
    amplitudes_deg: tuple[NonNegativeFloat, ...] = (0.3, 0.8, 0.8, 0.6, 0.5)
    seed: int = 7


class GazeConfig(Model):
    face_lost_hold_s: NonNegativeFloat = 2.0
    rest_direction: Vec3 = (0.0, 0.45, 1.0)
    expression_blend_s: PositiveFloat = 0.6
    target_smoothing_s: PositiveFloat = 0.25


class RobotConfig(Model):
    joints: tuple[JointConfig, ...]
    rest_deg: tuple[float, ...]
    expressions: ExpressionsConfig
    erik: ErikParameters = ErikParameters()  # `[robot.erik]`: the solver's own parameter list
    filter: FilterConfig = FilterConfig()
    gaze: GazeConfig = GazeConfig()
    nod: NodConfig = NodConfig()
    breathing: BreathingConfig = BreathingConfig()
    control_rate_hz: Annotated[float, Field(gt=0, le=500)] = 50.0
    ebps_table: Path = Path("assets/robot/ebps.toml")

    @model_validator(mode="after")
    def _postures_fit_chain(self) -> RobotConfig:
        if not self.joints:
            raise ValueError("the chain has no joints (expected at least one [[robot.joints]])")
        problems = []
        n = len(self.joints)
        named = {"rest_deg": self.rest_deg}
        problems += [
            f"nod.offsets_deg[{i}] has {len(row)} angles (expected {n}, one per joint)"
            for i, row in enumerate(self.nod.offsets_deg)
            if len(row) != n
        ]
        breath = self.breathing.amplitudes_deg
        if len(breath) != n:
            problems.append(f"breathing.amplitudes_deg has {len(breath)} values (expected {n}, 1 per joint)")
        named.update({f"expressions.{k}": v for k, v in self.expressions.model_dump().items()})
        for key, angles in named.items():
            if len(angles) != n:
                problems.append(f"{key} has {len(angles)} angles (expected {n}, one per joint)")
                continue
            for joint, angle in zip(self.joints, angles, strict=True):
                if not joint.min_deg <= angle <= joint.max_deg:
                    problems.append(
                        f"{key}: {angle}° on joint {joint.name!r} is outside its limits"
                        f" (expected {joint.min_deg}° … {joint.max_deg}°)"
                    )
        if problems:
            raise ValueError("; ".join(problems))
        return self


class ServoJointConfig(Model):
    """How one joint maps onto one Dynamixel servo. Whether the model is supported and the joint's limits
    fit the servo's tick range is checked with the other sections (avantsatie/validate.py)."""

    id: Annotated[int, Field(ge=0, le=252)]
    model: str = "XL430-W250"
    offset_deg: float = 0.0
    direction: Literal[1, -1] = 1

    @model_validator(mode="before")
    @classmethod
    def _no_ticks_per_rev(cls, data: Any) -> Any:
        # Once a key: a resolution the bus honoured but the servos' firmware and the twin did not.
        if isinstance(data, dict) and "ticks_per_rev" in data:
            raise ValueError(
                "ticks_per_rev is not configurable: X-series servos have 4096 ticks per turn in position"
                " mode (expected no ticks_per_rev key)"
            )
        return data


class AdelinoJointConfig(Model):
    """How one joint maps onto one hobby servo of the Adelino board, as the author's calibration keeps it.

    pulse = center_pwm ± angle × (pwm_per_rad_pos for angles ≥ 0, pwm_per_rad_neg below), the sign
    flipped when `inverted`; the board only ever gets angles within [min_rad, max_rad].
    """

    center_pwm: Annotated[int, Field(ge=500, le=2500)] = 1500
    pwm_per_rad_pos: Annotated[float, Field(gt=0, le=5000)] = 636.6
    pwm_per_rad_neg: Annotated[float, Field(gt=0, le=5000)] = 636.6
    inverted: bool = False
    min_rad: float = -1.5708
    max_rad: float = 1.5708

    @model_validator(mode="after")
    def _range(self) -> AdelinoJointConfig:
        if self.min_rad >= self.max_rad:
            raise ValueError(f"min_rad {self.min_rad} is not below max_rad {self.max_rad}")
        return self


_ADELINO_JOINT_KEYS = frozenset(AdelinoJointConfig.model_fields)


def _servo_joint_kind(value: Any) -> str:
    """Which [[servos.joints]] model a table is: the Adelino calibration's keys, else a Dynamixel servo."""
    keys = (
        value.keys()
        if isinstance(value, dict)
        else set(type(value).model_fields)
        if isinstance(value, BaseModel)
        else ()
    )
    return "adelino-joint" if _ADELINO_JOINT_KEYS & set(keys) else "dynamixel-joint"


class AdelinoTwinConfig(Model):
    """What the simulated board does on first contact, as the Uno does (docs/adelino.md, "First contact")."""

    # Opening the port resets the Uno (DTR): the bootloader, then the sketch's setup.
    reset_on_open: bool = True
    # From the reset to the first state frame: ~1.4 s bootloader (LED flashes, its 1 s timeout) and the
    # setup's 0.4 s LED self-test; bytes sent meanwhile go to the bootloader, not the sketch.
    boot_s: Annotated[float, Field(ge=0, le=10)] = 1.82
    # A state frame sent before the reset still sits in the USB-serial chip and arrives after the open.
    stale_frame: bool = True
    # While the LED matrix is shown interrupts are off (30 µs per WS2812B pixel): the UART keeps this many
    # bytes (its 2-byte buffer and the one arriving); the rest that arrive meanwhile are lost.
    uart_buffer_bytes: Annotated[int, Field(ge=1, le=64)] = 3
    # The firmware detaches every servo around a show; a servo whose pulse is high at that instant keeps
    # its pin high until it is re-attached and serviced: a pulse stretched to 2.7–30 ms (measured), which
    # the servo reads as past the end of its travel, so it jumps towards that end for as long.
    detach_on_show: bool = True
    stretched_pulse_min_s: Annotated[float, Field(gt=0, le=0.1)] = 0.0027
    stretched_pulse_max_s: Annotated[float, Field(gt=0, le=0.1)] = 0.030

    @model_validator(mode="after")
    def _stretch_range(self) -> AdelinoTwinConfig:
        if self.stretched_pulse_min_s > self.stretched_pulse_max_s:
            raise ValueError(
                f"stretched_pulse_min_s {self.stretched_pulse_min_s} > stretched_pulse_max_s"
                f" {self.stretched_pulse_max_s} (expected min ≤ max)"
            )
        return self


class AdelinoBoardConfig(Model):
    """The Adelino board's link (protocol = "adelino"): link checks, the face's LED matrix."""

    # No state frame for this long (clock and wall time both) means the board is gone.
    silence_s: Annotated[float, Field(gt=0, le=5)] = 0.3
    # No echo of a width we sent for this long means the board is not obeying us.
    echo_timeout_s: Annotated[float, Field(gt=0, le=5)] = 0.4
    # Opening the port resets an Arduino Uno; its bootloader takes ~1.5 s before the first state frame.
    start_timeout_s: Annotated[float, Field(gt=0, le=30)] = 4.0
    # A frame is re-sent after this long without one, so the 500 ms watchdog never trips while we run.
    keepalive_s: Annotated[float, Field(gt=0, lt=0.5)] = 0.1
    led_matrix: bool = False
    led_brightness: Annotated[int, Field(ge=0, le=255)] = 24
    # Which side of the centre `pwm_per_rad_pos` and `pwm_per_rad_neg` mean: "angle" (ours, what `servos
    # calibrate` writes: pos for angles ≥ 0) or "pulse" (the author's calibration tool's: pos for pulses
    # above center_pwm). They differ only for inverted joints; "pulse" reads the author's file as it is.
    calibration_sides: Literal["angle", "pulse"] = "angle"
    sim: AdelinoTwinConfig = AdelinoTwinConfig()


class ServosConfig(Model):
    protocol: Literal["dynamixel", "adelino"] = "dynamixel"
    backend: Backend = Backend.SIM
    port: str = "/dev/ttyUSB0"
    baud: Annotated[int, Field(gt=0)] = 1_000_000
    timeout_s: PositiveFloat = 0.02
    retries: Annotated[int, Field(ge=0, le=10)] = 2
    max_consecutive_failures: Annotated[int, Field(ge=1)] = 5
    status_rate_hz: PositiveFloat = 4.0
    # After the robot went offline on a lost link (a pulled cable, servos or board without power): how
    # often the device is tried again; it comes back within the session, through the motion filter.
    reconnect_s: Annotated[float, Field(gt=0, le=60)] = 0.5
    sim_speed_deg_s: PositiveFloat = 330.0
    profile_velocity_deg_s: PositiveFloat = 300.0
    profile_acceleration_deg_s2: PositiveFloat = 3000.0
    adelino: AdelinoBoardConfig = AdelinoBoardConfig()
    joints: tuple[
        Annotated[
            Annotated[ServoJointConfig, Tag("dynamixel-joint")]
            | Annotated[AdelinoJointConfig, Tag("adelino-joint")],
            Discriminator(_servo_joint_kind),
        ],
        ...,
    ]  # Dynamixel ids, models, tick ranges: checked in avantsatie/validate.py

    @model_validator(mode="after")
    def _joints_fit_protocol(self) -> ServosConfig:
        kind = AdelinoJointConfig if self.protocol == "adelino" else ServoJointConfig
        wrong = [i for i, j in enumerate(self.joints) if not isinstance(j, kind)]
        if wrong:
            keys = "center_pwm, pwm_per_rad_pos, pwm_per_rad_neg, inverted, min_rad, max_rad"
            expected = keys if kind is AdelinoJointConfig else "id, model, offset_deg, direction"
            raise ValueError(
                f"joints {wrong} do not fit protocol {self.protocol!r}"
                f" (expected each [[servos.joints]] with {expected})"
            )
        return self

    @property
    def dynamixel_joints(self) -> tuple[ServoJointConfig, ...]:
        """The joints as Dynamixel servos (protocol "dynamixel": the validator made them all so)."""
        return tuple(j for j in self.joints if isinstance(j, ServoJointConfig))

    @property
    def adelino_joints(self) -> tuple[AdelinoJointConfig, ...]:
        """The joints as the board's calibrated channels (protocol "adelino")."""
        return tuple(j for j in self.joints if isinstance(j, AdelinoJointConfig))


class CameraTwinConfig(Model):
    """What the simulated webcam gives, which need not be what was asked (0: as asked)."""

    width: Annotated[int, Field(ge=0)] = 0
    height: Annotated[int, Field(ge=0)] = 0
    fps: NonNegativeFloat = 0.0
    fourcc: Annotated[str, Field(min_length=4, max_length=4)] = "MJPG"
    # The share of frames the camera drops (a USB-2 bus that cannot keep up).
    frame_loss: Annotated[float, Field(ge=0, lt=1)] = 0.0
    # The room: people walking to and fro behind the play area (facing the screen, so the lens sees
    # their faces, smaller than the player's), and the projector's light on the room changing with the
    # screens (each few seconds a new brightness within ±light_swing).
    spectators: Annotated[int, Field(ge=0, le=4)] = 0
    light_swing: Annotated[float, Field(ge=0, lt=1)] = 0.0


class CameraConfig(Model):
    backend: Backend = Backend.SIM
    # A device index (0 = the first webcam), a device path (/dev/video2, or the stable
    # /dev/v4l/by-id/… name), or a video file's path.
    device: int | str = 0
    width: Annotated[int, Field(gt=0)] = 1280
    height: Annotated[int, Field(gt=0)] = 720
    fps: PositiveFloat = 30.0
    # Exposure through OpenCV's properties: the camera's own auto exposure, or a fixed `exposure` in the
    # driver's units (V4L2: 100 µs steps) for a dark, projector-lit room.
    auto_exposure: bool = True
    exposure: PositiveFloat | None = None
    sim: CameraTwinConfig = CameraTwinConfig()
    position_m: Vec3 = (0.0, 2.2, -1.5)
    yaw_deg: float = 0.0
    pitch_deg: float = -6.0
    horizontal_fov_deg: Annotated[float, Field(gt=1, lt=179)] = 74.0
    face_width_m: PositiveFloat = 0.15
    lost_timeout_s: PositiveFloat = 1.5
    # A face farther from the lens than this is someone behind the play area (a spectator), never the
    # player: the configured camera sees the piano's far corners 3.9 m away.
    player_max_distance_m: PositiveFloat = 4.6
    detect_scale: Annotated[float, Field(gt=0, le=1)] = 0.85
    filter_min_cutoff_hz: PositiveFloat = 1.0
    filter_beta: NonNegativeFloat = 0.5

    @model_validator(mode="after")
    def _exposure(self) -> CameraConfig:
        if not self.auto_exposure and self.exposure is None:
            raise ValueError("auto_exposure is false but no exposure is set (expected exposure = a value)")
        return self


class ScreenConfig(Model):
    fullscreen: bool = False
    width: Annotated[int, Field(ge=320)] = 1920
    height: Annotated[int, Field(ge=240)] = 1080
    window_scale: Annotated[float, Field(gt=0, le=1)] = 0.5
    fps: PositiveFloat = 60.0
    center_m: Vec3 = (0.0, 1.4, -0.6)


class SoundConfig(Model):
    backend: Literal["synth", "midi", "none"] = "synth"
    midi_output_port: str = ""
    volume: Annotated[float, Field(ge=0, le=1)] = 0.6
    echo_player_notes: bool = True


class SimConfig(Model):
    """The simulated world: the player who walks the floor piano."""

    player_eye_height_m: PositiveFloat = 1.6
    walking_speed_m_s: PositiveFloat = 0.9
    step_hold_s: PositiveFloat = 0.35
    think_s: NonNegativeFloat = 1.5
    start_position_m: Vec3 = (0.0, 0.0, 2.6)
    # What a glance at the robot gets wrong: SD of the head's perceived reach and height, metres.
    perception_noise_m: NonNegativeFloat = 0.03
    # Hint players who never notice the robot (the paper saw participants ignore it), 0..1.
    never_notice_share: Annotated[float, Field(ge=0, le=1)] = 0.2
    # A player trusts what it has learned once this many wrong guesses are labelled and recalling
    # the robot's reactions predicts how far they were with at least this skill (sim/learning.py).
    min_evidence_guesses: Annotated[int, Field(ge=3)] = 10
    min_evidence_skill: Annotated[float, Field(gt=0, lt=1)] = 0.15
    # A player guessing without hints rushes after this many wrong guesses in a level: it waits
    # rush_think_s instead of think_s and sweeps the keys nearest to it.
    rush_after_wrong: Annotated[int, Field(ge=0)] = 40
    rush_think_s: NonNegativeFloat = 0.9
    # Now and then the player looks around the room: glances per minute, and how long each lasts.
    room_glances_per_min: NonNegativeFloat = 3.0
    room_glance_s: PositiveFloat = 0.8
    # How a gaze up or down is shared between the eyes and the head: the eyes take up to this much of
    # it (degrees), the head the rest (sim/player.py `split_gaze_pitch`; the yaw is all the head's).
    eye_pitch_down_max_deg: Annotated[float, Field(ge=0, le=45)] = 25.0
    eye_pitch_up_max_deg: Annotated[float, Field(ge=0, le=45)] = 20.0
    # Simulated studies (`simulate`): the controller's rate there (the installation runs
    # robot.control_rate_hz) and the simulated servos' integration step; see docs/simulation.md.
    study_control_rate_hz: Annotated[float, Field(gt=0, le=500)] = 10.0
    study_servo_step_s: Annotated[float, Field(gt=0, le=0.05)] = 0.02


class TrackingConfig(Model):
    """How the robot keeps the player in sight: faces fused with the floor piano, predicted ahead."""

    fuse_piano: bool = True
    fuse_motion: bool = True
    lead_s: NonNegativeFloat = 0.1
    coast_s: NonNegativeFloat = 1.0
    lost_after_s: PositiveFloat = 8.0
    eye_height_m: PositiveFloat = 1.6


class RecordingConfig(Model):
    """Each session's audio-video (participants consent to it: off by default; docs/recording.md)."""

    video: bool = False
    codec: Literal["h264", "vp9"] = "h264"  # video.mp4 (H.264) or video.webm (VP9): both play in browsers
    quality: Annotated[int, Field(ge=0, le=63)] = 30  # the encoder's constant-quality level: lower is larger
    # The microphone, an ALSA device ("default", "hw:1,0"); "" records no sound. Simulated ("sim"
    # backend, as with --sim): the twin plays `sim_audio_file` (a WAV), or generated tones when "".
    audio_device: str = ""
    audio_backend: Backend = Backend.REAL
    sim_audio_file: str = ""
    # The recording stops (the session goes on) when the disk has less than this much free space left.
    min_free_mb: NonNegativeFloat = 500.0


class Config(Model):
    """The whole configuration; `source` is the file it came from (for error messages and digests)."""

    game: GameConfig = GameConfig()
    study: StudyConfig = StudyConfig()
    piano: PianoConfig = PianoConfig()
    robot: RobotConfig
    servos: ServosConfig
    camera: CameraConfig = CameraConfig()
    screen: ScreenConfig = ScreenConfig()
    sound: SoundConfig = SoundConfig()
    sim: SimConfig = SimConfig()
    operator: OperatorConfig = OperatorConfig()
    console: ConsoleConfig = ConsoleConfig()
    tracking: TrackingConfig = TrackingConfig()
    recording: RecordingConfig = RecordingConfig()
    source: Path = Field(default=DEFAULT_CONFIG, exclude=True)
    digest: str = Field(default="", exclude=True)

    @property
    def is_packaged(self) -> bool:
        """Whether this is the default config that ships inside the package."""
        return self.source.parent == PACKAGE_DATA

    def resolve(self, path: Path) -> Path:
        """An input file the config names (a score, the EBPS table): next to the config file if it is
        there, else the copy that ships in the package — so `init DIR` needs to copy only what one edits."""
        if path.is_absolute():
            return path
        local = self.source.parent / path
        packaged = PACKAGE_DATA / path
        return local if local.exists() or not packaged.exists() else packaged

    def output_path(self, path: Path) -> Path:
        """Where an output the config names goes (the sessions folder): relative to the config file's
        folder, or to the current directory for the packaged default (never into site-packages)."""
        if path.is_absolute():
            return path
        return (Path.cwd() if self.is_packaged else self.source.parent) / path

    def all_sim(self) -> Config:
        """The same config with every device simulated (`--sim`)."""
        return self.model_copy(
            update={
                "piano": self.piano.model_copy(update={"backend": Backend.SIM}),
                "servos": self.servos.model_copy(update={"backend": Backend.SIM}),
                "camera": self.camera.model_copy(update={"backend": Backend.SIM}),
                "recording": self.recording.model_copy(update={"audio_backend": Backend.SIM}),
            }
        )


_JOINT_TAGS: dict[str, type[BaseModel]] = {
    "dynamixel-joint": ServoJointConfig,
    "adelino-joint": AdelinoJointConfig,
}


def _location(loc: tuple[int | str, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part.startswith("function-") or part in ("tagged-union", "lax-or-strict", *_JOINT_TAGS):
            continue
        else:
            out += f".{part}" if out else str(part)
    return out or "(top level)"


def _known_keys(loc: tuple[int | str, ...]) -> list[str]:
    """The keys the model at `loc` accepts, for 'unknown key' errors."""
    model: Any = Config
    tags = [i for i, part in enumerate(loc[:-1]) if part in _JOINT_TAGS]
    if tags:  # a [[servos.joints]] table: its keys are those of the model its keys chose
        model, loc = _JOINT_TAGS[str(loc[tags[-1]])], loc[tags[-1] + 1 :]
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        field = getattr(model, "model_fields", {}).get(part)
        if field is None:
            return []
        annotation = field.annotation
        args = getattr(annotation, "__args__", ())
        candidates = [annotation, *args]
        model = next((c for c in candidates if isinstance(c, type) and issubclass(c, BaseModel)), None)
        if model is None:
            return []
    return sorted(k for k in model.model_fields if k not in ("source", "digest"))


_EXPECTED_BY_TYPE = {
    "float_type": "a number",
    "float_parsing": "a number",
    "int_type": "a whole number",
    "int_parsing": "a whole number",
    "int_from_float": "a whole number",
    "string_type": "a string in quotes",
    "bool_type": "true or false",
    "bool_parsing": "true or false",
    "tuple_type": "a list like [1, 2, 3]",
    "list_type": "a list",
    "model_type": "a table",
    "dict_type": "a table",
    "finite_number": "a finite number",
}


def format_validation_error(file: Path, error: ValidationError) -> list[str]:
    """`FILE: location: what is wrong (expected …)` for every problem pydantic found."""
    lines = []
    for item in error.errors():
        loc = tuple(item["loc"])
        where = _location(loc)
        kind = item["type"]
        got = item.get("input")
        if kind == "extra_forbidden":
            known = _known_keys(loc)
            hint = f"expected one of: {', '.join(known)}" if known else "expected no such key"
            lines.append(f"{file}: {where}: unknown key ({hint})")
        elif kind == "missing":
            lines.append(f"{file}: {where}: missing (expected a value for this key)")
        elif kind == "finite_number":
            lines.append(f"{file}: {where}: {got!r} is not a finite number (expected a finite number)")
        elif kind in _EXPECTED_BY_TYPE:
            lines.append(f"{file}: {where}: wrong type, got {got!r} (expected {_EXPECTED_BY_TYPE[kind]})")
        elif kind in ("value_error", "assertion_error"):
            message = str(item.get("ctx", {}).get("error", item["msg"]))
            for part in message.split("; "):
                lines.append(f"{file}: {where}: {part}")
        elif kind in ("literal_error", "enum"):
            expected = item.get("ctx", {}).get("expected", "")
            lines.append(f"{file}: {where}: {got!r} is not allowed (expected {expected})")
        else:
            constraint = item["msg"]
            lines.append(
                f"{file}: {where}: {got!r} is not valid (expected: {constraint[0].lower()}{constraint[1:]})"
            )
    return lines


def read_toml(path: Path) -> dict[str, Any]:
    """Parse a TOML file; errors name the file and the line.

    Raises:
        ConfigError: the file is missing, unreadable or not valid TOML.
    """
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise ConfigError([f"{path}: (file): not found (expected a readable TOML file)"]) from None
    except IsADirectoryError:
        raise ConfigError([f"{path}: (file): is a folder (expected a readable TOML file)"]) from None
    except OSError as err:
        raise ConfigError(
            [f"{path}: (file): cannot be read: {err.strerror} (expected a readable TOML file)"]
        ) from None
    except UnicodeDecodeError as err:
        raise ConfigError(
            [f"{path}: (file): byte {err.start} is not UTF-8 (expected a UTF-8 text file)"]
        ) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        message = str(err)
        line = _toml_error_line(message)
        raise ConfigError([f"{path}: {line}: TOML syntax error: {message} (expected valid TOML)"]) from None


def _toml_error_line(message: str) -> str:
    marker = "at line "
    if marker in message:
        tail = message.split(marker, 1)[1]
        number = "".join(ch for ch in tail if ch.isdigit() or ch == ",").split(",")[0]
        return f"line {number}"
    return "(file)"


def load_config(path: Path | str | None = None) -> Config:
    """Load and validate a config file (default: the repository's config.toml).

    Raises:
        ConfigError: with one `FILE: location: what (expected …)` line per problem.
    """
    file = Path(path) if path is not None else DEFAULT_CONFIG
    data = read_toml(file)
    try:
        config = Config.model_validate(data)
    except ValidationError as err:
        raise ConfigError(format_validation_error(file, err)) from None
    digest = hashlib.sha256(file.read_bytes()).hexdigest()[:16]
    return config.model_copy(update={"source": file.resolve(), "digest": digest})
