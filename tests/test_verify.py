"""`stickles verify`'s machinery: it finds where two engines part."""

import dataclasses
import io

import numpy as np
import pytest
from helpers import run_cli
from rich.console import Console

from stickles.benchmark.verify import check_case, run_verify
from stickles.body import load_body
from stickles.engines.base import Job
from stickles.engines.reference import ReferenceEngine
from stickles.limbs import GROUPS
from stickles.world import load_world

pytest.importorskip("pyopencl")
from stickles.engines import opencl  # noqa: E402
from stickles.engines.opencl import OpenCLEngine  # noqa: E402


def test_identical_engines_report_full_agreement():
    rep = check_case(
        load_body("stickle"),
        load_world("rotating").with_frames(90),
        3,
        6,
        np.random.default_rng(0),
        ReferenceEngine("float32"),
        OpenCLEngine("float32"),
    )
    assert rep.fraction == 1.0 and rep.divergences == []
    assert rep.shares_identical == rep.n == 6
    assert rep.step_identical == rep.step_checks > 0


class OneFrameOff:
    """The kernel, except that stickle 2 counts one knee frame too many."""

    def __init__(self, kernel):
        self.kernel = kernel

    def evaluate(self, job):
        ev = self.kernel.evaluate(job)
        shares = ev.shares.copy()
        shares[2, GROUPS.index("knees")] += 1 / job.world.frames
        return dataclasses.replace(ev, shares=shares)

    def advance(self, job, state, frames):
        return self.kernel.advance(job, state, frames)


def test_a_share_that_differs_is_caught_where_the_trajectory_agrees():
    world = load_world("rotating").with_frames(60)
    rep = check_case(
        load_body("stickle"),
        world,
        2,
        5,
        np.random.default_rng(0),
        ReferenceEngine("float64"),
        OneFrameOff(OpenCLEngine("float64")),
    )
    assert rep.identical == rep.shares_identical == 4
    [d] = rep.divergences
    assert (d.index, d.frame, d.quantity) == (2, 60, "share of knees")
    assert d.difference == pytest.approx(1 / 60, rel=1e-12)


def fast_math_case(seed: int = 1, n: int = 8):
    """Random genomes drawn as verify draws them (amplitudes in [-1, 1],
    phases in [0, 1)), the world, and both engines' recorded evaluations."""
    body, world = load_body("stickle"), load_world("rotating").with_frames(200)
    rng = np.random.default_rng(seed)
    shape = (n, body.n_dof, 3)
    genomes = np.stack(
        [rng.uniform(-1.0, 1.0, shape), rng.uniform(0.0, 1.0, shape)], axis=-1
    )
    job = Job(genomes, body, world, record=tuple(range(n)))
    ref = ReferenceEngine("float32").evaluate(job)
    fast = OpenCLEngine("float32", fast_math=True).evaluate(job)
    return body, world, ref, fast


def test_a_fast_math_kernel_is_caught_at_its_first_frame():
    """The fast build is not exact: verify names, for each stickle that parts,
    the first frame where a vertex or contact differs (found here frame by
    frame), the vertex and coordinate that differ most there, and by how much."""
    body, world, ref, fast = fast_math_case()
    rep = check_case(
        body,
        world,
        3,
        8,
        np.random.default_rng(1),
        ReferenceEngine("float32"),
        OpenCLEngine("float32", fast_math=True),
    )
    parted = [
        i
        for i in range(8)
        if (ref.vertices[i] != fast.vertices[i]).any()
        or (ref.contacts[i] != fast.contacts[i]).any()
        or ref.fitness[i] != fast.fitness[i]
    ]
    assert parted and [d.index for d in rep.divergences] == parted
    assert rep.identical == 8 - len(parted)
    for d in rep.divergences:
        i = d.index
        frame = next(
            f
            for f in range(world.frames + 1)
            if (ref.vertices[i, f] != fast.vertices[i, f]).any()
            or (ref.contacts[i, f] != fast.contacts[i, f]).any()
        )
        assert d.frame == frame
        diff = np.abs(
            ref.vertices[i, frame].astype(np.float64) - fast.vertices[i, frame]
        )
        v, c = np.unravel_index(int(np.argmax(diff)), diff.shape)
        assert d.quantity == f"{body.vertex_names[v]}.{'xyz'[c]}"
        assert d.difference == pytest.approx(diff.max(), rel=1e-6)
        assert d.difference > 0


def test_run_verify_exit_code_follows_the_bar(monkeypatch):
    args = dict(n=4, frames=30, bodies=("stickle",), worlds=("torso-locked",), ns=(2,))
    text = io.StringIO()
    assert run_verify(**args, console=Console(file=text, width=200)) == 0
    assert "contact shares: 4/4 stickles bit-identical" in text.getvalue()
    # a kernel that really parts from the reference: exit 1 at the default bar
    # (every stickle bit-identical), exit 0 at a bar it meets
    monkeypatch.setattr(
        opencl,
        "OpenCLEngine",
        lambda precision, device=None, vw=None: OpenCLEngine(precision, fast_math=True),
    )
    _, _, ref, fast = fast_math_case()
    same = int(
        (
            (ref.vertices == fast.vertices).all(axis=(1, 2, 3))
            & (ref.contacts == fast.contacts).all(axis=(1, 2))
            & (ref.fitness == fast.fitness)
        ).sum()
    )
    args = dict(
        n=8,
        frames=200,
        bodies=("stickle",),
        worlds=("rotating",),
        ns=(3,),
        seed=1,
        precision="float32",
    )
    text = io.StringIO()
    assert run_verify(**args, console=Console(file=text, width=200)) == 1
    assert f"FAIL: {same}/8 stickles bit-identical" in text.getvalue()
    assert "parts at frame" in text.getvalue()
    assert run_verify(**args, bar=same / 8, console=Console(file=io.StringIO())) == 0


@pytest.mark.parametrize("vw", [1, 16])
def test_run_verify_builds_the_vector_width_it_is_given(vw):
    text = io.StringIO()
    args = dict(n=3, frames=20, bodies=("asym-leg",), worlds=("rotating",), ns=(3,))
    assert run_verify(**args, vw=vw, console=Console(file=text, width=200)) == 0
    assert f"(VW={vw})" in text.getvalue()
    assert "PASS: 3/3 stickles bit-identical" in text.getvalue()


def test_verify_refuses_a_vector_width_the_kernel_does_not_build(capsys):
    code, _, err = run_cli(capsys, "verify", "--n", "2", "--frames", "5", "--vw", "3")
    assert code == 2
    assert "vector width must be 1, 2, 4, 8 or 16, got 3" in err
