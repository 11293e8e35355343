"""Full-speed builds of the numba peers, from the exact peers' own code.

A numba user after speed writes `@njit(fastmath=True, parallel=True)`. Rather
than a second copy of the physics, `fast_namespace(module)` recompiles every
jitted function of an exact peer module (numba_peer, numba_vec_peer) with
FLAGS added to its own options, in a copy of the module's globals, so that
the recompiled functions call each other (a function imported from another
peer module comes from that module's fast namespace). The exact functions
stay as they are; both builds can run in one process. Fast math lets LLVM
contract multiplies and adds into FMAs, reassociate sums and assume no NaN or
infinity, so the fitness agrees with the reference only to rounding
(tests/test_fast_peers.py states how closely).
"""

import functools
import sys
import types

import numpy as np
from numba import njit
from numba.core.registry import CPUDispatcher

from stickles.engines.base import Evaluation, Job

from . import numba_peer, numba_vec_peer
from .numba_peer import NumbaEngine, kernel_inputs

FLAGS = {"fastmath": True}


@functools.cache
def fast_namespace(module: types.ModuleType) -> dict:
    """The globals of `module` with every numba function in them rebuilt
    with FLAGS (compiled lazily, at the first call, as numba does)."""
    space = dict(vars(module))
    for name, f in vars(module).items():
        if not isinstance(f, CPUDispatcher):
            continue
        home = f.py_func.__module__
        if home != module.__name__:
            space[name] = fast_namespace(sys.modules[home])[f.py_func.__name__]
            continue
        py = f.py_func
        code = types.FunctionType(
            py.__code__, space, py.__name__, py.__defaults__, py.__closure__
        )
        options = {k: v for k, v in f.targetoptions.items() if k != "nopython"}
        space[name] = njit(**{**options, **FLAGS})(code)
    return space


class FastNumbaEngine(NumbaEngine):
    """The scalar numba peer built with FLAGS (`numba-fast`)."""

    name = "numba-fast"
    peer_module = numba_peer

    def evaluate(self, job: Job) -> Evaluation:
        rollouts = fast_namespace(self.peer_module)["rollouts"]
        out = rollouts(*kernel_inputs(job, self.precision))
        return Evaluation(out.astype(np.float64))


class FastNumbaVecEngine(FastNumbaEngine):
    """The batch-vectorised numba peer built with FLAGS (`numba-vec-fast`)."""

    name = "numba-vec-fast"
    peer_module = numba_vec_peer
