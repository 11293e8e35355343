"""Whole-array host work in row blocks: pieces that fit a core's cache, spread
over the machine's cores (numpy's loops and a Generator's fills release the
GIL), so that the host's share of a launch shrinks on every core the kernel
also uses. Each row is one run's and is computed alone, so the result is the
same whatever the blocks and their order."""

import functools
import itertools
import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

BLOCK_BYTES = 1 << 18  # float64 data a block works on, in a core's L2


@functools.cache
def cores() -> int:
    """The cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1


@functools.cache
def _pool() -> ThreadPoolExecutor:
    """One pool for the process: a thread for every core but the caller's."""
    return ThreadPoolExecutor(max(1, cores() - 1), thread_name_prefix="stickles-rows")


def blocks(lo: int, hi: int, row_bytes: int) -> list[tuple[int, int]]:
    """(a, b) row ranges covering lo..hi, each about BLOCK_BYTES (at least
    one row)."""
    step = max(1, BLOCK_BYTES // max(1, row_bytes))
    return [(a, min(a + step, hi)) for a in range(lo, hi, step)]


def over_rows(fn: Callable[[int, int], None], n_rows: int, row_bytes: int) -> None:
    """fn(a, b) for row blocks covering 0..n_rows: the rows split evenly over
    the cores (all in this thread on one core, or when they fit one block),
    each core's share in blocks of about BLOCK_BYTES, one after another."""

    def share(lo: int, hi: int) -> None:
        for a, b in blocks(lo, hi, row_bytes):
            fn(a, b)

    workers = min(cores(), n_rows)
    if workers <= 1 or n_rows * row_bytes <= BLOCK_BYTES:
        share(0, n_rows)
        return
    edges = [n_rows * w // workers for w in range(workers + 1)]
    *others, mine = itertools.pairwise(edges)
    pool = _pool()  # this thread takes the last share
    futures = [pool.submit(share, a, b) for a, b in others]
    share(*mine)
    for future in futures:
        future.result()
