"""A peer's engine in a worker process of its own (`WorkerEngine`), for the
libraries that set process-wide state when loaded: XLA reads its flags once
per process (jax_fast_peer.py), and Taichi's `ti.init` turns on
flush-to-zero, which would change numpy's arithmetic on subnormal numbers in
the bench's own process (taichi_fast_peer.py).

The worker is started at the first evaluation with `env` in its environment,
builds the engine named by `where` ("module:class" of this package) and gets
each job through a pipe; it sends back the fitness (batch,) and the CPU
seconds it spent, which the bench adds to its own
(`last_worker_cpu_seconds`).
"""

import importlib
import multiprocessing
import os
import time

import numpy as np

from stickles.engines.base import Evaluation, Job
from stickles.errors import StickleError


def _serve(conn, where: str, precision: str, env: dict[str, str]) -> None:
    """The worker: evaluate each job received until the pipe closes."""
    os.environ.update(env)  # before the import: a library may read it there
    module, _, name = where.partition(":")
    engine = getattr(importlib.import_module("." + module, __package__), name)(
        precision
    )
    while True:
        try:
            job = conn.recv()
        except EOFError:
            return
        c0 = time.process_time()
        fitness = engine.evaluate(job).fitness
        conn.send((fitness, time.process_time() - c0))


class WorkerEngine:
    """`where`'s engine behind `evaluate(job)` (fitness only), in a worker
    process with `env` set; subclasses name `where`, `env`, `name` and
    `default_precision`."""

    where: str
    env: dict[str, str] = {}
    name: str
    default_precision = "float64"

    def __init__(self, precision: str | None = None):
        self.precision = precision or self.default_precision
        self._conn = None
        self.last_worker_cpu_seconds = 0.0

    def _worker(self):
        if self._conn is None:
            ctx = multiprocessing.get_context("spawn")
            self._conn, child = ctx.Pipe()
            args = (child, self.where, self.precision, dict(self.env))
            worker = ctx.Process(target=_serve, args=args)
            worker.daemon = True
            worker.start()
            child.close()
        return self._conn

    def evaluate(self, job: Job) -> Evaluation:
        conn = self._worker()
        try:
            conn.send(job)
            fitness, self.last_worker_cpu_seconds = conn.recv()
        except (EOFError, BrokenPipeError):
            raise StickleError(f"the {self.name} worker process exited") from None
        return Evaluation(np.asarray(fitness, dtype=np.float64))
