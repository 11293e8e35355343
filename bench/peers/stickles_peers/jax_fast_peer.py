"""The JAX peer at full speed (`jax-fast`): XLA's whole ISA, FMAs on.

XLA reads its flags once per process, and the exact JAX peer
(jax_peer.py) caps the ISA at AVX in any process that imports it
first. So the full-speed peer runs the same code (`jax_peer.JaxEngine`) in a
worker process of its own, started with XLA_FLAGS capping the ISA at AVX512
(above what an AVX2 CPU has, so nothing is capped: AVX2 and FMA on this
machine) and XLA's defaults otherwise, as a JAX user runs it. The worker gets
each job through a pipe and sends back the fitness (batch,) and the CPU
seconds it spent, which the bench adds to its own (`last_worker_cpu_seconds`).
The fitness agrees with the reference only to rounding
(tests/test_fast_peers.py).
"""

import multiprocessing
import os
import time

import numpy as np

from stickles.engines.base import Evaluation, Job
from stickles.errors import StickleError

FULL_ISA = "--xla_cpu_max_isa=AVX512"


def _serve(conn, precision: str) -> None:
    """The worker: evaluate each job received until the pipe closes."""
    os.environ["XLA_FLAGS"] = FULL_ISA
    from .jax_peer import JaxEngine  # after XLA_FLAGS: XLA reads them at import

    engine = JaxEngine(precision)
    while True:
        try:
            job = conn.recv()
        except EOFError:
            return
        c0 = time.process_time()
        fitness = engine.evaluate(job).fitness
        conn.send((fitness, time.process_time() - c0))


class JaxFastEngine:
    """The JAX peer with XLA's whole ISA behind `evaluate(job)` (fitness
    only), in a worker process started at the first evaluation."""

    name = "jax-fast"
    default_precision = "float64"

    def __init__(self, precision: str | None = None):
        self.precision = precision or self.default_precision
        self._conn = None
        self.last_worker_cpu_seconds = 0.0

    def _worker(self):
        if self._conn is None:
            ctx = multiprocessing.get_context("spawn")
            self._conn, child = ctx.Pipe()
            worker = ctx.Process(target=_serve, args=(child, self.precision))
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
            raise StickleError("the jax-fast worker process exited") from None
        return Evaluation(np.asarray(fitness, dtype=np.float64))
