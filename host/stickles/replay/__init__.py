"""Watch the stickles crawl: a self-contained replay page and an animation.

scene      one generation to replay: its stickles' trajectories
from_run   replays of stored runs, re-simulated with recording on
elites     replays of a quality-diversity run's elites, chosen by cell
page       the replay page (viewer.html, .css and .js inlined)
codec      trajectories as small text for the page
camera     the viewer's perspective camera (viewer.js draws with it)
animation  a scene as an animated GIF or MP4
record     one stickle re-simulated into a trajectory (.npz)
cli        the commands `stickles replay` and `stickles record`
"""

from .animation import render_gif
from .page import build_page
from .scene import Scene

__all__ = ["Scene", "build_page", "render_gif"]
