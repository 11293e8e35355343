"""Engines under test: names, construction (compile excluded) and timing."""

import functools
import importlib.util
import time
from collections.abc import Iterable
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any, Protocol

import numpy as np

from ..body import Body
from ..engines import ENGINES as ENGINE_ENTRIES
from ..engines.base import Engine, Job
from ..errors import StickleError
from ..strategies.options import GA
from ..world import World
from .common import BUDGET, ENGINES, MIN_FRAMES

FAST = "-fast"  # suffix of a name: the full-speed build (not bit-identical)
# The CPU peers the bench knows and their builds ("" exact, FAST full speed):
# a package of their own in bench/peers/ of a source checkout, each declared
# in the PEER_GROUP entry-point group under its bench name.
PEERS = {
    "numba": ("", FAST),
    "numba-vec": ("", FAST),
    "jax": ("", FAST),
    "taichi": (FAST,),
}
PEER_GROUP = "stickles.peers"
PEER_PRECISION = "float64"  # a peer's precision without -f32
INSTALL_PEERS = "pip install './bench/peers[all]' in a source checkout"
KINDS = (*ENGINE_ENTRIES, *sorted(PEERS, key=len, reverse=True))
SHORT = {"float32": "f32", "float64": "f64"}  # a bench name's precision part
AT = "@"  # between an OpenCL bench name and its device: opencl-f32@intel


def _engine_names(kind: str, fast: bool) -> list[str]:
    """An engine's bench names: with a full-speed build, each precision named;
    without one, the plain name (its default precision) and the other one."""
    entry = ENGINE_ENTRIES[kind]
    if entry.fast:
        return [f"{kind}-{p}{FAST if fast else ''}" for p in SHORT.values()]
    if fast:
        return []
    other = [p for q, p in SHORT.items() if q != entry.precision]
    return [kind, *(f"{kind}-{p}" for p in other)]


# `--engines all`: every engine, exact and fast, in both precisions
ALL = "all"
EVERY_ENGINE = (
    *(n for k in ENGINE_ENTRIES for f in (False, True) for n in _engine_names(k, f)),
    *(
        f"{k}{p}{f}"
        for k, builds in PEERS.items()
        for f in builds
        for p in ("", "-f32")
    ),
)


def names_text() -> str:
    """The bench's engine names in words: the engines', the peers', and the
    full-speed builds'."""
    exact = [n for k in ENGINE_ENTRIES for n in _engine_names(k, False)]
    each = [k for k, builds in PEERS.items() if "" in builds]
    only_fast = [
        f"{k}{p}{FAST}" for k, b in PEERS.items() if "" not in b for p in ("", "-f32")
    ]
    fast = [k for k, e in ENGINE_ENTRIES.items() if e.fast]
    return (
        f"{', '.join(exact)}, and the CPU peers {', '.join(each)}, each also -f32, "
        f"and {', '.join(only_fast)} ({INSTALL_PEERS}); add {FAST} to "
        f"{' or '.join(f'an {k}' for k in fast)} or peer name for its full-speed "
        f"build (fast math, not bit-identical)"
    )


class Peer(Protocol):
    """What a PEER_GROUP entry point names (bench/peers/stickles_peers)."""

    needs: str  # the top-level module it runs on (numba, jax, taichi)

    def engine(self, precision: str, fast: bool = False) -> Engine:
        """Its exact (or `fast`: full-speed) build in `precision`."""
        ...


def parse_engine(name: str) -> tuple[str, str]:
    """(kind, precision) of an engine name such as `opencl-f32`, `numba` or
    `numba-vec-f32` (without a `-fast` suffix; an `@device` after it is
    left out)."""
    name = name.partition(AT)[0]
    kind = next((k for k in KINDS if name == k or name.startswith(k + "-")), "")
    suffix = name[len(kind) + 1 :] if kind else ""
    entry = ENGINE_ENTRIES.get(kind)
    default = PEER_PRECISION if entry is None else entry.precision
    precision = {"": default, **{v: k for k, v in SHORT.items()}}.get(suffix)
    if not kind or precision is None:
        raise StickleError(
            f"unknown bench engine {name!r}: use {names_text()}; or {ALL}"
        )
    return kind, precision


def on_devices(names: Iterable[str], devices: Iterable[str]) -> list[str]:
    """Each OpenCL engine of `names` once on each of `devices` (--device
    values; `all`: every platform present but the simulators,
    `opencl.platform_names`), as `name@device`; every other engine once; no
    devices: `names` as they are."""
    wanted = [d.strip() for d in devices if d.strip()]
    if ALL in wanted:
        from ..engines.opencl import platform_names

        present = platform_names(simulators=False)
        wanted = present + [d for d in wanted if d != ALL and d not in present]
    out = []
    for name in names:
        opencl = AT not in name and name.partition("-")[0] == "opencl"
        out += [f"{name}{AT}{d}" for d in wanted] if opencl and wanted else [name]
    return out


def engine_names(engines: Iterable[str]) -> tuple[list[str], bool]:
    """The engine names to bench and whether an engine this machine lacks is
    skipped, with its reason, rather than an error: so with `all` (every
    engine) and with the default engines (a wheel alone benches opencl and
    numpy)."""
    names = [n.strip() for n in engines if n.strip()]
    if ALL not in names:
        return names, tuple(names) == ENGINES
    extra = [n for n in names if n != ALL and n not in EVERY_ENGINE]
    return list(EVERY_ENGINE) + extra, True


@functools.cache
def installed_peers() -> dict[str, Peer | str]:
    """The peers of PEER_GROUP this Python has installed, by bench name: the
    Peer its entry point names, or why that could not be loaded."""
    found: dict[str, Peer | str] = {}
    for ep in entry_points(group=PEER_GROUP):
        try:
            found[ep.name] = ep.load()
        except (ImportError, AttributeError) as e:
            found[ep.name] = f"its entry point {ep.value} does not load: {e}"
    return found


def peer_status() -> dict[str, str]:
    """{peer: "available", or why it cannot run here} for every peer in
    PEERS, in that order (without importing any peer's library)."""
    found = installed_peers()
    status = {}
    for kind in PEERS:
        peer = found.get(kind)
        if peer is None:
            status[kind] = (
                f"not declared by the installed peers package ({INSTALL_PEERS})"
                if found
                else f"peers package not installed: {INSTALL_PEERS}"
            )
        elif isinstance(peer, str):
            status[kind] = peer
        elif importlib.util.find_spec(peer.needs) is None:
            status[kind] = (
                f"{peer.needs} not installed: pip install "
                f"'./bench/peers[{peer.needs}]' in a source checkout"
            )
        else:
            status[kind] = "available"
    return status


def peer_lines() -> list[str]:
    """The peers this Python has, then each one it lacks with the reason."""
    status = peer_status()
    have = [k for k, why in status.items() if why == "available"]
    lines = [f"peers available: {', '.join(have) or 'none'}"]
    lines += [
        f"peer missing: {k} ({why})" for k, why in status.items() if k not in have
    ]
    return lines


def peer_engine(kind: str, precision: str, fast: bool) -> Engine:
    """A peer's exact or full-speed build, or one error saying why this
    Python cannot run it."""
    if (FAST if fast else "") not in PEERS[kind]:
        raise StickleError(
            f"the {kind} peer has only its full-speed build: {kind}{FAST}, "
            f"{kind}-f32{FAST}"
        )
    why = peer_status()[kind]
    peer = installed_peers().get(kind)
    if why != "available" or isinstance(peer, str) or peer is None:
        raise StickleError(f"the {kind} peer cannot run here: {why}")
    return peer.engine(precision, fast)


@dataclass
class Bencher:
    """One engine under test; `run` times one evaluation."""

    name: str
    kind: str
    precision: str
    # an engine of stickles.engines or a peer's, duck-typed: evaluate(job);
    # OpenCL's also last_kernel_seconds, last_host_seconds, device, vw, local_size
    engine: Any
    build_seconds: float = 0.0

    def run(self, job: Job) -> tuple[float, float | None, float | None, float]:
        """(wall, kernel, engine host, CPU) seconds of one evaluation; kernel
        and host (packing, transfers, launch) only for OpenCL; CPU: the
        process's user + system time over all its threads, and of a worker
        process the engine ran it in (its `last_worker_cpu_seconds`)."""
        c0, t0 = cpu_seconds(), time.perf_counter()
        self.engine.evaluate(job)
        wall, cpu = time.perf_counter() - t0, cpu_seconds() - c0
        cpu += getattr(self.engine, "last_worker_cpu_seconds", 0.0)
        if self.kind != "opencl":
            return wall, None, None, cpu
        e = self.engine
        return wall, e.last_kernel_seconds, e.last_host_seconds, cpu


def cpu_seconds() -> float:
    """CPU seconds of this process, all threads (user + system)."""
    return time.process_time()


def make_bencher(name: str, body: Body, world: World, ns: int, **options) -> Bencher:
    """An engine by bench name, built (compiled) on a tiny job whose time is
    `build_seconds`. options: OpenCL `vw`, `local_size`, `device` (or the
    name's `@device`)."""
    base, _, device = name.partition(AT)
    fast = base.endswith(FAST)  # the full-speed build: what exactness costs
    kind, precision = parse_engine(base.removesuffix(FAST) if fast else base)
    if device and kind != "opencl":
        raise StickleError(f"{name!r}: only an opencl engine runs on a device")
    if device:
        options["device"] = device
    if fast and kind in ENGINE_ENTRIES and not ENGINE_ENTRIES[kind].fast:
        have = [k for k, e in ENGINE_ENTRIES.items() if e.fast]
        raise StickleError(
            f"{name!r}: only the {', '.join(have)} engines and the peers have a "
            f"{FAST} build"
        )
    engine: Engine
    if kind == "opencl":
        from ..engines.opencl import OpenCLEngine

        engine = OpenCLEngine(precision, fast_math=fast, **options)
    elif kind == "numpy":
        from ..engines.reference import ReferenceEngine

        engine = ReferenceEngine(precision)
    else:
        engine = peer_engine(kind, precision, fast)
    bencher = Bencher(name, kind, precision, engine)
    tiny = Job(paper_genomes(2, body, ns, 0), body, world.with_frames(1))
    bencher.build_seconds = bencher.run(tiny)[0]
    return bencher


def paper_genomes(batch: int, body: Body, ns: int, seed: int) -> np.ndarray:
    """(batch, n_dof, ns, 2) paper-like genomes: amplitudes uniform in
    [-d, d] (d: the paper's initial diversity, `GA.diversity`), phases
    uniform in [0, 1), from `default_rng(seed)`."""
    rng = np.random.default_rng(seed)
    d = GA().diversity
    a = rng.uniform(-d, d, (batch, body.n_dof, ns))
    phi = rng.uniform(0.0, 1.0, (batch, body.n_dof, ns))
    return np.stack([a, phi], axis=-1)


def frames_timed(kind: str, batch: int, frames: int) -> int:
    """Frames a timed run of `kind` simulates at `batch` (see BUDGET)."""
    if kind not in BUDGET:
        return frames
    return min(frames, max(MIN_FRAMES, BUDGET[kind] // batch))


def summary(values: Iterable[float]) -> dict[str, float]:
    """median, min, max, q1, q3 of `values`."""
    v = np.asarray(list(values), dtype=np.float64)
    q1, med, q3 = np.percentile(v, [25, 50, 75])
    return {"median": med, "min": v.min(), "max": v.max(), "q1": q1, "q3": q3}
