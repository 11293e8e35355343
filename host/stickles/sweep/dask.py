"""Shards on a Dask cluster (the `distributed` package, the `sweep` extra).

The client submits every shard's first slice as a task (the shard's runs for
about `ShardSpec.seconds`); each worker evaluates its slices on its own OpenCL
device, one at a time, and each slice comes back to the client with every
run's generations and checkpoint, to be written there (workers write
nothing) before the client submits the shard's next slice from those
checkpoints. A task's generations are a pure function of its spec: a worker
lost mid-slice costs that slice's time, and the scheduler runs it again on
another worker (`RETRIES` more covers a task that raises); a client lost
costs the slices in flight, as the next `sweep run` continues every run from
its last written checkpoint.

Workers: `stickles worker --scheduler tcp://HOST:8786 [--device D]`, or
`dask worker tcp://HOST:8786 --nthreads 1 --preload stickles.sweep.preload`;
either builds the kernel before taking a task.

The address is checked (stickles.sweep.address) before a client or a worker
is made; one that cannot be reached within CONNECT_TIMEOUT is one
StickleError, the client it half made closed at once. distributed's own log
follows the command line's verbosity (silent by default, shown under -v).
"""

import asyncio
import dataclasses
import os
import queue
import time
from collections.abc import Callable, Iterator

import numpy as np

from ..config import load_experiment
from ..engines import Job, get_engine
from ..errors import StickleError
from ..verbosity import route_library_log
from .address import CONNECT_TIMEOUT, check_address
from .lockstep import ShardResult, ShardSpec, run_shard

RETRIES = 2  # reruns of a shard whose task raised (a lost worker is not one)
STARTED = "stickles-slice-started"  # the workers' event topic: a shard's id
POLL = 0.05  # s between the client's looks at its events and results


def _distributed():
    try:
        import distributed
    except ImportError:
        raise StickleError(
            "a sweep on a cluster needs Dask's 'distributed' "
            "package: pip install 'stickles[sweep]'"
        ) from None
    route_library_log("distributed")  # after its import, which sets its own
    return distributed


def _client(address: str):
    """A client of the scheduler at `address`; one that fails to start is
    closed at once (not left to time out at exit) and raises."""
    distributed = _distributed()

    class Client(distributed.Client):  # type: ignore[name-defined]
        def start(self, **kwargs) -> None:
            try:
                super().start(**kwargs)
            except BaseException:
                self.close(timeout=CONNECT_TIMEOUT)
                raise

    try:
        return Client(address, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as e:
        raise StickleError(
            f"cannot reach the Dask scheduler at {address}: {e}"
        ) from None


def shard_task(spec: ShardSpec) -> ShardResult:
    """A slice of a shard on a Dask worker: `run_shard`, marked with the
    worker's address; the client hears (`STARTED`) when it starts."""
    from distributed import get_worker

    worker = get_worker()
    worker.log_event(STARTED, spec.shard_id)
    result = run_shard(spec)
    return dataclasses.replace(result, worker=worker.address)


class DaskCluster:
    """A client of the scheduler at `address` ('tcp://HOST:8786')."""

    def __init__(self, address: str):
        self.client = _client(check_address(address))
        self.futures: dict = {}  # future -> its shard

    def workers(self) -> int:
        """Workers connected now."""
        return len(self.client.scheduler_info()["workers"])

    def _submit(self, shard: ShardSpec, part: int):
        future = self.client.submit(
            shard_task,
            shard,
            retries=RETRIES,
            key=f"stickles-shard-{shard.shard_id}-{part}",
        )
        self.futures[future] = (shard, part)
        return future

    def results(
        self, shards: list[ShardSpec], starting: Callable[[ShardSpec], None]
    ) -> Iterator[ShardResult]:
        """Submit every shard's first slice, call `starting(shard)` once a
        worker starts it (or its first slice is back), and yield the slices
        in the order they complete, each let go once the caller has it
        written and the shard's next slice submitted. A slice that still
        fails after its retries ends the sweep with one line."""
        distributed = _distributed()
        events: queue.SimpleQueue = queue.SimpleQueue()
        self.client.subscribe_topic(STARTED, lambda event: events.put(event[1]))
        by_id = {s.shard_id: s for s in shards}
        begun: set[str] = set()

        def begin(shard_id: str) -> None:
            if shard_id in by_id and shard_id not in begun:
                begun.add(shard_id)
                starting(by_id[shard_id])

        pending = distributed.as_completed(loop=self.client.loop)
        for shard in shards:
            pending.add(self._submit(shard, 0))
        while not pending.is_empty():
            while not events.empty():
                begin(events.get())
            if not pending.has_ready():
                time.sleep(POLL)
                continue
            for future in pending.next_batch(block=False):
                shard, part = self.futures[future]
                begin(shard.shard_id)
                try:
                    result = future.result()
                except Exception as e:
                    raise StickleError(
                        f"shard {shard.shard_id} failed on the cluster: "
                        f"{type(e).__name__}: {e}"
                    ) from None
                yield result
                del self.futures[future]  # written: the scheduler may let it go
                future.release()
                rest = shard.then(result)
                if rest is not None:
                    pending.add(self._submit(rest, part + 1))

    def close(self) -> None:
        """Cancel the shards not yet back (after Ctrl-C or a failure), then
        leave the scheduler."""
        self.client.cancel(list(self.futures))
        self.client.close()


def warm_up() -> str:
    """Build the kernel of the default experiment on this process's OpenCL
    device (the PYOPENCL_CTX variable, else the default) and evaluate four
    stickles for two frames; returns the device's name."""
    setup = load_experiment(None)
    engine = get_engine("opencl")
    genomes = np.zeros((4, setup.body.n_dof, setup.experiment.controller.ns, 2))
    engine.evaluate(Job(genomes, setup.body, setup.world.with_frames(2)))
    return engine.device_name


async def _serve(address: str, name: str | None) -> None:
    distributed = _distributed()
    try:
        async with distributed.Worker(
            address, nthreads=1, name=name, death_timeout=CONNECT_TIMEOUT
        ) as worker:
            await worker.finished()
    except (OSError, TimeoutError, ValueError) as e:
        raise StickleError(
            f"cannot reach the Dask scheduler at {address}: {e}"
        ) from None


def serve_worker(
    address: str,
    device: str | None = None,
    name: str | None = None,
    ready: Callable[[str], None] | None = None,
) -> None:
    """A Dask worker of one thread on one OpenCL device, its kernel built
    before it joins; runs until the scheduler or Ctrl-C ends it.

    ready(device name), if given, is called once the kernel is built.
    """
    check_address(address)
    _distributed()
    if device is not None:
        os.environ["PYOPENCL_CTX"] = device
    name_of_device = warm_up()
    if ready is not None:
        ready(name_of_device)
    asyncio.run(_serve(address, name))
