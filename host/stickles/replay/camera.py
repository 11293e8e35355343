"""The viewer's perspective camera in numpy; viewer.js draws with the same one,
its constants received from here (`constants`, in the page's data)."""

import functools
import math
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from .scene import Scene

YAW = -math.pi / 2 - 0.15  # from the -y side, +x to the right, a little ahead
PITCH = 0.6  # rad above the floor
FOV = math.radians(30)  # vertical field of view
NEAR = 0.05  # m, the near clipping plane
HEIGHT = 1.8  # m, a standing stickle's height, kept in the framed box
FRAME = 0.46  # a framed point's greatest offset from the centre, per image side


def constants() -> dict[str, float]:
    """The camera's constants as the replay page's script reads them."""
    return {
        "yaw": YAW,
        "pitch": PITCH,
        "fov": FOV,
        "near": NEAR,
        "height": HEIGHT,
        "frame": FRAME,
        "label_px": LABEL_PX,
        "label_inset": LABEL_INSET,
    }


@dataclass(frozen=True)
class Camera:
    """An orbit camera: `dist` metres from `target` (3,), at `yaw` about z and
    `pitch` above the floor, for an image of `size` (width, height) pixels."""

    target: tuple[float, float, float]
    dist: float
    size: tuple[int, int]
    yaw: float = YAW
    pitch: float = PITCH
    fov: float = FOV

    @property
    def focal(self) -> float:
        """Pixels per unit of x / depth."""
        return self.size[1] / 2 / math.tan(self.fov / 2)

    @cached_property
    def basis(self) -> tuple[np.ndarray, np.ndarray]:
        """The eye (3,) and the rows right, up, forward (3, 3)."""
        cp, sp = math.cos(self.pitch), math.sin(self.pitch)
        back = np.array([cp * math.cos(self.yaw), cp * math.sin(self.yaw), sp])
        r = np.array([-math.sin(self.yaw), math.cos(self.yaw), 0.0])
        f = -back
        return np.asarray(self.target) + self.dist * back, np.stack(
            [r, np.cross(r, f), f]
        )

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """(..., 3) world points to (..., 3) right, up and depth coordinates."""
        eye, rows = self.basis
        return (np.asarray(points, dtype=np.float64) - eye) @ rows.T

    def to_screen(self, cam: np.ndarray) -> np.ndarray:
        """(..., 3) camera coordinates (depth > 0) to (..., 2) pixels."""
        w, h = self.size
        k = self.focal / cam[..., 2]
        return np.stack([w / 2 + k * cam[..., 0], h / 2 - k * cam[..., 1]], axis=-1)


LEAD = 3  # the leading group: the scene's best scores
SMOOTH = 61  # frames the lead track is averaged over (1 s at 60 fps)
MARGIN = 1.5  # m around the leading group
LABEL_PX = 80  # pixels a metre label needs
LABEL_INSET = 0.3  # m from the framed box's near edge to the metre labels


def _moving_average(a: np.ndarray, window: int) -> np.ndarray:
    """(T, 2) -> (T, 2), averaged over `window` frames (edges repeated)."""
    half = min(window // 2, len(a) - 1)
    if half < 1:
        return a
    padded = np.concatenate([a[:1].repeat(half, 0), a, a[-1:].repeat(half, 0)])
    kernel = np.ones(2 * half + 1) / (2 * half + 1)
    return np.stack(
        [np.convolve(padded[:, c], kernel, mode="valid") for c in range(2)], axis=1
    )


def lead_track(scene: Scene) -> tuple[np.ndarray, tuple[float, float]]:
    """Where the default camera looks at each frame, and what it keeps framed.

    The leading group is the LEAD best stickles of the scene; the track
    (frames + 1, 2) follows the centre of their pelvises (averaged over SMOOTH
    frames). The half extents (x, y) in metres: the group's largest spread
    about the track plus MARGIN (at least 2 m along x and 1.5 m along y), so
    that one camera distance frames the group all along.
    """
    v = np.asarray(scene.vertices[:, :, 0, :2], dtype=np.float64)  # (n, T, 2)
    group = np.argsort(-np.asarray(scene.scores), kind="stable")[:LEAD]
    p = v[group]  # (k, T, 2)
    track = _moving_average((p.min(axis=0) + p.max(axis=0)) / 2, SMOOTH)
    spread = np.abs(p - track[None]).max(axis=(0, 1))  # (2,)
    return track, (max(2.0, spread[0] + MARGIN), max(1.5, spread[1] + MARGIN))


def label_row(
    track: np.ndarray, half, grid: float, f: int, width: float
) -> tuple[float, float]:
    """(metres between the floor's metre labels, their y at frame f) for an
    image `width` pixels wide: every grid line when the framed box leaves
    LABEL_PX pixels a line, else every fifth; along the box's near edge."""
    every = grid if 2 * half[0] / grid * LABEL_PX <= width else 5 * grid
    return every, float(track[min(f, len(track) - 1), 1] - half[1] + LABEL_INSET)


def lead_camera(track: np.ndarray, half, f: int, size: tuple[int, int]) -> Camera:
    """The default camera at frame f: looking at track[f] from the distance
    that frames a box of `half` extents about it."""
    cam = framing((-half[0], half[0], -half[1], half[1]), tuple(size))
    x, y = track[min(f, len(track) - 1)]
    return replace(cam, target=(float(x), float(y), 0.0))


def _fits(cam: Camera, box) -> bool:
    corners = np.array(
        [[x, y, z] for x in box[:2] for y in box[2:] for z in (0.0, HEIGHT)]
    )
    c = cam.to_camera(corners)
    if (c[:, 2] < NEAR).any():
        return False
    s = cam.to_screen(c)
    w, h = cam.size
    return bool(
        (np.abs(s[:, 0] - w / 2) <= FRAME * w).all()
        and (np.abs(s[:, 1] - h / 2) <= FRAME * h).all()
    )


@functools.lru_cache(maxsize=16)
def framing(box: tuple, size: tuple[int, int]) -> Camera:
    """The camera looking at the centre of `box` (x_min, x_max, y_min, y_max)
    from the nearest distance that keeps it (and a stickle's height above it)
    in the image (cached: an animation frames one box at every image)."""
    centre = ((box[0] + box[1]) / 2, (box[2] + box[3]) / 2, 0.0)
    cam = Camera(centre, 1.0, size, yaw=YAW, pitch=PITCH, fov=FOV)
    lo, hi = 0.5, 2000.0
    for _ in range(40):
        mid = math.sqrt(lo * hi)
        if _fits(replace(cam, dist=mid), box):
            hi = mid
        else:
            lo = mid
    return replace(cam, dist=hi)


def clip_segments(
    cam: Camera, a: np.ndarray, b: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World segments a-b (m, 3) clipped to the near plane and projected.

    Returns screen end points (k, 4) as x1, y1, x2, y2, the depth of each
    segment's midpoint (k,), and the mask (m,) of the segments kept.
    """
    ca, cb = cam.to_camera(a), cam.to_camera(b)
    keep = (ca[:, 2] >= NEAR) | (cb[:, 2] >= NEAR)
    ca, cb = ca[keep], cb[keep]
    for p, q in ((ca, cb), (cb, ca)):
        behind = p[:, 2] < NEAR
        s = (NEAR - p[behind, 2]) / (q[behind, 2] - p[behind, 2])
        p[behind] = p[behind] + s[:, None] * (q[behind] - p[behind])
    ends = np.concatenate([cam.to_screen(ca), cam.to_screen(cb)], axis=1)
    return ends, (ca[:, 2] + cb[:, 2]) / 2, keep
