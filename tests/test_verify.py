"""`stickles verify`'s machinery: it finds where two engines part."""

import numpy as np
import pytest

from stickles.body import load_body
from stickles.engines.reference import ReferenceEngine
from stickles.verify import check_case, run_verify
from stickles.world import load_world

pytest.importorskip("pyopencl")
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
    assert rep.step_identical == rep.step_checks > 0


def test_a_fast_math_kernel_is_caught_at_its_first_frame():
    """The fast build is not exact: verify must name the frame and quantity."""
    world = load_world("rotating").with_frames(200)
    rep = check_case(
        load_body("stickle"),
        world,
        3,
        8,
        np.random.default_rng(1),
        ReferenceEngine("float32"),
        OpenCLEngine("float32", fast_math=True),
    )
    assert rep.fraction < 1.0
    d = rep.divergences[0]
    assert 0 <= d.frame <= world.frames and d.difference > 0
    assert d.quantity.rsplit(".", 1)[0] in load_body("stickle").vertex_names or (
        d.quantity.startswith("contact") or d.quantity == "fitness"
    )


def test_run_verify_exit_code_follows_the_bar():
    args = dict(n=4, frames=30, bodies=("stickle",), worlds=("torso-locked",), ns=(2,))
    assert run_verify(**args) == 0
    assert run_verify(**args, bar=1.01) == 1
