"""A scene as an animated GIF (Pillow) or MP4 (imageio-ffmpeg), for READMEs.

The camera is the viewer's (camera.py): from the side on the leading group,
or following one stickle. The frames are drawn at twice the size and scaled
down, for smooth lines.
"""

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from .. import ranges
from ..body import Body
from ..errors import StickleError
from ..outputs import atomic
from ..ranges import check_option
from ..world import World
from .camera import Camera, clip_segments, label_row, lead_camera, lead_track
from .page import floor_bounds, head_segment
from .scene import Scene

SUPERSAMPLE = 2
EVERY = 3  # simulation frames per image, by default
BEST = (23, 71, 209)  # the best stickle, blue in every world
FOLLOW_DIST = 10.0  # m from the followed stickle, as in the viewer
NEAR_TEXT = 0.05  # m, text nearer the camera than this is not drawn
STICK = 0.03  # m, drawn thickness of a bone, as in the viewer
# The viewer's colours: the paper's yellow (rotating) and red (torso-locked) worlds.
THEMES = {
    True: {
        "bg": (241, 214, 74),
        "grid": (70, 50, 0, 56),
        "major": (70, 50, 0, 107),
        "shadow": (70, 50, 0, 41),
        "ink": (29, 29, 29),
        "best": BEST,
        "line": (70, 50, 0),  # the opaque colour the grid and shadows blend in
    },
    False: {
        "bg": (199, 52, 42),
        "grid": (50, 0, 0, 64),
        "major": (50, 0, 0, 115),
        "shadow": (50, 0, 0, 46),
        "ink": (29, 29, 29),
        "best": BEST,
        "line": (50, 0, 0),
    },
}


def frame_indices(frames: int, every: int) -> range:
    """The simulation frames an animation shows: 0, every, 2 * every, ..."""
    return range(0, frames + 1, every)


def grid_step(extent: float) -> int:
    """Metres between grid lines: at most 120 lines across `extent`."""
    for g in (1, 2, 5, 10, 20, 50):
        if extent / g <= 120:
            return g
    return 100


class _Painter:
    """Draws one scene's frames (sizes in supersampled pixels), with the
    viewer's default camera (on the leading group) or one following stickle
    `follow`."""

    def __init__(self, scene: Scene, world: World, body: Body, size, follow):
        self.scene, self.world, self.follow = scene, world, follow
        self.size = (size[0] * SUPERSAMPLE, size[1] * SUPERSAMPLE)
        self.track, self.half = lead_track(scene)
        self.cam: Camera = lead_camera(self.track, self.half, 0, self.size)
        self.f = 0  # the frame being drawn
        self.bounds = floor_bounds([scene])
        self.theme = THEMES[world.rotation]
        self.seg = np.array(body.segments())  # (n_segments, 2) vertex pairs
        self.head = head_segment(body)
        self.font = ImageFont.load_default(size=13 * SUPERSAMPLE)
        self.bold = ImageFont.load_default(size=16 * SUPERSAMPLE)

    def _lines(self, draw, a, b, fill, width=None, scale=1.0):
        """Segments a-b (m, 3); width None: the bone thickness at its depth."""
        ends, depth, _ = clip_segments(self.cam, a, b)
        self._strokes(draw, ends, depth, fill, width, scale)

    def _strokes(self, draw, ends, depth, fill, width, scale):
        """Projected segments (k, 4) at midpoint depths (k,)."""
        for (x1, y1, x2, y2), z in zip(ends.tolist(), depth.tolist(), strict=True):
            w = width or self._width(z, scale)
            draw.line((x1, y1, x2, y2), fill=fill, width=round(w))
            if width is None and w > 2:
                r = w / 2
                for x, y in ((x1, y1), (x2, y2)):
                    draw.ellipse((x - r, y - r, x + r, y + r), fill=fill)

    def _width(self, depth: float, scale: float) -> float:
        """Pixels of a bone at `depth` m, 1 to 9 (unsupersampled) pixels."""
        return min(max(scale * STICK * self.cam.focal / depth, 1), 9 * SUPERSAMPLE)

    def _text(self, draw, p, text, font):
        c = self.cam.to_camera(np.asarray(p, dtype=np.float64))
        if c[2] > NEAR_TEXT:
            x, y = self.cam.to_screen(c)
            draw.text((x, y), text, fill=self.theme["ink"], font=font, anchor="mm")

    def _floor(self) -> Image.Image:
        """The grid and the metre labels, seen by self.cam."""
        x0, x1, y0, y1 = self.bounds
        t = self.theme
        im = Image.new("RGB", self.size, t["bg"])
        draw = ImageDraw.Draw(im, "RGBA")
        g = grid_step(max(x1 - x0, y1 - y0))
        for x in np.arange(np.ceil(x0 / g) * g, x1 + 1e-9, g):
            major = round(x / g) % 5 == 0
            self._lines(
                draw,
                np.array([[x, y0, 0]]),
                np.array([[x, y1, 0]]),
                t["major" if major else "grid"],
                SUPERSAMPLE * (1 + (x == 0)),
            )
        for y in np.arange(np.ceil(y0 / g) * g, y1 + 1e-9, g):
            major = round(y / g) % 5 == 0
            self._lines(
                draw,
                np.array([[x0, y, 0]]),
                np.array([[x1, y, 0]]),
                t["major" if major else "grid"],
                SUPERSAMPLE * (1 + (y == 0)),
            )
        width = self.size[0] / SUPERSAMPLE
        every, y = label_row(self.track, self.half, g, self.f, width)
        for x in np.arange(np.ceil(x0 / every) * every, x1 + 1e-9, every):
            self._text(draw, (x, y, 0), f"{x:g} m", self.font)
        return im

    def frame(self, f: int) -> Image.Image:
        """The picture at simulation frame f, at the requested size."""
        s, t = self.scene, self.theme
        self.f = f
        if self.follow is None:
            self.cam = lead_camera(self.track, self.half, f, self.size)
        else:
            p = s.vertices[self.follow, f, 0]
            self.cam = replace(self.cam, target=(p[0], p[1], 0.4), dist=FOLLOW_DIST)
        im = self._floor()
        draw = ImageDraw.Draw(im, "RGBA")
        v = np.asarray(s.vertices[:, f], dtype=np.float64)  # (n, nv, 3)
        a, b = v[:, self.seg[:, 0]], v[:, self.seg[:, 1]]  # (n, n_segments, 3)
        flat = np.array([1.0, 1.0, 0.0])
        self._lines(
            draw, (a * flat).reshape(-1, 3), (b * flat).reshape(-1, 3), t["shadow"], 2
        )
        best = s.best_index()
        trail = np.asarray(s.vertices[best, : f + 1 : 2, 0], dtype=np.float64) * flat
        self._lines(draw, trail[:-1], trail[1:], t["best"], 2 * SUPERSAMPLE)
        if self.head is not None:
            h0, h1 = v[:, self.head[0]], v[:, self.head[1]]  # (n, 3)
            neck = (self.seg == self.head).all(axis=1)  # the head bone's segment
            b[:, neck] = (h0 + 0.2 * (h1 - h0))[:, None]
        ends, depth, keep = clip_segments(self.cam, a.reshape(-1, 3), b.reshape(-1, 3))
        owner = np.repeat(np.arange(s.n_stickles), len(self.seg))[keep]
        far_first = np.argsort(-self.cam.to_camera(v[:, 0])[:, 2])
        for k in [k for k in far_first if k != best] + [best]:
            colour, scale = (t["best"], 1.5) if k == best else (t["ink"], 1.0)
            mine = owner == k
            self._strokes(draw, ends[mine], depth[mine], colour, None, scale)
            if self.head is not None:
                self._head(draw, h0[k], h1[k], colour, scale)
        if self.follow is not None:
            self._marker(
                draw, v[self.follow], f"{s.id_prefix}{s.stickle_ids()[self.follow]}"
            )
        self._compass(draw)
        label = f"{s.label} · t = {f / self.world.fps:.2f} s"
        name = f"{s.id_prefix}{s.stickle_ids()[best]}"
        top = f"best {name} {float(s.scores[best]):.2f} m"
        draw.text(
            (10 * SUPERSAMPLE, 8 * SUPERSAMPLE),
            f"{label}\n{top}",
            fill=t["ink"],
            font=self.bold,
        )
        return im.reduce(SUPERSAMPLE)

    def _compass(self, draw) -> None:
        """An arrow in the corner pointing where +X points on screen."""
        _, rows = self.cam.basis
        d = np.array([rows[0, 0], -rows[1, 0]])
        ux, uy = d / (np.linalg.norm(d) or 1.0)
        k = SUPERSAMPLE
        cx, cy, n = self.size[0] - 60 * k, self.size[1] - 36 * k, 22 * k
        tip = (cx + ux * n, cy + uy * n)
        ink = self.theme["ink"]
        draw.line((cx - ux * n, cy - uy * n, *tip), fill=ink, width=3 * k)
        for side in (1, -1):
            barb = (
                tip[0] - ux * 8 * k - side * uy * 5 * k,
                tip[1] - uy * 8 * k + side * ux * 5 * k,
            )
            draw.line((*tip, *barb), fill=ink, width=3 * k)
        at = (cx + ux * (n + 13 * k), cy + uy * (n + 13 * k))
        draw.text(at, "+X", fill=ink, font=self.bold, anchor="mm")

    def _marker(self, draw, vertices: np.ndarray, text: str) -> None:
        """A downward triangle and the name above a stickle (n_vertices, 3)."""
        top = vertices[np.argmax(vertices[:, 2])] + np.array([0.0, 0.0, 0.25])
        c = self.cam.to_camera(top)
        if c[2] <= NEAR_TEXT:
            return
        x, y = self.cam.to_screen(c)
        k = SUPERSAMPLE
        ink = self.theme["ink"]
        draw.polygon(
            [(x - 6 * k, y - 10 * k), (x + 6 * k, y - 10 * k), (x, y)], fill=ink
        )
        draw.text((x, y - 12 * k), text, fill=ink, font=self.bold, anchor="mb")

    def _head(self, draw, h0: np.ndarray, h1: np.ndarray, colour, scale: float):
        """A circle on the head bone h0-h1 (3,), ending at its end point."""
        c = self.cam.to_camera(h0 + 0.6 * (h1 - h0))
        radius = 0.4 * float(np.linalg.norm(h1 - h0))
        if c[2] > radius + 0.05:
            x, y = self.cam.to_screen(c)
            r = radius * self.cam.focal / c[2]
            w = round(self._width(c[2], scale))
            draw.ellipse((x - r, y - r, x + r, y + r), outline=colour, width=w)


def _palette(theme: dict) -> Image.Image:
    """A 64-colour palette: the background blended with each drawing colour
    in 21 steps (what smooth lines on the background are made of)."""
    bg = np.array(theme["bg"], dtype=np.float64)
    steps = np.linspace(0.0, 1.0, 21)[:, None]
    colours = [bg] + [
        (1 - steps[1:]) * bg + steps[1:] * np.array(theme[k][:3])
        for k in ("ink", "best", "line")
    ]
    table = np.round(np.vstack(colours)).astype(np.uint8)
    palette = Image.new("P", (1, 1))
    palette.putpalette(table.ravel().tolist())
    return palette


def _write_gif(images: list[Image.Image], theme: dict, path: Path, fps: float):
    palette = _palette(theme)
    frames = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    frames[0].save(
        path,
        save_all=True,
        append_images=frames[1:],
        duration=round(1000 / fps),
        loop=0,
    )


def _write_mp4(images: list[Image.Image], theme: dict, path: Path, fps: float):
    import imageio_ffmpeg

    writer = imageio_ffmpeg.write_frames(
        str(path), images[0].size, fps=fps, macro_block_size=1
    )
    writer.send(None)
    for im in images:
        writer.send(np.ascontiguousarray(np.asarray(im.convert("RGB"))))
    writer.close()


def render_gif(
    scene: Scene,
    world: World,
    body: Body,
    out_path: str | Path,
    fps: float | None = None,
    size: tuple[int, int] = (640, 360),
    every: int = EVERY,
    follow: int | None = None,
    advance: Callable[[], None] | None = None,
) -> Path:
    """Write `scene` as an animation: `.gif`, or `.mp4` where imageio-ffmpeg is
    installed; returns the path written.

    Shows simulation frames 0, every, 2 * every, ... (`frames // every + 1`
    images of `size` (width, height) pixels) at `fps` images a second, by
    default `world.fps / every`: real time. A GIF stores delays in 10 ms steps.
    The camera is the viewer's default, from the side on the leading group,
    or with `follow` (an index into the scene's stickles) stays 10 m from that
    stickle, marked. advance: called after each image is drawn.
    """
    path = Path(out_path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise StickleError(f"{path}: an animation is a .gif or an .mp4 file")
    if suffix == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise StickleError(
                f"{path}: writing .mp4 needs imageio-ffmpeg "
                "(pip install imageio-ffmpeg); or write a .gif"
            ) from None
        if size[0] % 2 or size[1] % 2:
            raise StickleError(f"{path}: an .mp4 needs an even width and height")
    check_option("every", every, ranges.FRAME_STEP)
    scene.check(body)
    if follow is not None and not 0 <= follow < scene.n_stickles:
        raise StickleError(f"follow {follow} outside 0..{scene.n_stickles - 1}")
    rate = world.fps / every if fps is None else fps
    if not rate > 0:
        raise StickleError(f"fps must be > 0, got {fps}")
    painter = _Painter(scene, world, body, size, follow)
    images = []
    for f in frame_indices(scene.frames, every):
        images.append(painter.frame(f))
        if advance is not None:
            advance()
    write = _write_mp4 if suffix == ".mp4" else _write_gif
    with atomic(path) as tmp:
        write(images, painter.theme, tmp, rate)
    return path
