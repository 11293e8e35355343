"""The limb parts of a body: which vertices make up the hands, the knees, ...

Contacts are per vertex (docs/physics.md §3), so a limb part is a set of
vertices. A vertex's group is the limb part whose bone ends at it:

    torso    the pelvis (the root's start), the neck (the root's end), and the
             attachment points that hang off the torso by an offset (the
             shoulders and the hips)
    head     the end of a bone of the head's chain
    elbows   the end of an arm bone that another arm bone continues (the
             upper arm's end: the elbow, where forearm and upper arm meet)
    hands    the end of the last bone of an arm (the forearm's end)
    knees    the end of a leg bone that another leg bone continues (the thigh's)
    feet     the end of the last bone of a leg (the shin's end)

A bone's chain is the DOF group of its joint (`head`, `left_arm`, ...); an
attachment point of a non-root bone takes the group of its parent's part.
`arms` is the union of elbows and hands, `legs` of knees and feet. A contact
share is the fraction of the frames 1..N in which at least one vertex of the
group touches the ground (the engines count them, `Job.descriptors`; the gait
statistics report them).
"""

import numpy as np

from .body import Body

PARTS = ("hands", "elbows", "knees", "feet", "head", "torso")
UNIONS = {"arms": ("hands", "elbows"), "legs": ("knees", "feet")}
GROUPS = PARTS + tuple(UNIONS)


def _bone_parts(body: Body) -> list[str]:
    """The part name of each bone's end vertex, in bone order."""
    chains = []
    for i, bone in enumerate(body.bones):
        groups = {d.group for d in body.dofs if d.bone == i}
        chains.append("torso" if bone.parent < 0 else sorted(groups)[0])
    parts = []
    for i, chain in enumerate(chains):
        continued = any(
            b.parent == i and chains[j] == chain for j, b in enumerate(body.bones)
        )
        if chain in ("torso", "head"):
            parts.append(chain)
        elif chain.endswith("arm"):
            parts.append("elbows" if continued else "hands")
        else:
            parts.append("knees" if continued else "feet")
    return parts


def vertex_groups(body: Body) -> list[str]:
    """The part (one of PARTS) of every vertex, in vertex order."""
    parts = _bone_parts(body)
    out = ["torso"] * body.n_vertices
    for i, bone in enumerate(body.bones):
        out[bone.end] = parts[i]
        if bone.parent >= 0 and bone.start != bone.base:
            out[bone.start] = parts[bone.parent]
    return out


def group_masks(body: Body) -> dict[str, np.ndarray]:
    """Boolean (n_vertices,) mask of each of GROUPS, in GROUPS order."""
    of = np.array(vertex_groups(body))
    masks = {p: of == p for p in PARTS}
    for name, members in UNIONS.items():
        masks[name] = np.isin(of, members)
    return masks


def group_matrix(body: Body) -> np.ndarray:
    """(len(GROUPS), n_vertices) bool: row g is group g's vertex mask."""
    masks = group_masks(body)
    return np.stack([masks[g] for g in GROUPS])


def shares(counts: np.ndarray, frames: int) -> np.ndarray:
    """Contact shares (batch, len(GROUPS)) float64 from integer frame counts:
    count / frames, the same bits as the mean over frames 1..N of a
    per-frame bool.

    Args:
        counts: Integer (batch, len(GROUPS)) frames in contact, per group.
        frames: The frames counted (N).
    """
    return np.asarray(counts, dtype=np.int64) / np.float64(frames)
