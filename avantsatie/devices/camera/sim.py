"""The simulated webcam: what the configured camera would see of the play area, with a real face in it.

Each frame is rendered through the same pinhole `CameraModel` the tracker inverts: a room (tiled
floor, walls, ceiling, lit from above) ray-cast once, the simulated player's body, and a real
photograph of a face (scikit-image's astronaut, Eileen Collins) on a plane at the player's eyes,
turned and pitched with the player's head (`HeadPose`; the eyes' own pitch is not drawn) and scaled
to a real face's size, then warped into the image with the camera's perspective: a face turned or
pitched away is foreshortened, and one turned further than a frontal face shows (the back or the top
of the head towards the lens) is drawn as hair, not as a face. Sensor noise is added per frame. So
`--sim` exercises the real Haar detector and tracker on frames that look, at the pixel level, like a
webcam's, and the detector loses a player who looks down at the keys as it would lose a real one.

Like a real webcam it need not give what was asked (`[camera.sim]`): another size (rendered at it, with
the configured horizontal field of view, as a 4:3 sensor's mode shows), another pixel format and rate (a
slower camera has no new frame for some grabs), and lost frames (`frame_loss`). It is asked and read back
through the real driver's own `negotiate` (mode.py) on `TwinDevice`'s properties, so what it gives is
logged, warned about and kept in `mode` by the same code as a webcam's.
And the room is not empty: `spectators` walk to and fro behind the play area, facing the screen (their
faces smaller than the player's: farther), and the projector's light on everything changes as its
screens do (`light_swing`). Their time is the frames' (1/fps per rendered frame).
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Callable

import cv2
import numpy as np

from avantsatie.config import PACKAGE_DATA, CameraConfig, CameraTwinConfig
from avantsatie.devices.camera.mode import negotiate
from avantsatie.devices.camera.model import CameraModel
from avantsatie.messages import HeadPose, Vec3

logger = logging.getLogger(__name__)

# The photograph: skimage.data.astronaut(), 512 × 512 RGB, of which the head ships as PHOTO_FILE.
# Measured on it (OpenCV 4.x): the frontal-face
# cascade's box is x 177, y 66, 95 × 95 px; the eye cascade puts the eyes at (202, 101) and (247, 103).
PHOTO_FACE_BOX_W_PX = 95.0
PHOTO_EYES_PX = (224.5, 102.0)
PHOTO_HEAD_CROP = (145, 12, 310, 192)  # x0, y0, x1, y1 in the photograph: hair, face, chin and neck
PHOTO_FILE = PACKAGE_DATA / "assets" / "images" / "astronaut_head.png"
PHOTO_HEAD_ELLIPSE = ((227, 100), (78, 86))  # centre and semi-axes of the head's outline

# The room, in the robot frame (metres): a floor at y = 0 and the walls and ceiling around the play area.
ROOM_CEILING_M = 3.0
ROOM_BACK_WALL_Z_M = 5.0
ROOM_FRONT_WALL_Z_M = -2.5
ROOM_SIDE_WALL_X_M = 4.0
FLOOR_TILE_M = 0.5
LAMP_M = np.array([0.0, 2.9, 1.8])

# The player's body outline on an upright plane turned to the camera: (right, up) metres from the eyes.
# The legs reach down to the floor.
TORSO_M = ((-0.19, -0.17), (0.19, -0.17), (0.23, -0.30), (0.19, -0.82), (-0.19, -0.82), (-0.23, -0.30))
NECK_M = ((-0.05, -0.09), (0.05, -0.09), (0.055, -0.19), (-0.055, -0.19))
SHIRT_BGR = (96, 58, 40)
TROUSERS_BGR = (58, 52, 50)
SKIN_BGR = (120, 150, 205)
HAIR_BGR = (52, 62, 84)

# How far a head may turn from the line of sight to the lens and still show a face. Past this the lens
# sees the side, the top or the back of the head: a real frontal face is gone there, however a flat
# photograph would foreshorten. Within it the photograph is foreshortened and the detector decides (the
# project's detector on a pitched real photograph: found to 40° of pitch, lost from 50°).
FACE_SHOWN_PITCH_RAD = np.radians(60.0)
FACE_SHOWN_YAW_RAD = np.radians(75.0)

# Spectators: the lines they walk along behind the piano (z, metres), their eye heights and speed.
SPECTATOR_LINES_Z_M = (3.3, 4.1, 3.7, 4.5)
SPECTATOR_EYES_M = (1.62, 1.55, 1.70, 1.50)
SPECTATOR_SPEED_M_S = 0.7
SPECTATOR_SPAN_X_M = 2.4  # each walks from −span to +span and back
LIGHT_CHANGE_S = 4.0  # the projector's screens (and their light) change this often

NOISE_SIGMA = 3.0  # grey levels of sensor noise
NOISE_PAD = 64  # the noise bank is this much larger than a frame; each frame uses a random window of it


class TwinDevice:
    """The simulated webcam's device as OpenCV shows one: it takes what is asked where `[camera.sim]`
    leaves it free (0: as asked) and reports what it gives (`VideoCapture.set`/`get`)."""

    def __init__(self, twin: CameraTwinConfig) -> None:
        self.twin = twin
        self.props: dict[int, float] = {}

    def set(self, prop: int, value: float, /) -> bool:
        twin = self.twin
        gives = {
            cv2.CAP_PROP_FRAME_WIDTH: twin.width or value,
            cv2.CAP_PROP_FRAME_HEIGHT: twin.height or value,
            cv2.CAP_PROP_FPS: twin.fps or value,
            cv2.CAP_PROP_FOURCC: float(cv2.VideoWriter.fourcc(*twin.fourcc)),
        }
        self.props[prop] = float(gives.get(prop, value))
        return True

    def get(self, prop: int, /) -> float:
        return self.props.get(prop, 0.0)


class SimCamera:
    """A frame source rendering the simulated play area at frame time from the camera's pose.

    `head_pose()` is read at each grab (from the grabbing thread): the player's head in the robot
    frame (eyes and facing), or None when nobody is there. It must be safe to call from another
    thread; returning an immutable snapshot is enough. `face_width_m` is the simulated person's
    face width as the cascade boxes it; by default the configured average.
    """

    def __init__(
        self,
        config: CameraConfig,
        head_pose: Callable[[], HeadPose | Vec3 | None],
        *,
        seed: int = 0,
        face_width_m: float | None = None,
        noise_sigma: float = NOISE_SIGMA,
    ) -> None:
        twin = config.sim
        self.mode = negotiate(TwinDevice(twin), config, "(simulated)")
        given = {"width": self.mode.width_px, "height": self.mode.height_px}
        self.camera = CameraModel.from_config(config.model_copy(update=given))
        self._frames_per_grab = min(1.0, self.mode.fps / config.fps)  # grabs come at the asked rate
        self._frame_loss = twin.frame_loss
        self._grabs = 0
        self.lost_frames = 0
        self._spectators = twin.spectators
        self._light_swing = twin.light_swing
        self._frame_s = 1.0 / config.fps
        self._rendered = 0
        self.head_pose = head_pose
        self.face_width_m = config.face_width_m if face_width_m is None else face_width_m
        if not self.face_width_m > 0:
            raise ValueError(f"face width {self.face_width_m} m is not positive (expected about 0.15 m)")
        self._rng = np.random.default_rng(seed)
        self._background = _render_room(self.camera)
        self._photo_levels, self._alpha_levels = _head_photo()
        self._metres_per_photo_px = self.face_width_m / PHOTO_FACE_BOX_W_PX
        shape = (self.camera.height_px + NOISE_PAD, self.camera.width_px + NOISE_PAD, 3)
        self.unplugged = False
        self._noise = np.rint(self._rng.standard_normal(shape, dtype=np.float32) * noise_sigma).astype(
            np.int16
        )

    def grab(self) -> np.ndarray | None:
        """A frame of the scene as it is now; None while unplugged (as the webcam gives none), when a slower
        camera has no new one yet, or when it lost it."""
        if self.unplugged:
            return None
        self._grabs += 1
        n = self._grabs
        if int(n * self._frames_per_grab) == int((n - 1) * self._frames_per_grab):
            return None
        if self._frame_loss and self._rng.random() < self._frame_loss:
            self.lost_frames += 1
            return None
        return self.render(self.head_pose())

    def unplug(self) -> None:
        """Fault injection: the camera's cable is pulled (no frames until `plug()`)."""
        self.unplugged = True

    def plug(self) -> None:
        self.unplugged = False

    def close(self) -> None:
        """Nothing to release: the simulated camera holds no device."""

    def __enter__(self) -> SimCamera:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def render(self, head: HeadPose | Vec3 | None) -> np.ndarray:
        """The BGR frame the camera sees with the player's head at `head` (None: an empty room).

        A bare point is a head at those eyes looking straight at the lens.
        """
        frame = self._background.copy()
        t_s = self._rendered * self._frame_s
        self._rendered += 1
        people: list[HeadPose | Vec3] = list(self.spectators_at(t_s))
        if head is not None:
            people.append(head)
        origin = np.asarray(self.camera.position_m)
        for person in sorted(people, key=lambda p: -float(np.linalg.norm(_eyes(p) - origin))):
            self._draw_person(frame, person)  # the farthest first: nearer people hide them
        if self._light_swing:
            frame = cv2.convertScaleAbs(frame, alpha=self.light_at(t_s))
        oy, ox = self._rng.integers(0, NOISE_PAD, size=2)
        noise = self._noise[oy : oy + frame.shape[0], ox : ox + frame.shape[1]]
        return cv2.add(frame, noise, dtype=cv2.CV_8U)

    def spectators_at(self, t_s: float) -> list[Vec3]:
        """Where the spectators' eyes are at frame time `t_s` (they face the screen, so the lens)."""
        out = []
        span = 2 * SPECTATOR_SPAN_X_M
        for i in range(self._spectators):
            walked = (SPECTATOR_SPEED_M_S * t_s + i * span / max(1, self._spectators)) % (2 * span)
            x = -SPECTATOR_SPAN_X_M + (walked if walked <= span else 2 * span - walked)
            out.append((x if i % 2 == 0 else -x, SPECTATOR_EYES_M[i], SPECTATOR_LINES_Z_M[i]))
        return out

    def light_at(self, t_s: float) -> float:
        """The projector's light on the room at `t_s`: a new brightness (×1 ± light_swing) per screen."""
        screen = int(t_s // LIGHT_CHANGE_S)
        level = np.random.default_rng(screen).uniform(-1.0, 1.0)
        return float(1.0 + self._light_swing * level)

    def _draw_person(self, frame: np.ndarray, head: HeadPose | Vec3) -> None:
        eyes = _eyes(head)
        body_right, body_up = _standing_axes(self.camera, eyes)
        floor_drop_m = eyes[1]
        legs = ((-0.17, -0.82), (0.17, -0.82), (0.14, -floor_drop_m), (-0.14, -floor_drop_m))
        for outline, colour in ((legs, TROUSERS_BGR), (TORSO_M, SHIRT_BGR), (NECK_M, SKIN_BGR)):
            self._fill(frame, eyes, body_right, body_up, outline, colour)
        if not isinstance(head, HeadPose):
            self._paste_face(frame, eyes, *self.camera.facing_axes(eyes))
        elif face_shown(self.camera, head):
            self._paste_face(frame, eyes, *head_axes(head))
        else:
            self._fill_head(frame, eyes, *head_axes(head))

    def _fill(
        self,
        frame: np.ndarray,
        eyes: np.ndarray,
        right: np.ndarray,
        up: np.ndarray,
        outline: tuple[tuple[float, float], ...],
        colour: tuple[int, int, int],
    ) -> None:
        corners = np.array([eyes + r * right + u * up for r, u in outline])
        pixels = self.camera.project_many(corners)
        if np.isnan(pixels).any():
            return
        cv2.fillConvexPoly(frame, np.round(pixels * 16).astype(np.int32), colour, cv2.LINE_AA, shift=4)

    def _fill_head(self, frame: np.ndarray, eyes: np.ndarray, right: np.ndarray, up: np.ndarray) -> None:
        """The head seen from the side, above or behind: its outline, in hair."""
        (cx, cy), (ax, ay) = PHOTO_HEAD_ELLIPSE
        m = self._metres_per_photo_px
        centre = eyes + (cx - PHOTO_EYES_PX[0]) * m * right - (cy - PHOTO_EYES_PX[1]) * m * up
        angles = np.linspace(0.0, 2.0 * np.pi, 24, endpoint=False)
        rim = [centre + np.cos(a) * ax * m * right + np.sin(a) * ay * m * up for a in angles]
        pixels = self.camera.project_many(np.array(rim))
        if np.isnan(pixels).any():
            return
        cv2.fillConvexPoly(frame, np.round(pixels * 16).astype(np.int32), HAIR_BGR, cv2.LINE_AA, shift=4)

    def _paste_face(self, frame: np.ndarray, eyes: np.ndarray, right: np.ndarray, up: np.ndarray) -> None:
        x0, y0, x1, y1 = PHOTO_HEAD_CROP
        ex, ey = PHOTO_EYES_PX[0] - x0, PHOTO_EYES_PX[1] - y0
        w, h = x1 - x0, y1 - y0
        src = np.array([[0, 0], [w, 0], [w, h], [0, h]], dtype=np.float64)
        m = self._metres_per_photo_px
        corners = np.array([eyes + (px - ex) * m * right - (py - ey) * m * up for px, py in src])
        dst = self.camera.project_many(corners)
        if np.isnan(dst).any():
            return
        bx0, by0 = np.floor(dst.min(axis=0)).astype(int)
        bx1, by1 = np.ceil(dst.max(axis=0)).astype(int) + 1
        bx0, by0 = max(bx0, 0), max(by0, 0)
        bx1, by1 = min(bx1, frame.shape[1]), min(by1, frame.shape[0])
        if bx1 <= bx0 or by1 <= by0:
            return
        # The photo's mip level just larger than its size on screen, so the warp does not alias.
        on_screen_px = float(np.ptp(dst[:, 0]))
        level = 0
        while level + 1 < len(self._photo_levels) and w / 2 ** (level + 1) >= on_screen_px:
            level += 1
        photo, alpha = self._photo_levels[level], self._alpha_levels[level]
        src_level = src * (photo.shape[1] / w, photo.shape[0] / h)
        warp = cv2.getPerspectiveTransform(
            src_level.astype(np.float32), (dst - (bx0, by0)).astype(np.float32)
        )
        size = (bx1 - bx0, by1 - by0)
        face = cv2.warpPerspective(photo, warp, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        weight = cv2.warpPerspective(alpha, warp, size, flags=cv2.INTER_LINEAR, borderValue=0.0)[..., None]
        patch = frame[by0:by1, bx0:bx1].astype(np.float32)
        frame[by0:by1, bx0:bx1] = (patch + (face.astype(np.float32) - patch) * weight).astype(np.uint8)


def _eyes(head: HeadPose | Vec3) -> np.ndarray:
    return np.asarray(head.eyes_m if isinstance(head, HeadPose) else head, dtype=float)


def head_axes(head: HeadPose) -> tuple[np.ndarray, np.ndarray]:
    """(right, up) of the face's plane as a camera in front of it sees them, for the head's yaw and pitch."""
    cy, sy = np.cos(head.yaw_rad), np.sin(head.yaw_rad)
    cp, sp = np.cos(head.pitch_rad), np.sin(head.pitch_rad)
    facing = np.array([sy * cp, sp, -cy * cp])  # yaw 0 faces −Z (the robot); pitch < 0 looks down
    up = np.array([-sy * sp, cp, cy * sp])  # the top of the head tips forward as it looks down
    return np.cross(up, facing), up


def face_turn_rad(camera: CameraModel, head: HeadPose) -> tuple[float, float]:
    """How far the head is turned from facing the lens: (yaw, pitch) of its facing minus the lens's
    direction from the eyes; pitch negative when the face points below the lens."""
    to_lens = np.asarray(camera.position_m, dtype=float) - np.asarray(head.eyes_m, dtype=float)
    lens_yaw = np.arctan2(to_lens[0], -to_lens[2])
    lens_pitch = np.arctan2(to_lens[1], np.hypot(to_lens[0], to_lens[2]))
    yaw = (head.yaw_rad - lens_yaw + np.pi) % (2.0 * np.pi) - np.pi
    return float(yaw), float(head.pitch_rad - lens_pitch)


def face_shown(camera: CameraModel, head: HeadPose) -> bool:
    """Whether the lens sees the face at all (else the side, top or back of the head)."""
    yaw, pitch = face_turn_rad(camera, head)
    return abs(yaw) <= FACE_SHOWN_YAW_RAD and abs(pitch) <= FACE_SHOWN_PITCH_RAD


def _standing_axes(camera: CameraModel, eyes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(right, up) of an upright body turned towards the camera: vertical, whatever the camera's height."""
    sight = eyes - np.asarray(camera.position_m, dtype=float)
    sight[1] = 0.0
    if np.linalg.norm(sight) < 1e-6:
        return camera.facing_axes(eyes)
    sight /= np.linalg.norm(sight)
    up = np.array([0.0, 1.0, 0.0])
    return np.cross(sight, up), up


@functools.cache
def _head_photo() -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The astronaut's head (cropped from the photograph at PHOTO_HEAD_CROP), and its soft-edged outline,
    as mip levels. The crop ships in the package (assets/images, with its source and licence)."""
    head = cv2.imread(str(PHOTO_FILE), cv2.IMREAD_COLOR)
    if head is None:
        raise FileNotFoundError(f"{PHOTO_FILE}: the simulated camera's face photograph is missing")
    x0, y0, x1, y1 = PHOTO_HEAD_CROP
    assert head.shape[:2] == (y1 - y0, x1 - x0), f"{PHOTO_FILE}: expected a {x1 - x0} × {y1 - y0} crop"
    alpha = np.zeros(head.shape[:2], dtype=np.float32)
    (cx, cy), axes = PHOTO_HEAD_ELLIPSE
    cv2.ellipse(alpha, (cx - x0, cy - y0), axes, 0, 0, 360, 1.0, -1, cv2.LINE_AA)
    alpha = cv2.GaussianBlur(alpha, (0, 0), 3.0)
    photos, alphas = [head], [alpha]
    while min(photos[-1].shape[:2]) >= 16:
        photos.append(cv2.pyrDown(photos[-1]))
        alphas.append(cv2.pyrDown(alphas[-1]))
    return photos, alphas


@functools.lru_cache(maxsize=4)
def _render_room(camera: CameraModel) -> np.ndarray:
    """Ray-cast the empty room once per camera pose: it never moves, so every frame starts from this.

    The image is shared (cached), hence read-only; frames are copies of it.
    """
    v, u = np.mgrid[0 : camera.height_px, 0 : camera.width_px].astype(float) + 0.5
    rays = camera.rays(u, v)
    origin = np.asarray(camera.position_m, dtype=float)
    # Distance along each ray to each surface (inf where the ray runs away from it).
    planes = {
        "floor": (1, 0.0),
        "ceiling": (1, ROOM_CEILING_M),
        "back": (2, ROOM_BACK_WALL_Z_M),
        "front": (2, ROOM_FRONT_WALL_Z_M),
        "left": (0, ROOM_SIDE_WALL_X_M),
        "right": (0, -ROOM_SIDE_WALL_X_M),
    }
    distances = []
    with np.errstate(divide="ignore", invalid="ignore"):
        for axis, offset in planes.values():
            t = (offset - origin[axis]) / rays[..., axis]
            distances.append(np.where(t > 1e-6, t, np.inf))
    stack = np.stack(distances)
    surface = np.argmin(stack, axis=0)
    hit = origin + rays * np.min(stack, axis=0)[..., None]
    x, y, z = hit[..., 0], hit[..., 1], hit[..., 2]

    image = np.empty(hit.shape, dtype=np.float32)
    names = list(planes)
    floor = surface == names.index("floor")
    tile = (np.floor(x / FLOOR_TILE_M) + np.floor(z / FLOOR_TILE_M)) % 2
    grout = (np.abs(x / FLOOR_TILE_M - np.round(x / FLOOR_TILE_M)) < 0.02) | (
        np.abs(z / FLOOR_TILE_M - np.round(z / FLOOR_TILE_M)) < 0.02
    )
    floor_bgr = np.where(tile[..., None] > 0, [[118, 140, 160]], [[104, 124, 146]])
    floor_bgr = np.where(grout[..., None], [[70, 78, 86]], floor_bgr)
    image[floor] = floor_bgr[floor]
    wall_bgr = np.array([196, 204, 208], dtype=np.float32)
    image[~floor] = wall_bgr
    skirting = ~floor & (y < 0.1) & (surface != names.index("ceiling"))
    image[skirting] = (60, 66, 72)
    poster = (surface == names.index("back")) & (np.abs(x + 1.2) < 0.45) & (np.abs(y - 1.5) < 0.6)
    image[poster] = (150, 96, 64)
    door = (surface == names.index("left")) & (np.abs(z - 3.0) < 0.45) & (y < 2.05)
    image[door] = (92, 120, 150)
    # Light from a ceiling lamp: falls off with distance and with the angle it meets the surface at.
    to_lamp = LAMP_M - hit
    lamp_distance = np.linalg.norm(to_lamp, axis=-1)
    light = 0.55 + 0.6 / (1.0 + (lamp_distance / 2.5) ** 2)
    image *= light[..., None]
    image = cv2.GaussianBlur(image, (0, 0), 0.7)  # the lens is not perfectly sharp
    room = np.clip(image, 0, 255).astype(np.uint8)
    room.flags.writeable = False
    return room
