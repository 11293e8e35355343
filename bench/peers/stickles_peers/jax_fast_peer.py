"""The JAX peer at full speed (`jax-fast`): XLA's whole ISA, FMAs on.

XLA reads its flags once per process, and the exact JAX peer
(jax_peer.py) caps the ISA at AVX in any process that imports it
first. So the full-speed peer runs the same code (`jax_peer.JaxEngine`) in a
worker process of its own (worker.py), started with XLA_FLAGS capping the
ISA at AVX512 (above what an AVX2 CPU has, so nothing is capped: AVX2 and FMA
on this machine) and XLA's defaults otherwise, as a JAX user runs it. The
fitness agrees with the reference only to rounding (tests/test_fast_peers.py).
"""

from .worker import WorkerEngine

FULL_ISA = "--xla_cpu_max_isa=AVX512"


class JaxFastEngine(WorkerEngine):
    """The JAX peer with XLA's whole ISA, in a worker process."""

    where = "jax_peer:JaxEngine"
    env = {"XLA_FLAGS": FULL_ISA}
    name = "jax-fast"
