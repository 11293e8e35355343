"""A sweep's pace on this device, measured in about a second (`calibrate`):
what `sweep run --dry-run` estimates from when its results file holds no
finished run.

One kernel build of the first run's program (as the sweep pays it: nothing
much where the compiled kernel is cached), then its generation 0 genomes,
tiled to one launch, over more and more frames until a launch takes
half a second.
"""

import time
from dataclasses import dataclass

import numpy as np

from ..engines import default_precision, get_engine
from ..engines.base import Job
from ..strategies.registry import make_strategy
from .spec import RunPlan

LONG_ENOUGH = 0.5  # seconds of the timed launch
FIRST_FRAMES = 30


@dataclass(frozen=True)
class Pace:
    """What a calibration measured: stickle-frames a second of one launch of
    `batch` stickles, the seconds of one kernel build, on `device`."""

    rate: float
    build_seconds: float
    batch: int
    device: str


def calibrate(plan: RunPlan, batch: int, device: str | None = None) -> Pace:
    """The pace of `plan`'s engine (on `device`) at launches of `batch`."""
    setup = plan.setup
    exp = setup.experiment
    engine = get_engine(
        exp.engine, exp.precision or default_precision(exp.engine), device=device
    )
    strategy = make_strategy(setup)
    first = strategy.ask(strategy.init(plan.seed))  # (n, n_dof, ns, 2)
    genomes = np.resize(first, (batch, *first.shape[1:]))
    t0 = time.perf_counter()
    engine.evaluate(Job(genomes[:1], setup.body, setup.world.with_frames(1)))
    build = time.perf_counter() - t0
    frames = min(FIRST_FRAMES, setup.world.frames)
    while True:
        job = Job(genomes, setup.body, setup.world.with_frames(frames))
        t0 = time.perf_counter()
        engine.evaluate(job)
        seconds = time.perf_counter() - t0
        if seconds >= LONG_ENOUGH or frames == setup.world.frames:
            break
        frames = min(setup.world.frames, frames * 4)
    name = getattr(engine, "device_name", exp.engine)
    return Pace(batch * frames / seconds, build, batch, name)
