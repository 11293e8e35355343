"""The Taichi peer as the bench runs it (`taichi-fast`): taichi_peer.py's
engine in a worker process of its own (worker.py), because `ti.init` turns
on flush-to-zero for the process that loads Taichi, and the bench's own
process must keep numpy's arithmetic on subnormal numbers (its reference
engine and GA run there). Taichi's defaults otherwise, fast math included."""

from .worker import WorkerEngine


class TaichiFastEngine(WorkerEngine):
    """The Taichi peer, in a worker process."""

    where = "taichi_peer:TaichiEngine"
    name = "taichi-fast"
