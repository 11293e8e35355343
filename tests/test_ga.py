"""The paper's GA: breeding order and groups, mutation, selection, state."""

import json

import numpy as np
import pytest

from stickles.body import load_body
from stickles.engines import evaluate
from stickles.errors import StickleError
from stickles.strategies.ga import (
    GAState,
    PaperGA,
    breed,
    mutate,
    random_genomes,
    select,
)
from stickles.strategies.options import GA
from stickles.world import load_world

BODY = load_body("stickle")
NS = 3


def constant_parents(k: int) -> np.ndarray:
    """Parents (k, n_dof, NS, 2) where every value of parent p is p + 1."""
    return np.stack([np.full((BODY.n_dof, NS, 2), p + 1.0) for p in range(k)])


def test_breeding_gives_32_children_from_4_in_the_fixed_order():
    children = breed(constant_parents(4), BODY)
    assert children.shape == (32, BODY.n_dof, NS, 2)
    left_from_a = {"head", "left_arm", "left_leg"}
    arms_from_a = {"head", "left_arm", "right_arm"}
    for a in range(4):
        for b in range(4):
            left, leg = children[2 * (4 * a + b)], children[2 * (4 * a + b) + 1]
            for j, dof in enumerate(BODY.dofs):
                want = a + 1 if dof.group in left_from_a else b + 1
                assert (left[j] == want).all(), (a, b, dof.name)
                want = a + 1 if dof.group in arms_from_a else b + 1
                assert (leg[j] == want).all(), (a, b, dof.name)


def test_every_group_is_inherited_whole():
    children = breed(constant_parents(4), BODY)
    groups = np.array([d.group for d in BODY.dofs])
    for child in children:
        for g in set(groups):
            assert len(np.unique(child[groups == g])) == 1


def test_a_child_of_a_parent_with_itself_is_that_parent():
    parents = np.random.default_rng(3).uniform(size=(4, BODY.n_dof, NS, 2))
    children = breed(parents, BODY)
    for p in range(4):
        i = 2 * (4 * p + p)
        assert (children[i] == parents[p]).all()
        assert (children[i + 1] == parents[p]).all()


def test_tell_breeds_the_top_k_in_rank_order_then_mutates():
    ga = PaperGA(GA(initial_population=8, top_k=4, mutation=0.1), BODY, NS)
    state = ga.init(5)
    fitness = np.array([0.0, 5.0, 1.0, 7.0, 3.0, 6.0, 2.0, 4.0])
    expected_rng = np.random.default_rng(5)
    random_genomes(expected_rng, 8, BODY.n_dof, NS, 0.15)
    parents = state.population[[3, 5, 1, 7]]
    noise = expected_rng.uniform(-0.1, 0.1, size=(32, BODY.n_dof, NS, 2))
    nxt = ga.tell(state, fitness)
    want = breed(parents, BODY) + noise
    assert nxt.generation == 1
    assert nxt.population.shape == (32, BODY.n_dof, NS, 2)
    assert (nxt.population[..., 0] == want[..., 0]).all()
    assert (nxt.population[..., 1] == np.mod(want[..., 1], 1.0)).all()


def test_elite_parents_are_appended_unmutated():
    ga = PaperGA(GA(initial_population=10, top_k=3, elite=2), BODY, NS)
    state = ga.init(0)
    fitness = np.arange(10.0)
    nxt = ga.tell(state, fitness)
    assert nxt.population.shape[0] == 2 * 9 + 2
    assert (nxt.population[-2] == state.population[9]).all()
    assert (nxt.population[-1] == state.population[8]).all()
    assert not (nxt.population[:-2] == state.population[9]).all(axis=(1, 2, 3)).any()


def test_generation_zero_draws_amplitudes_then_phases():
    ga = PaperGA(GA(initial_population=64, diversity=0.15), BODY, NS)
    pop = ga.ask(ga.init(11))
    assert pop.shape == (64, BODY.n_dof, NS, 2)
    assert np.abs(pop[..., 0]).max() <= 0.15
    assert pop[..., 1].min() >= 0 and pop[..., 1].max() < 1
    rng = np.random.default_rng(11)
    amp = rng.uniform(-0.15, 0.15, size=(64, BODY.n_dof, NS))
    phase = rng.uniform(0, 1, size=(64, BODY.n_dof, NS))
    assert (pop[..., 0] == amp).all() and (pop[..., 1] == phase).all()


def test_mutation_moves_each_value_by_at_most_m_and_wraps_phases():
    rng = np.random.default_rng(0)
    g = np.zeros((500, BODY.n_dof, NS, 2))
    g[..., 1] = rng.uniform(0, 1, size=g.shape[:-1])
    g[:100, ..., 1] = 0.99
    g[100:200, ..., 1] = 0.005
    out = mutate(g, np.random.default_rng(1), 0.15)
    assert np.abs(out[..., 0] - g[..., 0]).max() <= 0.15
    assert np.abs(out[..., 0]).max() > 0.14
    assert out[..., 1].min() >= 0 and out[..., 1].max() < 1
    step = np.abs(out[..., 1] - g[..., 1])
    assert np.minimum(step, 1 - step).max() <= 0.15 + 1e-12
    assert (out[:100, ..., 1] < 0.15).any()  # wrapped past 1
    assert (out[100:200, ..., 1] > 0.85).any()  # wrapped below 0


def test_mutation_is_one_uniform_draw_over_the_whole_array():
    g = np.random.default_rng(2).uniform(0, 0.5, size=(6, BODY.n_dof, NS, 2))
    noise = np.random.default_rng(9).uniform(-0.2, 0.2, size=g.shape)
    out = mutate(g, np.random.default_rng(9), 0.2)
    assert (out[..., 0] == g[..., 0] + noise[..., 0]).all()
    assert (out[..., 1] == np.mod(g[..., 1] + noise[..., 1], 1.0)).all()


def test_a_phase_that_rounds_up_to_one_wraps_to_zero():
    g = np.zeros((1, 1, 1, 2))
    g[..., 1] = -1e-20  # np.mod(-1e-20, 1.0) == 1.0 in float64
    assert mutate(g, np.random.default_rng(0), 0.0)[..., 1] == 0.0


def test_top_k_ties_go_to_the_lower_index():
    assert list(select(np.array([1.0, 3.0, 3.0, 2.0, 3.0]), 3)) == [1, 2, 4]
    assert list(select(np.zeros(6), 4)) == [0, 1, 2, 3]
    assert list(select(np.array([2.0, 5.0, 2.0, 5.0]), 4)) == [1, 3, 0, 2]


def _run(seed: int, gens: int = 4) -> list[np.ndarray]:
    ga = PaperGA(GA(initial_population=12, top_k=3), BODY, NS)
    state = ga.init(seed)
    pops = []
    for _ in range(gens):
        pop = ga.ask(state)
        pops.append(pop)
        state = ga.tell(state, pop[..., 0].sum(axis=(1, 2)))
    return pops


def test_same_seed_same_run_different_seed_differs():
    a, b, c = _run(4), _run(4), _run(5)
    assert all((x == y).all() for x, y in zip(a, b, strict=True))
    assert not any((x == y).all() for x, y in zip(a, c, strict=True))


def test_state_dict_round_trips_through_json_and_resumes_exactly():
    ga = PaperGA(GA(initial_population=12, top_k=3), BODY, NS)
    state = ga.tell(ga.init(8), np.arange(12.0))
    saved = state.state_dict()
    text = json.dumps({**saved, "population": saved["population"].tolist()})
    restored = GAState.from_state(json.loads(text))
    f = np.arange(18.0)[::-1]
    a, b = ga.tell(state, f), ga.tell(restored, f)
    assert a.generation == b.generation == 2
    assert (a.population == b.population).all()
    assert a.rng.bit_generator.state == b.rng.bit_generator.state


def test_tell_refuses_scores_of_the_wrong_shape():
    ga = PaperGA(GA(initial_population=8, top_k=2), BODY, NS)
    with pytest.raises(StickleError, match=r"shape \(8,\)"):
        ga.tell(ga.init(0), np.zeros(7))
    with pytest.raises(StickleError, match="NaN"):
        ga.tell(ga.init(0), np.full(8, np.nan))


def test_a_short_evolution_improves_on_generation_zero_for_most_seeds():
    """4 generations, 60 frames, 16 then 32 stickles: measured 8 of 8 seeds
    improve the best score (final generation over generation 0)."""
    world = load_world("rotating").with_frames(60)
    ga = PaperGA(GA(initial_population=16, top_k=4), BODY, NS)
    improved = 0
    for seed in range(8):
        state = ga.init(seed)
        best = []
        for _ in range(4):
            pop = ga.ask(state)
            f = evaluate(pop, BODY, world, engine="numpy").fitness
            best.append(f.max())
            state = ga.tell(state, f)
        improved += best[-1] > best[0]
    assert improved >= 6
