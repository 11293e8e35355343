"""Degenerate bodies, decided case by case (docs/physics.md §1): a single
bone and a jointless bone are refused in one line; the fewest bones that
move, a joint whose range is one angle, and the smallest and largest numbers
docs/physics.md allows simulate, bit for bit the same in both engines."""

import numpy as np
import pytest
from helpers import one_error, run_cli

from stickles.benchmark.verify import random_genomes
from stickles.body import load_body
from stickles.engines.base import Job
from stickles.engines.reference import ReferenceEngine
from stickles.errors import StickleError
from stickles.world import load_world

cl = pytest.importorskip("pyopencl")
from stickles.engines import opencl  # noqa: E402

ROOT = """
[[bone]]
name = "trunk"
length = {length}
mass = {mass}
direction = [0, 0, 1]
"""
CHILD = """
[[bone]]
name = "b{i}"
parent = "{parent}"
offset = [{offset}, 0, 0]
length = {length}
mass = {mass}
direction = [{dx}, 0, -1]
  [[bone.dof]]
  name = "d{i}"
  axis = "y"
  lo = {lo}
  neutral = {neutral}
  hi = {hi}
  group = "left_leg"
"""


def body_text(
    children: int,
    length=0.5,
    mass=1.0,
    offset=0.0,
    lo=-45,
    neutral=0,
    hi=45,
    dx=0.3,
    chain=False,
) -> str:
    text = ROOT.format(length=length, mass=mass)
    for i in range(children):
        parent = f"b{i - 1}" if chain and i else "trunk"
        text += CHILD.format(
            i=i,
            parent=parent,
            offset=offset,
            length=length,
            mass=mass,
            lo=lo,
            neutral=neutral,
            hi=hi,
            dx=dx,
        )
    return text


def body_file(tmp_path, text: str, name: str = "b"):
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def both_engines(body, precision: str, n: int = 6, frames: int = 60, seed=0):
    rng = np.random.default_rng(seed)
    world = load_world("rotating").with_frames(frames)
    job = Job(random_genomes(rng, n, body, 2), body, world, record=tuple(range(n)))
    ref = ReferenceEngine(precision).evaluate(job)
    ker = opencl.OpenCLEngine(precision, specialise=False).evaluate(job)
    for q in ("fitness", "vertices", "contacts"):
        np.testing.assert_array_equal(getattr(ker, q), getattr(ref, q), err_msg=q)
    assert np.isfinite(ref.fitness).all() and np.isfinite(ref.vertices).all()
    return job, ref


def test_a_single_bone_is_refused_in_one_line(tmp_path, capsys):
    path = body_file(tmp_path, ROOT.format(length=0.5, mass=1.0))
    with pytest.raises(StickleError, match="1 bone has nothing to move"):
        load_body(path)
    code, _, err = run_cli(
        capsys,
        "evolve",
        "--body",
        path,
        "--engine",
        "numpy",
        "--generations",
        "1",
        "--out",
        tmp_path / "run",
    )
    one_error(code, err, str(path), "nothing to move")
    assert not (tmp_path / "run").exists()


def test_a_bone_without_degrees_of_freedom_is_refused(tmp_path):
    text = (
        body_text(1) + '[[bone]]\nname = "stiff"\nparent = "trunk"\n'
        "length = 0.3\nmass = 1.0\ndirection = [1, 0, 0]\n"
    )
    with pytest.raises(StickleError, match="stiff.*a joint needs at least one dof"):
        load_body(body_file(tmp_path, text))


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_the_fewest_bones_that_move_simulate_alike(tmp_path, precision):
    body = load_body(body_file(tmp_path, body_text(1)))
    assert (body.n_dof, len(body.bones)) == (1, 2)
    both_engines(body, precision)


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_a_joint_whose_range_is_one_angle_never_moves(tmp_path, precision):
    fixed = body_text(1, lo=20, neutral=20, hi=20)
    free = body_text(1, lo=-45, neutral=20, hi=45).replace('name = "b0"', 'name = "c"')
    text = fixed + free.split("[[bone]]", 2)[2].join(["[[bone]]", ""]).replace(
        '"d0"', '"e0"'
    ).replace('group = "left_leg"', 'group = "right_leg"')
    body = load_body(body_file(tmp_path, text))
    assert [(d.lo, d.hi) for d in body.dofs] == [(20, 20), (-45, 45)]
    job, ref = both_engines(body, precision)
    # the fixed joint's genes change nothing: only the free joint moves
    other = job.genomes.copy()
    other[:, 0] = np.random.default_rng(9).uniform(0, 1, other[:, 0].shape)
    again = ReferenceEngine(precision).evaluate(
        Job(other, body, job.world, record=job.record)
    )
    np.testing.assert_array_equal(again.vertices, ref.vertices)
    moved = job.genomes.copy()
    moved[:, 1, :, 0] += 0.5
    changed = ReferenceEngine(precision).evaluate(
        Job(moved, body, job.world, record=job.record)
    )
    assert not np.array_equal(changed.vertices, ref.vertices)


EXTREMES = {
    "smallest": dict(length=1e-3, mass=1e-3, offset=-100.0, lo=-180, hi=180),
    "largest": dict(length=100.0, mass=1e4, offset=100.0, lo=-180, hi=180),
    "tiny-direction": dict(dx=1e-6),
    "mixed-scales": dict(length=1e-3, mass=1e4),
}


@pytest.mark.parametrize("precision", ["float64", "float32"])
@pytest.mark.parametrize("case", EXTREMES)
def test_the_range_limits_simulate_alike(tmp_path, precision, case):
    body = load_body(body_file(tmp_path, body_text(3, **EXTREMES[case])))
    both_engines(body, precision)


def test_the_most_bones_allowed_simulate_alike(tmp_path):
    body = load_body(body_file(tmp_path, body_text(999, length=0.01, chain=True)))
    assert len(body.bones) == 1000
    both_engines(body, "float32", n=2, frames=8)
    text = body_text(1000, length=0.01)
    with pytest.raises(StickleError, match="at most 1000 bones, got 1001"):
        load_body(body_file(tmp_path, text, "over"))
