"""The float32 gene coefficients' fast route (stickles.engines.inputs.gene_terms32)
gives the recipe's bits (`gene_coefficients`, libm's float64 cosine and sine
rounded once), on random genomes, on the phases where the table and the
quadrants meet, and on amplitudes whose product's rounding or sign the
approximation cannot decide."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import stickles.engines.inputs as tables
from stickles.engines.inputs import gene_coefficients, gene_terms32


def assert_recipe_bits(genomes: np.ndarray) -> None:
    want = gene_coefficients(genomes, "float32")
    got = gene_terms32(genomes)
    for w, g in zip(want, got, strict=True):
        assert g.dtype == np.float32 and g.shape == w.shape
        assert g.tobytes() == w.tobytes()


@pytest.mark.parametrize("seed", range(4))
def test_random_genomes_give_the_recipes_bits(seed):
    rng = np.random.default_rng(seed)
    g = np.empty((3, 64, 18, 15, 2))
    g[..., 0] = rng.uniform(-1.0, 1.0, g.shape[:-1]) * 10.0 ** rng.integers(
        -12, 3, g.shape[:-1]
    )
    g[..., 1] = rng.random(g.shape[:-1])
    assert_recipe_bits(g)


def test_table_steps_quadrants_and_the_ends_of_a_turn():
    steps = np.arange(tables._TURN_STEPS + 1) / tables._TURN_STEPS
    near = np.concatenate(
        [
            steps,
            np.nextafter(steps, -1.0),
            np.nextafter(steps, 2.0),
            steps + 0.5 / tables._TURN_STEPS,
        ]
    )
    phases = near[(near >= 0.0) & (near <= 1.0)]
    amps = np.array([0.15, -0.15, 1.0, -1.0, 3e-7, 1e30])
    g = np.stack(np.broadcast_arrays(amps[:, None], phases[None, :]), axis=-1)
    assert_recipe_bits(g[:, None])


@pytest.mark.parametrize("a", [0.0, -0.0, 5e-324, -5e-324, 1e-300, 1e-45, 1e38])
def test_zero_tiny_and_huge_amplitudes_keep_the_recipes_sign_and_bits(a):
    phases = np.array([0.0, 0.25, 0.5, 0.75, 1.0, 0.1, 0.9, 0.3])
    g = np.stack([np.full_like(phases, a), phases], axis=-1)
    assert_recipe_bits(g[None])


def test_phases_outside_a_turn_take_libms_route():
    g = np.array([[[0.3, -0.25], [0.2, 1.75], [0.1, 0.5]]])
    assert_recipe_bits(g)
    assert_recipe_bits(np.zeros((0, 18, 3, 2)))


def test_undecided_products_fall_back_to_libm(monkeypatch):
    """With a bound so wide that every rounding is undecided the route is
    libm's throughout, and still the recipe's bits."""
    monkeypatch.setattr(tables, "_TOLERANCE", 1.0)
    g = np.random.default_rng(9).random((2, 32, 18, 3, 2))
    assert_recipe_bits(g)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(-1e6, 1e6, allow_nan=False, allow_subnormal=True),
            st.floats(0.0, 1.0, allow_nan=False),
        ),
        min_size=1,
        max_size=40,
    )
)
def test_any_finite_amplitude_and_phase_gives_the_recipes_bits(genes):
    assert_recipe_bits(np.array(genes, dtype=np.float64)[None, None])
