"""Whole-array host work in row blocks: pieces that fit a core's cache, spread
over the machine's cores (numpy's loops and a Generator's fills release the
GIL), so that the host's share of a launch shrinks on every core the kernel
also uses. Each row is one run's and is computed alone, so the result is the
same whatever the blocks and their order."""

import functools
import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

BLOCK_BYTES = 1 << 18  # float64 data a block works on, in a core's L2


def cores() -> int:
    """The cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1


@functools.cache
def _pool(workers: int) -> ThreadPoolExecutor:
    return ThreadPoolExecutor(workers, thread_name_prefix="stickles-rows")


def blocks(n_rows: int, row_bytes: int) -> list[tuple[int, int]]:
    """(lo, hi) row ranges covering 0..n_rows, each about BLOCK_BYTES (at
    least one row)."""
    step = max(1, BLOCK_BYTES // max(1, row_bytes))
    return [(lo, min(lo + step, n_rows)) for lo in range(0, n_rows, step)]


def over_rows(fn: Callable[[int, int], None], n_rows: int, row_bytes: int) -> None:
    """fn(lo, hi) for every block of `blocks(n_rows, row_bytes)`: in turn
    when there is one block or one core, else on a pool of every core."""
    parts = blocks(n_rows, row_bytes)
    workers = min(cores(), len(parts))
    if workers <= 1:
        for lo, hi in parts:
            fn(lo, hi)
        return
    for future in [_pool(workers).submit(fn, lo, hi) for lo, hi in parts]:
        future.result()
