"""A search over body files with few bones and few degrees of freedom, their
numbers drawn at and beyond the limits of stickles/ranges.py: each file is
either refused in one StickleError line naming it, or simulates with finite
scores and positions, bit for bit the same in the numpy reference and the
OpenCL kernel (docs/physics.md §1, "Degenerate bodies")."""

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from test_fuzz_cli import toml_value

from stickles.benchmark.verify import random_genomes
from stickles.body import load_body
from stickles.engines.base import Job
from stickles.engines.reference import ReferenceEngine
from stickles.errors import StickleError
from stickles.world import load_world

cl = pytest.importorskip("pyopencl")
from stickles.engines import opencl  # noqa: E402

EXAMPLES = int(os.environ.get("STICKLES_FUZZ_EXAMPLES", "60"))
# (allowed values, values just outside): one number in thirty is drawn outside
LENGTHS = ([1e-3, 0.01, 0.5, 3.0, 100.0], [9e-4, 100.5, 0.0])
MASSES = ([1e-3, 0.2, 10.0, 1e4], [0.0, 2e4, -1.0])
OFFSETS = ([0.0, -100.0, 100.0, 0.05], [100.1, -100.1])
COMPONENTS = ([1.0, -1.0, 0.0, 1e-6, 1e3], [1e3 + 1, -2e3])
ANGLES = ([-180, -90, -1, 0, 0.5, 45, 180], [181, -180.5])


def number(draw, values: tuple[list, list]):
    good, bad = values
    return draw(st.sampled_from(bad if draw(st.integers(0, 29)) == 29 else good))


@st.composite
def dof(draw, i: int, j: int) -> dict:
    lo, neutral, hi = sorted(number(draw, ANGLES) for _ in range(3))
    if draw(st.integers(0, 9)) == 9:  # in the wrong order
        lo, hi = hi, lo
    return {
        "name": f"d{i}_{j}",
        "axis": draw(st.sampled_from("xyz")),
        "lo": lo,
        "neutral": neutral,
        "hi": hi,
        "group": draw(st.sampled_from(["head", "left_leg", "right_arm"])),
    }


@st.composite
def body_text(draw) -> str:
    bones = draw(st.sampled_from([2, 3, 4, 1]))
    lines = []
    for i in range(bones):
        lines += ["[[bone]]", f'name = "b{i}"']
        if i:
            lines.append(f'parent = "b{draw(st.integers(0, i - 1))}"')
            if draw(st.booleans()):
                offset = [number(draw, OFFSETS), 0.0, number(draw, OFFSETS)]
                lines.append(f"offset = {toml_value(offset)}")
        direction = [number(draw, COMPONENTS) for _ in range(3)]
        lines += [
            f"length = {toml_value(number(draw, LENGTHS))}",
            f"mass = {toml_value(number(draw, MASSES))}",
            f"direction = {toml_value(direction)}",
        ]
        jointless = draw(st.integers(0, 9)) == 9  # refused
        for j in range(0 if jointless or not i else draw(st.integers(1, 2))):
            lines.append("  [[bone.dof]]")
            lines += [f"  {k} = {toml_value(v)}" for k, v in draw(dof(i, j)).items()]
    return "\n".join(lines) + "\n"


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(text=body_text(), precision=st.sampled_from(["float64", "float32"]))
def test_a_few_bone_body_is_refused_in_one_line_or_simulates_alike(
    tmp_path, text, precision
):
    path = tmp_path / "few.toml"
    path.write_text(text)
    try:
        body = load_body(path)
    except StickleError as e:
        assert str(path) in str(e) and "\n" not in str(e)
        event("refused")
        return
    event("simulated")
    assert 1 <= body.n_dof <= 6 and len(body.bones) <= 4
    rng = np.random.default_rng(0)
    world = load_world("rotating").with_frames(20)
    job = Job(random_genomes(rng, 3, body, 2), body, world, record=(0, 1, 2))
    ref = ReferenceEngine(precision).evaluate(job)
    ker = opencl.OpenCLEngine(precision, specialise=False).evaluate(job)
    assert np.isfinite(ref.fitness).all() and np.isfinite(ref.vertices).all()
    np.testing.assert_array_equal(ker.fitness, ref.fitness)
    np.testing.assert_array_equal(ker.vertices, ref.vertices)
