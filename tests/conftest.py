"""Shared fixtures: every engine-generic test runs once per engine in ENGINES.

An engine has `precision` ("float64" or "float32"), `evaluate(Job) ->
Evaluation`, `initial_state(Job) -> State` and `advance(Job, State, frames) ->
State` (stickles.engines.base). To test another engine, append a
`(test id, factory)` pair to ENGINES; a factory may call `pytest.skip` when its
engine cannot run here (no OpenCL device, say).
"""

import tempfile
from collections.abc import Callable
from typing import Any

import pytest
from cdp import Browser, find_chromium
from helpers import PROBLEM_FRAMES, cannot_run_here

from stickles import Problem
from stickles.engines.reference import ReferenceEngine
from stickles.errors import StickleError


def _opencl(precision: str) -> Callable[[], Any]:
    def make():
        try:
            from stickles.engines.opencl import OpenCLEngine

            return OpenCLEngine(precision)
        except StickleError as e:  # no platform or no float64 on this device
            pytest.skip(f"OpenCL engine unavailable: {e}")

    return make


ENGINES: list[tuple[str, Callable[[], Any]]] = [
    ("numpy-float64", lambda: ReferenceEngine("float64")),
    ("numpy-float32", lambda: ReferenceEngine("float32")),
    ("opencl-float64", _opencl("float64")),
    ("opencl-float32", _opencl("float32")),
]


@pytest.fixture(
    scope="session", params=[f for _, f in ENGINES], ids=[name for name, _ in ENGINES]
)
def engine(request):
    """One engine instance per entry of ENGINES, shared by the whole session
    (session scope also keeps it usable inside hypothesis tests)."""
    return request.param()


SHORT_WORLD = """fps = 60
duration = 0.25
cushion = 0.02
period = 1.0
gravity = 9.81
rotation = true
"""


@pytest.fixture
def small(tmp_path):
    """An experiment file: 12 then 18 stickles, 15 frames, 3 generations."""
    world = tmp_path / "short.toml"
    world.write_text(SHORT_WORLD)
    exp = tmp_path / "small.toml"
    exp.write_text(
        f"world = '{world}'\nengine = 'numpy'\ngenerations = 3\n"
        "seed = 2\n[ga]\ninitial_population = 12\ntop_k = 3\n"
    )
    return exp


@pytest.fixture(scope="module")
def browser():
    """Headless Chromium over the DevTools pipe (tests/cdp.py); the test
    skips without it (fails under CI)."""
    exe = find_chromium()
    if exe is None:
        cannot_run_here("chromium not installed: apt-get install chromium")
    with tempfile.TemporaryDirectory() as profile:
        b = Browser(exe, profile)
        yield b
        b.close()


@pytest.fixture(scope="module")
def problem():
    """A small numpy-engine Problem (NS 2, PROBLEM_FRAMES frames) for the
    outside-optimiser tests."""
    return Problem("stickle", "rotating", ns=2, frames=PROBLEM_FRAMES, engine="numpy")
