"""Gait statistics of one recorded stickle: which limb parts touch the ground,
how far the pelvis moves in a frame, and the mean speed.

The limb parts (which vertices make up the hands, the knees, ...) and the
contact shares are stickles.limbs'; they are re-exported here. The shares
come from the engine (`Job.descriptors`, counted during the rollout) or from
a recorded trajectory (`trajectory_shares`): the same numbers.
"""

from dataclasses import dataclass

import numpy as np

from ..body import Body
from ..limbs import GROUPS, PARTS, UNIONS, group_masks, vertex_groups

STEPS = ("pelvis_step_median", "pelvis_step_p95", "pelvis_step_max")
GAIT_STATS = tuple(f"contact.{g}" for g in GROUPS) + STEPS + ("mean_speed",)


@dataclass(frozen=True)
class Gait:
    """One trajectory's gait statistics; `values` maps each of GAIT_STATS to
    a float (shares in 0..1, pelvis steps in m, speed in m/s)."""

    values: dict[str, float]


def trajectory_shares(contacts: np.ndarray, body: Body) -> np.ndarray:
    """The contact shares (len(GROUPS),) float64 of a recorded trajectory,
    contacts (frames + 1, n_vertices) bool: per group, the mean over frames
    1..N of "a vertex of the group touches"."""
    c = np.asarray(contacts, dtype=bool)[1:]
    return np.array(
        [np.mean(np.any(c[:, m], axis=1)) for m in group_masks(body).values()]
    )


def gait_of(vertices: np.ndarray, shares: np.ndarray, fitness: float, fps: int) -> Gait:
    """Statistics of a recorded stickle.

    vertices: (frames + 1, n_vertices, 3) world positions; shares:
    (len(GROUPS),) its contact shares (`Evaluation.shares` or
    `trajectory_shares`); fitness: its score (m in +x). The pelvis step is the
    3D distance vertex 0 moves from one frame to the next.
    """
    v = np.asarray(vertices, dtype=np.float64)
    values = {
        f"contact.{name}": float(x) for name, x in zip(GROUPS, shares, strict=True)
    }
    step = np.linalg.norm(np.diff(v[:, 0, :], axis=0), axis=1)
    values["pelvis_step_median"] = float(np.median(step))
    values["pelvis_step_p95"] = float(np.percentile(step, 95))
    values["pelvis_step_max"] = float(step.max())
    values["mean_speed"] = float(fitness) / (len(step) / fps)
    return Gait({k: values[k] for k in GAIT_STATS})


__all__ = [
    "GAIT_STATS",
    "GROUPS",
    "PARTS",
    "STEPS",
    "UNIONS",
    "Gait",
    "gait_of",
    "group_masks",
    "trajectory_shares",
    "vertex_groups",
]
