"""A sweep's progress as its results file holds it (`stickles sweep status`).

A run is 'running' only while the file's writer is alive (it holds
stickles.results.lock's lock); a 'running' run of a dead writer (a client
killed with SIGKILL) is 'interrupted', as is one stopped by Ctrl-C or a
failure, and `resume` names the command that continues them. The rate is
the written generations over the time their runs spent on them (each run's
share of its launches and of the breeding), per host and engine; the ETA
divides the generations left by the hosts' rates together, from the first
written generation on, while the writer is alive.

`status_of(db)` is the `--json` object, format 1 (keys only ever added):

    {"format": 1, "file": "runs/paper.db",
     "writer": {"alive": true, "holder": "pid 12 on host h since ..."},
     "sweeps": [{
        "name": "paper", "sweep_id": "paper-0123456789",
        "runs": {"total": 400, "done": 128, "running": 128,
                 "interrupted": 0, "left": 144},
        "generations": {"done": 5000, "total": 12000},
        "rate": {"generations_per_s": 41.0, "stickle_frames_per_s": 3.8e7,
                 "hosts": [{"host": "h", "engine": "opencl",
                            "precision": "float32", "runs": 256,
                            "generations": 5000, "generations_per_s": 41.0,
                            "stickle_frames_per_s": 3.8e7}]},
        "eta_seconds": 171.0,
        "interrupted": ["run id", ...],
        "resume": "stickles sweep run paper --db runs/paper.db"}]}

"left" counts every run neither done nor running (the interrupted ones
too); "running" + "done" + "left" = "total". A rate or ETA not yet known
is null; "resume" is null when no run is interrupted.
"""

from pathlib import Path
from typing import Any

from ..labels import duration, plural
from ..results.lock import live_holder
from ..results.store import Store, open_store
from ..results.sweeps import generations_written, run_statuses, run_work
from ..strategies.budget import evaluations
from ..sweep.spec import RunPlan, expand
from ..sweep.store import SweepRecord, sweeps

FORMAT = 1


def _plans(record: SweepRecord, cache: dict) -> dict[str, RunPlan]:
    """The sweep's runs by id (expanded once per sweep id into `cache`)."""
    if record.sweep_id not in cache:
        runs = expand(record.spec, f"sweep {record.name}")
        cache[record.sweep_id] = {p.run_id: p for p in runs}
    return cache[record.sweep_id]


def _rates(store: Store, sweep_id: str, plans: dict[str, RunPlan]) -> list[dict]:
    """Generations, their runs' time and stickle-frames, per host and engine."""
    rows = run_work(store, sweep_id)
    hosts: dict[tuple, dict[str, Any]] = {}
    for run_id, host, engine, precision, gens, seconds in rows:
        plan = plans.get(run_id)
        h = hosts.setdefault(
            (host, engine, precision),
            {"runs": 0, "generations": 0, "seconds": 0.0, "frames": 0.0},
        )
        h["runs"] += 1
        h["generations"] += gens
        h["seconds"] += seconds
        if plan is not None:
            exp = plan.setup.experiment
            stickles = int(evaluations(exp, gens)[-1]) if gens else 0
            h["frames"] += stickles * plan.setup.world.frames
    out = []
    for (host, engine, precision), h in hosts.items():
        busy = h["seconds"]
        out.append(
            {
                "host": host,
                "engine": engine,
                "precision": precision,
                "runs": h["runs"],
                "generations": h["generations"],
                "generations_per_s": h["generations"] / busy if busy else None,
                "stickle_frames_per_s": h["frames"] / busy if busy else None,
            }
        )
    return out


def _sweep(
    store: Store, db: Path, record: SweepRecord, alive: bool, cache: dict
) -> dict[str, Any]:
    plans = _plans(record, cache)
    status = run_statuses(store, record.sweep_id)
    done = sum(s == "done" for s in status.values())
    running = sum(s == "running" for s in status.values()) if alive else 0
    stopped = sorted(
        r
        for r, s in status.items()
        if s == "interrupted" or (s == "running" and not alive)
    )
    total = len(plans)
    gens_total = sum(p.setup.experiment.total_generations for p in plans.values())
    gens_done = generations_written(store, record.sweep_id)
    hosts = _rates(store, record.sweep_id, plans)
    gps = [h["generations_per_s"] for h in hosts if h["generations_per_s"]]
    sfs = [h["stickle_frames_per_s"] for h in hosts if h["stickle_frames_per_s"]]
    rate = sum(gps) if gps else None
    left = gens_total - gens_done
    eta = None
    if rate and (alive or not left):
        eta = left / rate
    return {
        "name": record.name,
        "sweep_id": record.sweep_id,
        "runs": {
            "total": total,
            "done": done,
            "running": running,
            "interrupted": len(stopped),
            "left": total - done - running,
        },
        "generations": {"done": gens_done, "total": gens_total},
        "rate": {
            "generations_per_s": rate,
            "stickle_frames_per_s": sum(sfs) if sfs else None,
            "hosts": hosts,
        },
        "eta_seconds": eta,
        "interrupted": stopped,
        "resume": f"stickles sweep run {record.name} --db {db}" if stopped else None,
    }


def status_of(db: str | Path, cache: dict | None = None) -> dict[str, Any]:
    """The `--json` object of a results file (see the module's doc).

    Args:
        db: A results file, a sweep's or a run's.
        cache: The sweeps' expanded runs, kept between calls of a watch (pass
            the same dict each time; None: expand them anew).
    """
    cache = {} if cache is None else cache
    with open_store(db) as store:
        holder = live_holder(store.path)
        alive = holder is not None
        return {
            "format": FORMAT,
            "file": str(db),
            "writer": {"alive": alive, "holder": holder},
            "sweeps": [_sweep(store, Path(db), r, alive, cache) for r in sweeps(store)],
        }


def _rate(h: dict) -> str:
    gps, sfs = h["generations_per_s"], h["stickle_frames_per_s"]
    if gps is None:
        return "rate not yet known"
    frames = f", {sfs / 1e6:.2f} M stickle-frames/s" if sfs else ""
    return f"{gps:.2f} generations/s{frames}"


def status_lines(status: dict[str, Any]) -> list[str]:
    """The text of `stickles sweep status`: a few lines per sweep.

    Args:
        status: What `status_of` returns.
    """
    if not status["sweeps"]:
        return [f"{status['file']}: holds no sweep"]
    writer = status["writer"]["holder"]
    lines = []
    for sw in status["sweeps"]:
        n, g = sw["runs"], sw["generations"]
        lines.append(
            f"[bold]{sw['name']}[/bold] ({sw['sweep_id']}): {n['total']} runs: "
            f"{n['done']} done, {n['running']} running, {n['left']} left "
            f"({n['interrupted']} of them interrupted)"
        )
        share = 100 * g["done"] / g["total"] if g["total"] else 100.0
        eta = sw["eta_seconds"]
        if g["done"] == g["total"]:
            when = "done"
        elif eta is None:
            when = "not running" if writer is None else "ETA not yet known"
        else:
            when = f"ETA {duration(eta)}"
        lines.append(
            f"  generations {g['done']} of {g['total']} ({share:.1f}%): {when}; "
            f"{_rate(sw['rate'])}"
        )
        for h in sw["rate"]["hosts"]:
            if len(sw["rate"]["hosts"]) > 1:
                lines.append(
                    f"    {h['host']} ({h['engine']}, {h['precision']}): "
                    f"{plural(h['runs'], 'run')}, {_rate(h)}"
                )
        if sw["interrupted"]:
            few = ", ".join(r[:8] for r in sw["interrupted"][:4])
            more = "" if len(sw["interrupted"]) <= 4 else ", ..."
            lines.append(
                f"  interrupted: {few}{more}; resume them: {sw['resume']} "
                "(the sweep's file for its name)"
            )
    if writer is not None:
        lines.append(f"  being written by {writer}")
    return lines
