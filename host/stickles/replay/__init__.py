"""Watch the stickles crawl: a self-contained replay page and an animation."""

from .animation import render_gif
from .page import build_page
from .scene import Scene

__all__ = ["Scene", "build_page", "render_gif"]
