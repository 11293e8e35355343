"""A sweep's run continued by `stickles evolve --resume DB --run-id ID`.

The run keeps what its sweep keeps (no populations unless the sweep's spec
says so) and, once done, gets the `sweep_runs` row a sweep writes for it (its
grid cell, read from its configuration at the sweep's axes), so that `sweep
status`, `sweep report` and a later `sweep run` treat it as the sweep's own.
"""

from ..config import loads_config
from ..results.store import Store
from ..tomlio import dotted_get
from .spec import WORLD_PREFIX
from .store import add_resumed_run, sweep_spec


def sweep_keeps_populations(store: Store, sweep_id: str) -> bool:
    """Whether the sweep keeps whole populations (True for an unknown sweep)."""
    spec = sweep_spec(store, sweep_id)
    return True if spec is None else spec.populations


def finish_sweep_run(store: Store, run_id: str, device: str, seconds: float) -> None:
    """The finished run's `sweep_runs` row, unless it has one (or its sweep
    is not in the file)."""
    info = store.run(run_id)
    if info.sweep_id is None:  # not a sweep's run
        return
    spec = sweep_spec(store, info.sweep_id)
    if spec is None or info.status != "done":
        return
    config = loads_config(info.config, f"{store.path}: run {run_id}")
    cell = {}
    for key, values in spec.axes:  # the axis's own value (2, not 2.0)
        # a `world.KEY` axis is a field of the resolved world, the rest the
        # experiment's keys
        source = config if key.startswith(WORLD_PREFIX) else config["experiment"]
        value = dotted_get(source, key)
        cell[key] = next((v for v in values if v == value), value)
    add_resumed_run(store, run_id, info.sweep_id, cell, device, seconds)
