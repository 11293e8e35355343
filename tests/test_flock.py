"""Many runs at once: batched breeding, statistics and gene packing give, bit
for bit, what each run gives alone."""

import dataclasses
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stickles.body import load_body
from stickles.config import load_experiment
from stickles.engines import Job, get_engine
from stickles.engines.layout import coef_lanes, pack, write_genes
from stickles.errors import StickleError
from stickles.results.records import GenerationStats
from stickles.rows import over_rows
from stickles.strategies.ga import (
    LEFT_FROM_A,
    LEGS_FROM_B,
    GAState,
    PaperGA,
    wrap_phases,
)
from stickles.strategies.options import GA
from stickles.sweep.flock import Flock, flock_key
from stickles.sweep.packing import ShardEngine
from stickles.world import load_world

BODY = load_body("stickle")


def paper_tell(state: GAState, fitness: np.ndarray, p: GA, body) -> np.ndarray:
    """The paper's step for one run written plainly: the k best (ties to the
    lower index), for A, for B: the left-bred then the leg-bred child, one
    uniform draw over all children, phases by np.mod, then the elite."""
    order = sorted(range(len(fitness)), key=lambda i: (-fitness[i], i))
    parents = state.population[order[: p.top_k]]
    left = body.group_mask(LEFT_FROM_A)
    arms = ~body.group_mask(LEGS_FROM_B)
    children = []
    for a in parents:
        for b in parents:
            children.append(np.where(left[:, None, None], a, b))
            children.append(np.where(arms[:, None, None], a, b))
    out = np.array(children)
    out = out + state.rng.uniform(-p.mutation, p.mutation, size=out.shape)
    phase = np.mod(out[..., 1], 1.0)
    out[..., 1] = np.where(phase < 1.0, phase, 0.0)
    return np.concatenate([out, parents[: p.elite]])


def _scores(rng, runs: int, n: int) -> np.ndarray:
    """Scores (runs, n) with ties: a few distinct values per run."""
    return np.round(rng.normal(size=(runs, n)), 1)


@pytest.mark.parametrize(
    "params, ns, body",
    [
        (GA(initial_population=64, top_k=4, mutation=0.15), 3, "stickle"),
        (GA(initial_population=12, top_k=3, mutation=2.5, elite=2), 2, "asym-leg"),
        (GA(initial_population=5, top_k=2, mutation=0.0, elite=1), 1, "long-legs"),
    ],
)
def test_tell_many_breeds_what_each_run_breeds_alone(params, ns, body):
    body = load_body(body)
    ga = PaperGA(params, body, ns)
    seeds = range(100, 140)
    alone = [ga.init(s) for s in seeds]
    many = [ga.init(s) for s in seeds]
    pops = np.stack([s.population for s in many])
    rngs = [s.rng for s in many]
    scores = np.random.default_rng(0)
    for gen in range(4):
        f = _scores(scores, len(seeds), pops.shape[1])
        pops = ga.tell_many(pops, f, rngs)
        for r, state in enumerate(alone):
            want = paper_tell(state, f[r], params, body)
            alone[r] = GAState(want, gen + 1, state.rng)
            assert pops[r].tobytes() == want.tobytes(), (gen, r)
    assert all(
        a.rng.bit_generator.state == b.bit_generator.state
        for a, b in zip(alone, rngs, strict=True)
    )


def test_runs_resumed_from_saved_states_breed_on_in_a_batch_as_alone():
    params = GA(initial_population=16, top_k=4, mutation=0.15)
    ga = PaperGA(params, BODY, 3)
    states = [ga.init(s) for s in range(30)]
    scores = np.random.default_rng(1)
    for _ in range(2):
        f = _scores(scores, len(states), states[0].population.shape[0])
        states = [ga.tell(s, f[r]) for r, s in enumerate(states)]
    saved = []
    for s in states:
        d = s.state_dict()
        saved.append(json.dumps({**d, "population": d["population"].tolist()}))
    restored = [GAState.from_state(json.loads(t)) for t in saved]
    pops = np.stack([s.population for s in restored])
    rngs = [s.rng for s in restored]
    for _ in range(3):
        f = _scores(scores, len(states), pops.shape[1])
        states = [ga.tell(s, f[r]) for r, s in enumerate(states)]
        pops = ga.tell_many(pops, f, rngs)
        assert pops.tobytes() == np.stack([s.population for s in states]).tobytes()


def test_tell_many_refuses_scores_of_the_wrong_shape_or_not_finite():
    ga = PaperGA(GA(initial_population=8, top_k=2), BODY, 3)
    pops = np.stack([ga.init(s).population for s in range(3)])
    rngs = [np.random.default_rng(s) for s in range(3)]
    with pytest.raises(StickleError, match=r"shape \(3, 8\).*got \(3, 7\)"):
        ga.tell_many(pops, np.zeros((3, 7)), rngs)
    f = np.zeros((3, 8))
    f[2, 5] = np.inf
    with pytest.raises(StickleError, match="NaN or infinity"):
        ga.tell_many(pops, f, rngs)


EDGES = [0.0, -0.0, 1.0, -1.0, 0.5, -1e-20, -1e-300, 1 - 2**-53, -(2**-54), 2.0]
EDGES += [-2.5, 7.25, 2.0**52 + 0.5, -(2.0**52) - 0.5, 2.0**60, -(2.0**60), 1e300]


def _mod_wrap(x: np.ndarray) -> np.ndarray:
    m = np.mod(x, 1.0)
    return np.where(m < 1.0, m, 0.0)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=1))
def test_wrap_phases_is_np_mod_for_every_finite_phase(values):
    x = np.array(values + EDGES, dtype=np.float64)
    want = _mod_wrap(x)
    wrap_phases(x)
    assert x.tobytes() == want.tobytes()


def test_generation_statistics_of_many_rows_are_each_rows_own():
    rng = np.random.default_rng(4)
    for n in (1, 2, 7, 8, 9, 18, 32, 33, 64, 130):
        f = np.round(rng.normal(size=(50, n)) * 10 ** rng.uniform(-3, 3), 2)
        f[0] = 0.0
        f[1, ::2] = -0.0
        many = GenerationStats.many(3, f, [0.5] * 50, [0.25] * 50)
        for row, stats in zip(f, many, strict=True):
            alone = GenerationStats.of(3, row, 0.5, 0.25)
            assert stats == alone
            assert (stats.best, stats.worst) == (row.max(), row.min())
            assert stats.mean == row.mean() and stats.median == np.median(row)
            assert str(stats.best) == str(row.max())  # the sign of a zero too


@pytest.mark.parametrize("genes", [True, False])
@pytest.mark.parametrize("precision", ["float32", "float64"])
@pytest.mark.parametrize("vw", [16, 8, 1])
@pytest.mark.parametrize("n", [32, 18, 64, 5])
def test_genes_written_in_place_are_the_ones_pack_lays_out(precision, vw, n, genes):
    """Two flocks (NS 3 and 2, two bodies, two worlds) in one layout, its
    skeleton packed with zero genes or with none computed (`genes=False`)."""
    rng = np.random.default_rng(n * vw)
    worlds = [load_world("rotating"), load_world("torso-locked")]
    bodies = [BODY, load_body("long-legs")]
    flocks = [(3, 5), (2, 4)]  # (NS, runs)
    pops = [
        rng.uniform(-1, 1, size=(runs, n, BODY.n_dof, ns, 2)) for ns, runs in flocks
    ]
    jobs = [
        Job(p[r], bodies[r % 2], worlds[(r // 2) % 2])
        for p in pops
        for r in range(len(p))
    ]
    full = pack(jobs, precision, vw)
    want = full.coef
    skeleton = [Job(np.zeros_like(j.genomes), j.body, j.world) for j in jobs]
    packed = pack(skeleton, precision, vw, genes=genes)
    if not genes:
        assert not packed.coef.any()
    for name in ("chunks", "itab", "rtab"):
        assert getattr(packed, name).tobytes() == getattr(full, name).tobytes()
    first = 0
    for p in pops:
        write_genes(coef_lanes(packed, first, len(p), BODY.n_dof, p.shape[3]), p)
        first += len(p)
    assert packed.coef.dtype == want.dtype
    assert packed.coef.tobytes() == want.tobytes()


def test_coef_lanes_refuses_jobs_that_are_not_one_block():
    jobs = [
        Job(np.zeros((n, BODY.n_dof, 3, 2)), BODY, load_world("rotating"))
        for n in (32, 32, 16)
    ]
    packed = pack(jobs, "float32", 16)
    assert coef_lanes(packed, 0, 2, BODY.n_dof, 3).shape == (2, 2, BODY.n_dof, 3, 2, 16)
    with pytest.raises(ValueError, match="not one block"):
        coef_lanes(packed, 1, 2, BODY.n_dof, 3)


@pytest.mark.parametrize("rows, row_bytes", [(1, 8), (7, 1 << 20), (300, 4096)])
def test_row_blocks_cover_every_row_once(rows, row_bytes):
    seen = np.zeros(rows, dtype=int)

    def mark(a: int, b: int) -> None:
        seen[a:b] += 1

    over_rows(mark, rows, row_bytes)
    assert (seen == 1).all()


def _setup(seed: int, body: str):
    setup = load_experiment(
        None,
        {
            "engine": "opencl",
            "generations": 4,
            "seed": seed,
            "body": body,
            "ga.initial_population": 24,
            "ga.top_k": 4,
        },
    )
    return dataclasses.replace(setup, world=setup.world.with_frames(12))


def test_a_shard_reuses_its_layout_and_scores_what_a_launch_of_fresh_jobs_does():
    """Generation 0 of 24 stickles a run, then 32: two layouts in 4 launches,
    each launch's scores those of `evaluate_many` on the runs' genomes."""
    setups = [_setup(s, "stickle" if s < 3 else "asym-leg") for s in range(6)]
    assert len({flock_key(s) for s in setups}) == 1
    flock = Flock([f"r{i}" for i in range(6)], setups)
    engine = get_engine("opencl", "float32")
    shard = ShardEngine(engine)
    while not flock.done:
        pairs = zip(flock.population, setups, strict=True)
        jobs = [Job(g, s.body, s.world) for g, s in pairs]
        want = np.stack([e.fitness for e in engine.evaluate_many(jobs)])
        [got] = shard.evaluate([flock])
        assert got.tobytes() == want.tobytes()
        flock.tell(got, np.zeros(6))
    assert shard.layouts == 2
