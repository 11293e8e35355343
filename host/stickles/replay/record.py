"""Trajectories of single stickles, re-simulated and written as .npz files.

The format is documented in docs/record-format.md.
"""

import json
from pathlib import Path
from typing import Any

import numpy as np

from ..body import Body
from ..config import Setup
from ..engines import Job, get_engine
from ..engines.inputs import joint_angles
from ..errors import StickleError
from ..limits import Work, check_work
from ..outputs import TRAJECTORY, atomic, check_file, make_parents
from ..ranges import typed_whole
from ..results.store import open_store
from ..world import World, world_table


def segment_names(body: Body) -> list[str]:
    """One name per `body.segments()` pair: the bone's name, or
    "<bone>.offset" for the rigid connector to an offset attachment point."""
    names = []
    for b in body.bones:
        if b.base >= 0 and b.base != b.start:
            names.append(f"{b.name}.offset")
        names.append(b.name)
    return names


def centre_of_mass(vertices: np.ndarray, body: Body) -> np.ndarray:
    """Centre of mass (..., 3) of world vertices (..., n_vertices, 3): bone
    midpoints weighted by mass, summed in bone order, in float64."""
    v = np.asarray(vertices, dtype=np.float64)
    total = sum(b.mass for b in body.bones)
    g = np.zeros(v.shape[:-2] + (3,))
    for b in body.bones:
        g = g + (0.5 * b.mass / total) * (v[..., b.start, :] + v[..., b.end, :])
    return g


def trajectory(
    genome: np.ndarray,
    body: Body,
    world: World,
    engine: str,
    precision: str,
    device: str | None = None,
) -> dict[str, np.ndarray]:
    """Re-simulate one genome (n_dof, ns, 2) on `engine` (the OpenCL engine
    on `device`) and return the per-frame arrays (see docs/record-format.md)
    plus its fitness."""
    g = np.asarray(genome, dtype=np.float64)[None]
    ev = get_engine(engine, precision, device=device).evaluate(
        Job(g, body, world, (0,))
    )
    vertices = np.asarray(ev.vertices[0], dtype=np.float64)
    return {
        "time": np.arange(world.frames + 1) / world.fps,
        "vertices": vertices,
        "contacts": np.asarray(ev.contacts[0], dtype=bool),
        "joint_angles": joint_angles(g, body, world, precision)[0].astype(np.float64),
        "com": centre_of_mass(vertices, body),
        "fitness": np.float64(ev.fitness[0]),
    }


def body_arrays(body: Body) -> dict[str, np.ndarray]:
    """The once-per-file description of a body's geometry and joints."""
    return {
        "bones": np.array(body.segments(), dtype=np.int32).reshape(-1, 2),
        "bone_names": np.array(segment_names(body)),
        "vertex_names": np.array(body.vertex_names),
        "dof_names": np.array([d.name for d in body.dofs]),
        "dof_groups": np.array([d.group for d in body.dofs]),
        "dof_limits": np.array(
            [(d.lo, d.neutral, d.hi) for d in body.dofs], dtype=np.float64
        ).reshape(-1, 3),
    }


def _index(text: int | str, best: int) -> int:
    """A stickle index, or 'best' (the generation's best stickle, `best`)."""
    if isinstance(text, int):
        return text
    if text.strip() == "best":
        return best
    number = typed_whole(text)
    if number is not None:
        return number
    raise StickleError(f"--index takes a stickle number or 'best', got {text!r}")


def record_run(
    path: str | Path,
    generation: int | str,
    index: int | str,
    out: str | Path,
    run_id: str | None = None,
    force: bool = False,
    device: str | None = None,
) -> dict[str, np.ndarray]:
    """Re-simulate stickle `index` of generation `generation` of a stored run
    with the run's engine and precision, and write it to `out` (.npz).

    A run stored without populations (a sweep's, by default) has only each
    generation's best stickle.

    Args:
        path: A run folder or a results file.
        generation: A number, 'last' or 'best' (the generation of the run's
            best score).
        index: A number or 'best' (the generation's best stickle).
        out: The .npz file, checked before any work.
        run_id: The run (or a unique prefix of its id) in a file holding several.
        force: Replace a file of another kind at `out`.
        device: The OpenCL device of an opencl run.

    Returns:
        The arrays written (the trajectory file's format).
    """
    from .from_run import parse_generations

    out = check_file(out, TRAJECTORY, "--out", force)
    with open_store(path) as store:
        info = store.run(run_id)
        setup = Setup.from_json(info.config, f"{store.path}: run {info.run_id}")
        stats = store.generations(info.run_id)
        gens = parse_generations(str(generation), stats)
        if len(gens) != 1:
            raise StickleError(f"--generation takes one generation, got {generation}")
        generation = gens[0]
        index = _index(index, {g.gen: g for g in stats}[generation].best_index)
        genome, stored_fitness = store.genome(info.run_id, generation, index)
    body = setup.body
    work = Work(1, setup.world.frames, genome.shape[1], body.n_dof, body.n_vertices, 1)
    check_work(work, f"record of run {info.run_id}")
    data: dict[str, Any] = trajectory(
        genome, setup.body, setup.world, info.engine, info.precision, device
    )
    data.update(body_arrays(setup.body))
    data.update(
        {
            "genome": genome,
            "stored_fitness": np.float64(stored_fitness),
            "world": np.array(json.dumps(world_table(setup.world), sort_keys=True)),
            "body": np.array(json.dumps(setup.body_table, sort_keys=True)),
            "run": np.array(
                json.dumps(
                    {
                        "run_id": info.run_id,
                        "name": info.name,
                        "generation": generation,
                        "index": index,
                        "engine": info.engine,
                        "precision": info.precision,
                    },
                    sort_keys=True,
                )
            ),
        }
    )
    make_parents(out)
    with atomic(out) as tmp:
        np.savez_compressed(tmp, **data)
    return data
