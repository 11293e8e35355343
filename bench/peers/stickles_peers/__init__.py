"""The CPU peers `stickles bench` races its engines against: the same physics
(docs/physics.md) as numba, JAX and Taichi users write it.

Each peer is declared in the `stickles.peers` entry-point group
(pyproject.toml) under its bench name, naming one `Peer` below: the library
it runs on and its builds. stickles finds them there with importlib.metadata;
nothing heavy is imported until a build is asked for (`Peer.engine`), so the
bench can say which peers this Python lacks, and why, without loading any.

Modules (every engine class has `evaluate(job) -> Evaluation`, fitness only):
numba_peer (scalar `prange` over stickles, bit-identical), numba_vec_peer
(blocks of stickles as lanes, bit-identical), numba_fast_peer (both rebuilt
with fast math), jax_peer (`vmap` and `lax.scan`, bit-identical with the ISA
capped), jax_fast_peer (XLA's whole ISA, in a worker process), taichi_peer
(`ti.kernel` over the batch, Taichi's fast math; full speed only) and
taichi_fast_peer (it, in a worker process); worker (a peer's engine in a
process of its own, for libraries that set process-wide state).
"""

import importlib
from dataclasses import dataclass


@dataclass(frozen=True)
class Peer:
    """One peer: `needs`, the library it imports; `exact` and `fast`, its
    bit-identical and full-speed builds as "module:class" of this package
    (None where it has no such build)."""

    needs: str
    exact: str | None
    fast: str | None

    def engine(self, precision: str, fast: bool = False):
        """The build's engine in `precision` ("float64" or "float32")."""
        where = self.fast if fast else self.exact
        if where is None:
            raise ValueError(f"no {'fast' if fast else 'exact'} build")
        module, _, name = where.partition(":")
        return getattr(importlib.import_module("." + module, __name__), name)(precision)


NUMBA = Peer("numba", "numba_peer:NumbaEngine", "numba_fast_peer:FastNumbaEngine")
NUMBA_VEC = Peer(
    "numba", "numba_vec_peer:NumbaVecEngine", "numba_fast_peer:FastNumbaVecEngine"
)
JAX = Peer("jax", "jax_peer:JaxEngine", "jax_fast_peer:JaxFastEngine")
TAICHI = Peer("taichi", None, "taichi_fast_peer:TaichiFastEngine")
