"""The viewer's perspective camera in numpy (viewer.js draws with the same one)."""

import math
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from .scene import Scene

YAW = -math.pi / 2 - 0.45  # looking along +x and across it, from the -y side
PITCH = 0.55  # rad above the floor
FOV = math.radians(50)  # vertical field of view
NEAR = 0.05  # m, the near clipping plane
HEIGHT = 1.8  # m, a stickle's height, kept in the framed box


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


def crowd_box(scene: Scene) -> tuple[float, float, float, float]:
    """(x_min, x_max, y_min, y_max) the default view frames: the origin, the
    best stickle's end point and the middle 80 % of the stickles' end points
    (pelvis at the last frame), 1 m margin, at least 4 m square."""
    ends = np.asarray(scene.vertices[:, -1, 0, :2], dtype=np.float64)  # (n, 2)
    best = ends[scene.best_index()]
    box = []
    for c in (0, 1):
        a = np.sort(ends[:, c])
        q10, q90 = (a[math.floor(t * (len(a) - 1) + 0.5)] for t in (0.1, 0.9))
        lo = min(0.0, best[c], q10) - 1
        hi = max(0.0, best[c], q90) + 1
        grow = max(0.0, 4 - (hi - lo)) / 2
        box += [lo - grow, hi + grow]
    return tuple(box)


def arrow_length(box) -> float:
    """The +X arrow's length: a round number of metres, about a quarter of the
    box's x extent."""
    fits = [m for m in (2, 5, 10, 20, 50) if m <= 0.25 * (box[1] - box[0])]
    return float(fits[-1]) if fits else 1.0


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
        (np.abs(s[:, 0] - w / 2) <= 0.46 * w).all()
        and (np.abs(s[:, 1] - h / 2) <= 0.46 * h).all()
    )


def framing(box, size: tuple[int, int]) -> Camera:
    """The default camera: looking at the centre of `box` from the nearest
    distance that keeps it (and a stickle's height above it) in the image."""
    cam = Camera(((box[0] + box[1]) / 2, (box[2] + box[3]) / 2, 0.0), 1.0, size)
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
