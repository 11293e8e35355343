"""One generation to replay: the recorded trajectories of its stickles."""

from dataclasses import dataclass, replace

import numpy as np

from ..body import Body
from ..errors import StickleError

LANE_SPACING = 1.2  # m between the lanes of `Scene.in_lanes`


@dataclass(frozen=True)
class Scene:
    """A generation's stickles moving together from the shared origin.

    label: shown in the generation selector, e.g. "generation 35".
    vertices: (n_stickles, frames + 1, n_vertices, 3) world positions in metres,
        z up, as `Evaluation.vertices`.
    scores: (n_stickles,) fitness in metres.
    best: index (into the n_stickles) of the stickle to highlight; None picks
        the highest score.
    ids: (n_stickles,) the stickles' numbers in their population, shown in the
        list (a scene may hold only the N best); None numbers them 0, 1, ...
    generation: the generation number the URL's `gen=` picks the scene by
        (None: a scene of several generations).
    id_prefix: shown before an id: "#" for a stickle number, "gen " where the
        ids are generation numbers (each generation's best side by side).
    """

    label: str
    vertices: np.ndarray
    scores: np.ndarray
    best: int | None = None
    ids: np.ndarray | None = None
    generation: int | None = None
    id_prefix: str = "#"

    @property
    def n_stickles(self) -> int:
        return self.vertices.shape[0]

    @property
    def frames(self) -> int:
        """Frames after t = 0 (the trajectory holds frames + 1 poses)."""
        return self.vertices.shape[1] - 1

    def best_index(self) -> int:
        if self.best is None:
            return int(np.argmax(self.scores))
        return int(self.best)

    def stickle_ids(self) -> np.ndarray:
        """(n_stickles,) int64 numbers shown for the stickles."""
        if self.ids is None:
            return np.arange(self.n_stickles)
        return np.asarray(self.ids, dtype=np.int64)

    def in_lanes(self, spacing: float = LANE_SPACING) -> "Scene":
        """The scene with its stickles in a row of lanes `spacing` metres apart
        across y, centred on y = 0, the first stickle on the -y side nearest
        the default camera: starts in a row instead of one clump. Fitness is
        distance in +x, so the picture still shows the score."""
        if spacing == 0 or self.n_stickles < 2:
            return self
        shift = (np.arange(self.n_stickles) - (self.n_stickles - 1) / 2) * spacing
        v = np.array(self.vertices, dtype=np.float64, copy=True)
        v[..., 1] += shift[:, None, None]
        return replace(self, vertices=v)

    def check(self, body: Body) -> None:
        """Raise StickleError naming the scene when its arrays do not fit `body`."""
        v, s = np.asarray(self.vertices), np.asarray(self.scores)
        where = f"scene {self.label!r}"
        if v.ndim != 4 or v.shape[2:] != (body.n_vertices, 3) or v.shape[1] < 1:
            raise StickleError(
                f"{where}: vertices must be (n_stickles, frames + 1, "
                f"{body.n_vertices}, 3), got {v.shape}"
            )
        if v.shape[0] < 1:
            raise StickleError(f"{where}: holds no stickle")
        if s.shape != (v.shape[0],):
            raise StickleError(
                f"{where}: scores must be ({v.shape[0]},), got {s.shape}"
            )
        if not np.isfinite(v).all() or not np.isfinite(s).all():
            raise StickleError(f"{where}: positions and scores must be finite")
        if not 0 <= self.best_index() < v.shape[0]:
            raise StickleError(f"{where}: best {self.best} outside 0..{v.shape[0] - 1}")
        if self.ids is not None and np.shape(self.ids) != (v.shape[0],):
            raise StickleError(
                f"{where}: ids must be ({v.shape[0]},), got {np.shape(self.ids)}"
            )
