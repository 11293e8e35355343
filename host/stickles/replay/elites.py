"""Replays of a quality-diversity run's elites: cells of its archive chosen by
their descriptors, re-simulated side by side in one scene.

    knees=0.3,arms=0   the filled cell nearest that point of the grid (its
                       `[qd]` x and y descriptors, in cells; a tie: the lower
                       cell index)
    arms=0             a row: every filled cell in the bin of that share of
                       one descriptor, along the other
    123                cell 123 (pyribs's flat index: ix * y_bins + iy)

Several choices (`stickles replay --elite` given more than once) make one
scene of all their elites, in the order chosen, each labelled by its cell.
"""

import numpy as np

from ..config import Setup
from ..engines import Job, get_engine
from ..errors import StickleError
from ..limbs import GROUPS
from ..limits import Work, check_work
from ..ranges import typed_whole
from ..results.elites import Elites
from ..results.store import open_store
from ..strategies.options import QD
from ..strategies.registry import QD_STRATEGIES
from .scene import Scene


def _values(spec: str, qd: QD) -> dict[str, float]:
    """'knees=0.3,arms=0' as {descriptor: share}, each one of the grid's."""
    out: dict[str, float] = {}
    for part in spec.split(","):
        key, sep, value = part.partition("=")
        key = key.strip()
        if not sep or key not in qd.descriptors:
            raise StickleError(
                f"--elite {spec!r}: give DESCRIPTOR=SHARE pairs of the run's grid "
                f"({qd.x} and {qd.y}), such as {qd.x}=0.3,{qd.y}=0, or a cell "
                f"index 0..{qd.cells - 1}"
            )
        try:
            out[key] = float(value)
        except ValueError:
            raise StickleError(f"--elite {spec!r}: {value!r} is not a number") from None
        if not np.isfinite(out[key]):
            raise StickleError(f"--elite {spec!r}: {value!r} is not a finite number")
    return out


def choose(spec: str, elites: Elites, qd: QD) -> list[int]:
    """Indices into `elites` that `spec` chooses (see the module)."""
    spec = spec.strip()
    if not len(elites):
        raise StickleError("the run's archive is empty: no elite to replay")
    cell = typed_whole(spec)
    if cell is not None and cell >= qd.cells:
        raise StickleError(
            f"--elite {spec}: the run's grid has cells 0..{qd.cells - 1} only"
        )
    if cell is not None:
        found = np.flatnonzero(elites.cells == cell)
        if not found.size:
            raise StickleError(
                f"--elite {spec}: cell {cell} of the run's archive is empty "
                f"({len(elites)} of its {qd.cells} cells are filled)"
            )
        return [int(found[0])]
    values = _values(spec, qd)
    ix, iy = qd.grid_index(elites.cells)
    if len(values) == 1:
        [(key, share)] = values.items()
        axis = "x" if key == qd.x else "y"
        along = ix if axis == "x" else iy
        row = np.flatnonzero(along == qd.bin_of(axis, share))
        if not row.size:
            raise StickleError(f"--elite {spec}: that row of the archive is empty")
        other = iy if axis == "x" else ix
        return [int(i) for i in row[np.argsort(other[row], kind="stable")]]
    gx = (values[qd.x] - qd.x_min) / (qd.x_max - qd.x_min) * qd.x_bins - 0.5
    gy = (values[qd.y] - qd.y_min) / (qd.y_max - qd.y_min) * qd.y_bins - 0.5
    d = (ix - gx) ** 2 + (iy - gy) ** 2
    return [int(np.argmin(d))]  # elites are by cell: a tie takes the lower


def elite_scene(
    path, specs: list[str], run_id: str | None, device: str | None, lanes: bool
) -> tuple[Setup, list[Scene], list[str]]:
    """The scene of a stored quality-diversity run's chosen elites, on the
    run's engine; warnings: a re-simulated distance that differs from the
    stored one."""
    with open_store(path) as store:
        info = store.run(run_id)
        setup = Setup.from_json(info.config, f"{store.path}: run {info.run_id}")
        exp = setup.experiment
        if exp.strategy not in QD_STRATEGIES:
            raise StickleError(
                f"--elite: run {info.run_id} is a {exp.strategy} run, which keeps "
                f"no archive (strategies that do: {', '.join(QD_STRATEGIES)})"
            )
        shape = (setup.body.n_dof, exp.controller.ns, 2)
        elites = store.elites(info.run_id, len(GROUPS), shape, exp.qd.cells)
    chosen = [i for spec in specs for i in choose(spec, elites, exp.qd)]
    body = setup.body
    work = Work(
        len(chosen),
        setup.world.frames,
        exp.controller.ns,
        body.n_dof,
        body.n_vertices,
        len(chosen),
    )
    check_work(work, f"replay of run {info.run_id}'s elites")
    engine = get_engine(exp.engine, exp.precision, device=device)
    ev = engine.evaluate(
        Job(elites.genomes[chosen], body, setup.world, tuple(range(len(chosen))))
    )
    cells = elites.cells[chosen]
    scene = Scene(
        f"elites of cells {', '.join(str(c) for c in cells)}",
        ev.vertices,
        ev.fitness,
        ids=cells,
        id_prefix="cell ",
    )
    stored = elites.distances[chosen]
    warnings = []
    if not np.array_equal(ev.fitness, stored):
        worst = float(np.abs(ev.fitness - stored).max())
        warnings.append(
            f"the elites' re-simulated distances differ from the stored ones by "
            f"up to {worst:.3g} m (another engine, precision or device?)"
        )
    return setup, [scene.in_lanes() if lanes else scene], warnings
