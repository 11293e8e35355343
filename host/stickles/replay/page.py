"""The replay page: one self-contained HTML file (viewer.html, .css, .js inlined)."""

import html
import json
import math
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..body import Body
from ..errors import StickleError
from ..outputs import atomic
from ..world import World
from . import camera
from .camera import lead_track
from .codec import encode_positions
from .scene import Scene

_HERE = Path(__file__).resolve().parent
DATA_ID = "stickles-data"


def head_segment(body: Body) -> list[int] | None:
    """Vertex pair (start, end) of the bone named "head", drawn with a circle."""
    for b in body.bones:
        if b.name == "head":
            return [b.start, b.end]
    return None


def floor_bounds(scenes: list[Scene], margin: float = 1.0) -> list[float]:
    """[x_min, x_max, y_min, y_max] in whole metres covering every scene."""
    lo = np.min([s.vertices[..., :2].min(axis=(0, 1, 2)) for s in scenes], axis=0)
    hi = np.max([s.vertices[..., :2].max(axis=(0, 1, 2)) for s in scenes], axis=0)
    lo = np.minimum(lo - margin, -2.0)
    hi = np.maximum(hi + margin, 2.0)
    return [
        float(math.floor(lo[0])),
        float(math.ceil(hi[0])),
        float(math.floor(lo[1])),
        float(math.ceil(hi[1])),
    ]


def page_data(
    scenes: list[Scene],
    world: World,
    body: Body,
    title: str,
    advance: Callable[[], None] | None = None,
) -> dict:
    """Everything the viewer reads, as JSON-ready values; advance: called
    after each scene is encoded."""
    out = []
    for s in scenes:
        enc = encode_positions(s.vertices)
        track, half = lead_track(s)
        if advance is not None:
            advance()
        out.append(
            {
                "label": s.label,
                "generation": s.generation,
                "id_prefix": s.id_prefix,
                "n": s.n_stickles,
                "frames": s.frames,
                "best": s.best_index(),
                "ids": s.stickle_ids().tolist(),
                "scores": [float(x) for x in np.asarray(s.scores, dtype=np.float64)],
                "step_mm": enc.step_mm.tolist(),
                "offsets_mm": enc.offsets_mm.tolist(),
                "positions": enc.data,
                "lead_mm": np.round(1000 * track).astype(np.int64).ravel().tolist(),
                "lead_half": [round(h, 3) for h in half],
            }
        )
    return {
        "title": title,
        "world": {"name": world.name, "rotation": world.rotation, "fps": world.fps},
        "body": {
            "name": body.name,
            "n_vertices": body.n_vertices,
            "segments": [list(p) for p in body.segments()],
            "head": head_segment(body),
        },
        "camera": camera.constants(),
        "bounds": floor_bounds(scenes),
        "scenes": out,
    }


def build_page(
    scenes: list[Scene],
    world: World,
    body: Body,
    out_path: str | Path,
    title: str = "stickles replay",
    advance: Callable[[], None] | None = None,
) -> Path:
    """Write the replay of `scenes` (generations, in selector order) to one HTML
    file with its script, style and data inline; returns the path written.
    advance: called after each scene is encoded."""
    if not scenes:
        raise StickleError("a replay page needs at least one scene")
    for s in scenes:
        s.check(body)
    data = json.dumps(
        page_data(scenes, world, body, title, advance), separators=(",", ":")
    )
    parts = {
        "TITLE": html.escape(title),
        "CSS": (_HERE / "viewer.css").read_text(encoding="utf-8"),
        "DATA_ID": DATA_ID,
        "DATA": data.replace("</", "<\\/"),
        "JS": (_HERE / "viewer.js").read_text(encoding="utf-8"),
    }
    template = (_HERE / "viewer.html").read_text(encoding="utf-8")
    page = re.sub(r"\{\{(\w+)\}\}", lambda m: parts[m.group(1)], template)
    out = Path(out_path)
    with atomic(out) as tmp:
        tmp.write_text(page, encoding="utf-8")
    return out
