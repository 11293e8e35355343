"""What quality-diversity archives say: the gait families among the elites,
the grid of best distances, and QD score and coverage by evaluations.

A limb group touches when its contact share (stickles.limbs: the share of
the frames in which a vertex of the group is on the ground) is at least
TOUCH = 5%, the knee-crawl claim's threshold. The gait families, by an
elite's shares (an elite may be of several, or of none):

    knee crawl   knees touch (the paper's "highkick-knee-crawl", Figure 6)
    arm crawl    arms and torso touch, legs do not: a belly slide pulled by
                 the arms ("Legs evolved to become uninvolved - purely an arm
                 crawl", Figure 8's stickles that "slide along on their
                 bellies while pulling themselves forward with their hands")
    wheelbarrow  hands touch, legs and torso do not: the body held up on the
                 hands ("wheel-barrow walk on both hands")
    head pull    the head touches (Figure 12's stickles "use their heads to
                 pull themselves along"; a share cannot tell a pull from a
                 drag)
    feet only    feet touch, and knees, arms and head do not: a walk or
                 shuffle on the feet, the shipped physics' usual gait
"""

from dataclasses import dataclass

import numpy as np

from ..config import Setup
from ..limbs import GROUPS
from ..results.elites import Elites
from ..results.store import Store
from ..strategies.budget import evaluations
from ..strategies.options import QD
from ..strategies.registry import QD_STRATEGIES

TOUCH = 0.05
# family: (groups that touch, groups that do not)
FAMILIES: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "knee crawl": (("knees",), ()),
    "arm crawl": (("arms", "torso"), ("legs",)),
    "wheelbarrow": (("hands",), ("legs", "torso")),
    "head pull": (("head",), ()),
    "feet only": (("feet",), ("knees", "arms", "head")),
}


def family_masks(shares: np.ndarray) -> dict[str, np.ndarray]:
    """Bool (k,) of each family, for shares (k, len(GROUPS))."""
    touch = np.asarray(shares) >= TOUCH
    out = {}
    for name, (yes, no) in FAMILIES.items():
        mask = np.ones(touch.shape[0], dtype=bool)
        for g in yes:
            mask &= touch[:, GROUPS.index(g)]
        for g in no:
            mask &= ~touch[:, GROUPS.index(g)]
        out[name] = mask
    return out


def merged(archives: list[Elites]) -> Elites:
    """One archive of several runs' (of one grid): each cell's furthest
    elite (the first run's on a tie)."""
    nonempty = [a for a in archives if len(a)]
    if not nonempty:
        return archives[0]
    every = Elites(
        *(
            np.concatenate(x)
            for x in zip(
                *(
                    (a.cells, a.gens, a.distances, a.shares, a.genomes)
                    for a in nonempty
                ),
                strict=True,
            )
        )
    )
    order = np.lexsort((-every.distances, every.cells))  # by cell, furthest first
    first = np.ones(len(order), dtype=bool)
    first[1:] = every.cells[order][1:] != every.cells[order][:-1]
    return every.where(order[first])


def grid(elites: Elites, qd: QD) -> np.ndarray:
    """The best distance of each cell (x_bins, y_bins), NaN where empty."""
    out = np.full(qd.cells, np.nan)
    out[elites.cells] = elites.distances
    return out.reshape(qd.x_bins, qd.y_bins)


@dataclass(frozen=True)
class FamilyBest:
    """A family's furthest elite: its distance, index into the archive, the
    number of the archive's elites of the family."""

    distance: float
    index: int
    count: int


def family_bests(elites: Elites) -> dict[str, FamilyBest | None]:
    """Each family's furthest elite (None where the archive has none)."""
    out: dict[str, FamilyBest | None] = {}
    for name, mask in family_masks(elites.shares).items():
        if not mask.any():
            out[name] = None
            continue
        i = int(np.flatnonzero(mask)[np.argmax(elites.distances[mask])])
        out[name] = FamilyBest(float(elites.distances[i]), i, int(mask.sum()))
    return out


def marks(elites: Elites, qd: QD) -> list[tuple[str, float, float]]:
    """(family, x, y) at the centre of each family's furthest elite's cell,
    for the heatmap."""
    out = []
    for name, best in family_bests(elites).items():
        if best is not None:
            x, y = qd.centres(elites.cells[best.index : best.index + 1])
            out.append((name, float(x[0]), float(y[0])))
    return out


def progress(exp, gens: np.ndarray, cells: np.ndarray, scores: np.ndarray):
    """(evaluations, coverage, QD score), each (G,), of a run's archive after
    each generation (`Store.archive_stats`); exp: the run's Experiment."""
    spent = evaluations(exp, int(gens.max()) + 1 if len(gens) else 0)
    return spent[gens], cells / exp.qd.cells, scores


def is_qd(setup: Setup) -> bool:
    """Whether a run's strategy keeps an archive."""
    return setup.experiment.strategy in QD_STRATEGIES


def run_archive(store: Store, run_id: str, setup: Setup) -> Elites:
    """A stored run's archive (its last generation's), its cells checked
    within the run's `[qd]` grid."""
    exp = setup.experiment
    shape = (setup.body.n_dof, exp.controller.ns, 2)
    return store.elites(run_id, len(GROUPS), shape, exp.qd.cells)


def run_progress(store: Store, run_id: str, setup: Setup):
    """`progress` of a stored run."""
    return progress(setup.experiment, *store.archive_stats(run_id))
