"""What every engine takes and returns, and what it must provide (`Engine`)."""

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ..body import Body
from ..world import World


@dataclass(frozen=True)
class Job:
    """One homogeneous batch: stickles sharing a body, a world and NS.

    genomes: (batch, n_dof, ns, 2) float64, amplitude and phase per sine.
    record: indices into the batch whose per-frame vertices are kept.
    descriptors: whether the evaluation returns the contact shares
    (`Evaluation.shares`).
    """

    genomes: np.ndarray
    body: Body
    world: World
    record: tuple[int, ...] = ()
    descriptors: bool = False

    @property
    def batch(self) -> int:
        return self.genomes.shape[0]

    @property
    def ns(self) -> int:
        return self.genomes.shape[2]


@dataclass
class State:
    """The full state of a batch after `frame` frames (docs/physics.md §3).

    p: (batch, 3) pelvis; R: (batch, 3, 3) torso orientation; w: (batch,
    n_vertices, 3) world vertices; contact: (batch, n_vertices) bool; com0:
    (batch,) the centre of mass's x at t = 0; theta: (batch, n_dof) joint angles
    (radians) and omega: (batch, n_dof) their velocities (radians per frame, 0
    under a first-order actuator), physics.md §2. Arrays are in the working
    precision.
    """

    frame: int
    p: np.ndarray
    R: np.ndarray
    w: np.ndarray
    contact: np.ndarray
    com0: np.ndarray
    theta: np.ndarray
    omega: np.ndarray


@dataclass(frozen=True)
class Evaluation:
    """Fitness of a job and, for the recorded stickles, their trajectories.

    fitness: (batch,) float64 holding working-precision values.
    vertices: (n_record, frames + 1, n_vertices, 3) world positions.
    contacts: (n_record, frames + 1, n_vertices) bool.
    shares: (batch, len(stickles.limbs.GROUPS)) float64, when the job asked for
    descriptors: [b, g] is the number of frames 1..N in which a vertex of
    group g touches the ground, divided by N (None otherwise).
    """

    fitness: np.ndarray
    vertices: np.ndarray | None = None
    contacts: np.ndarray | None = None
    shares: np.ndarray | None = None


@runtime_checkable
class Engine(Protocol):
    """What every engine provides: its working precision ("float32" or
    "float64"; the one it takes when given none is its ENGINES entry's) and
    `evaluate`, a job's fitness (and recorded trajectories)."""

    precision: str

    def evaluate(self, job: Job) -> Evaluation: ...


@runtime_checkable
class ManyEngine(Engine, Protocol):
    """An engine that evaluates several jobs in one call (one launch)."""

    def evaluate_many(self, jobs: list[Job]) -> list[Evaluation]: ...


@runtime_checkable
class PackedEngine(ManyEngine, Protocol):
    """An engine that takes a prebuilt launch layout (stickles.engines.layout's
    Packed for `vw` lanes a work-item), reused while only the genes change."""

    vw: int

    def evaluate_packed(self, packed, jobs: list[Job]) -> list[Evaluation]: ...


@runtime_checkable
class TimedEngine(Engine, Protocol):
    """An engine that times its last call: seconds in the kernel and spent
    building it (0 when the build was cached)."""

    last_kernel_seconds: float
    last_build_seconds: float
