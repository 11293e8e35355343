"""Engines under test: names, construction (compile excluded) and timing."""

import functools
import importlib.util
import sys
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..body import Body
from ..engines.base import Engine, Job
from ..errors import StickleError
from ..world import World
from .common import BUDGET, MIN_FRAMES, PAPER_AMPLITUDE

KINDS = ("opencl", "numpy", "numba-vec", "numba", "jax")
PEER_MODULES = {  # the CPU peers in bench/peers/: (needs, module, engine class)
    "numba": ("numba", "numba_peer", "NumbaEngine"),
    "numba-vec": ("numba", "numba_vec_peer", "NumbaVecEngine"),
    "jax": ("jax", "jax_peer", "JaxEngine"),
}
PEERS = tuple(PEER_MODULES)
FAST = "-fast"  # suffix of a name: the full-speed build (not bit-identical)
FAST_PEERS = {  # each peer's full-speed build: (module, engine class)
    "numba": ("fast_variant", "FastNumbaEngine"),
    "numba-vec": ("fast_variant", "FastNumbaVecEngine"),
    "jax": ("jax_fast_peer", "JaxFastEngine"),
}
# `--engines all`: every engine, exact and fast, in both precisions
ALL = "all"
EVERY_ENGINE = (
    "opencl-f32", "opencl-f64", "opencl-f32-fast", "opencl-f64-fast",
    "numpy", "numpy-f32",
    *(f"{k}{p}{f}" for k in PEERS for f in ("", FAST) for p in ("", "-f32")),
)  # fmt: skip


def parse_engine(name: str) -> tuple[str, str]:
    """(kind, precision) of an engine name such as `opencl-f32`, `numba` or
    `numba-vec-f32` (without a `-fast` suffix)."""
    kind = next((k for k in KINDS if name == k or name.startswith(k + "-")), "")
    suffix = name[len(kind) + 1 :] if kind else ""
    default = "float32" if kind == "opencl" else "float64"
    precision = {"": default, "f32": "float32", "f64": "float64"}.get(suffix)
    if not kind or precision is None:
        raise StickleError(
            f"unknown bench engine {name!r}: use opencl-f32, opencl-f64, numpy, "
            "numpy-f32, numba, numba-f32, numba-vec, numba-vec-f32, jax or jax-f32 "
            f"(add {FAST} to an opencl or peer name for its full-speed build), "
            f"or {ALL}"
        )
    return kind, precision


def engine_names(engines: Iterable[str]) -> tuple[list[str], bool]:
    """The engine names to bench and whether `all` asked for them (then an
    engine this machine lacks is skipped, with its reason, not an error)."""
    names = [n.strip() for n in engines if n.strip()]
    if ALL not in names:
        return names, False
    extra = [n for n in names if n != ALL and n not in EVERY_ENGINE]
    return list(EVERY_ENGINE) + extra, True


@functools.cache
def peer_module(kind: str, module_name: str | None = None):
    """The module of a CPU peer (bench/peers/<module>.py of a source checkout;
    default: the exact peer of `kind`), imported by its own name from
    bench/peers/ on sys.path, so that a peer importing another (numba_vec_peer
    uses numba_peer) shares that module."""
    needs, exact, _ = PEER_MODULES[kind]
    module_name = module_name or exact
    if importlib.util.find_spec(needs) is None:
        raise StickleError(
            f"{needs} is not importable: pip install '.[bench]' in a source checkout"
        )
    where = Path("bench") / "peers" / f"{module_name}.py"
    found = [
        p / where
        for p in (Path(__file__).resolve().parents[3], Path.cwd())
        if (p / where).is_file()
    ]
    if not found:
        raise StickleError(
            f"the {kind} peer ships in bench/peers/ of a source checkout, "
            "not in the wheel: run the bench from a checkout"
        )
    path = found[0]
    if str(path.parent) not in sys.path:
        sys.path.insert(0, str(path.parent))
    return importlib.import_module(module_name)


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
    `build_seconds`. options: OpenCL `vw`, `local_size`, `device`."""
    fast = name.endswith(FAST)  # the full-speed build: what exactness costs
    kind, precision = parse_engine(name.removesuffix(FAST) if fast else name)
    if fast and kind == "numpy":
        raise StickleError(
            f"{name!r}: only the opencl engines and the peers have a {FAST} build"
        )
    engine: Engine
    if kind == "opencl":
        from ..engines.opencl import OpenCLEngine

        engine = OpenCLEngine(precision, fast_math=fast, **options)
    elif kind == "numpy":
        from ..engines.reference import ReferenceEngine

        engine = ReferenceEngine(precision)
    else:
        module, cls = FAST_PEERS[kind] if fast else (None, PEER_MODULES[kind][2])
        engine = getattr(peer_module(kind, module), cls)(precision)
    bencher = Bencher(name, kind, precision, engine)
    tiny = Job(paper_genomes(2, body, ns, 0), body, world.with_frames(1))
    bencher.build_seconds = bencher.run(tiny)[0]
    return bencher


def paper_genomes(batch: int, body: Body, ns: int, seed: int) -> np.ndarray:
    """(batch, n_dof, ns, 2) paper-like genomes: amplitudes uniform in
    [-0.15, 0.15], phases uniform in [0, 1), from `default_rng(seed)`."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(-PAPER_AMPLITUDE, PAPER_AMPLITUDE, (batch, body.n_dof, ns))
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
