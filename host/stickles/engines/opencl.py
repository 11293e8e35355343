"""The OpenCL engine: kernels/stickleworld.cl, one launch per generation.

Runs on PoCL's CPU device (pocl-binary-distribution) by default, on another
device with `device=` (a platform's name among PLATFORMS, 'P:D' or a name
substring) or PYOPENCL_CTX; the runtimes the Python environment holds are
registered first (stickles.engines.icd). The launch (vector width, work-group
size) follows the device (`launch_config`): its native SIMD width and one
stickle chunk a work-group on a CPU, VW 1 and a multiple of the warp on a GPU.
The context and program are built once per process and cached; the compiled
binary is cached across processes by the ICD (PoCL's kernel cache) or by
pyopencl's own cache for other drivers. Every device query is one the device
answers: pyopencl's question whether a device is NVIDIA's (its compute
capability, an attribute of cl_nv_device_attribute_query that an OpenCL 1.2
device such as Oclgrind's reports as an invalid query) is asked only of a
device with that extension (`_ask_nvidia_only`).
"""

import functools
import hashlib
import os
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import StickleError
from ..limbs import GROUPS, shares
from ..numerics import constants, dtype_of, hex_literal
from ..resources import kernels_dir
from . import icd
from .base import Evaluation, Job, State
from .layout import (
    Packed,
    descriptor_counts,
    lanes_to_state,
    layout_defines,
    pack,
    state_len,
    state_to_lanes,
)

KERNEL_FILE = "stickleworld.cl"
NO_PLATFORM = (
    "no OpenCL platform found: run on the numpy engine with --engine numpy, or "
    "install an OpenCL driver (PoCL's CPU device on x86-64 Linux: pip install "
    "pocl-binary-distribution)"
)
# a platform's short name for --device: (the platform name holds, how to get it)
PLATFORMS = {
    "pocl": ("portable computing language", "pip install pocl-binary-distribution"),
    "intel": ("intel(r) opencl", "pip install 'stickles[intel]'"),
    "oclgrind": ("oclgrind", "pip install 'stickles[oclgrind]'"),
    "nvidia": ("nvidia", "NVIDIA's driver"),
}
# platforms left out of `platform_names(simulators=False)`: checks, not speed
SIMULATORS = ("oclgrind",)
VECTOR_WIDTHS = (1, 2, 4, 8, 16)


NV_QUERY = "cl_nv_device_attribute_query"


def _cl():
    icd.register()
    try:
        import pyopencl as cl
    except ImportError as e:
        raise StickleError(
            f"pyopencl is not importable ({e}); use --engine numpy"
        ) from None
    _ask_nvidia_only()
    return cl


@functools.cache
def _ask_nvidia_only() -> None:
    """Make pyopencl's `characterize.nv_compute_capability` (asked by its
    build cache and its kernel-argument check) answer None for a device
    without NV_QUERY without asking the device; its answer is the same."""
    import pyopencl.characterize as characterize

    asks = characterize.nv_compute_capability

    def nv_compute_capability(device):
        return asks(device) if NV_QUERY in device.extensions else None

    characterize.nv_compute_capability = nv_compute_capability


def _devices() -> list[tuple[str, Any]]:
    """('P:D', device) of every OpenCL device; empty without a platform."""
    cl = _cl()
    try:
        platforms = cl.get_platforms()
    except cl.Error:
        return []
    return [
        (f"{pi}:{di}", d)
        for pi, p in enumerate(platforms)
        for di, d in enumerate(p.get_devices())
    ]


def list_platforms() -> list[str]:
    """'name (version)' of every OpenCL platform; empty without one."""
    cl = _cl()
    try:
        found = cl.get_platforms()
    except cl.Error:
        return []
    return [f"{p.name.strip()} ({p.version.strip()})" for p in found]


def platform_names(simulators: bool = True) -> list[str]:
    """A --device name for each OpenCL platform present, in the loader's
    order: its short name among PLATFORMS, else its index 'P' (with
    `simulators` False, SIMULATORS left out); empty without a platform."""
    cl = _cl()
    try:
        found = cl.get_platforms()
    except cl.Error:
        return []
    names = []
    for i, p in enumerate(found):
        platform = p.name.lower()
        short = [k for k, (holds, _) in PLATFORMS.items() if holds in platform]
        name = short[0] if short else str(i)
        if simulators or name not in SIMULATORS:
            names.append(name)
    return names


def list_devices() -> list[tuple[str, str]]:
    """(spec, description) of every OpenCL device, spec as 'platform:device'."""
    return [
        (spec, f"{d.name.strip()} ({d.platform.name.strip()})")
        for spec, d in _devices()
    ]


def _platform_device(name: str, devices: list[tuple[str, Any]]):
    """The first device of the platform PLATFORMS[name] names, or an error
    saying what is there, why an installed runtime cannot load, how to get it."""
    holds, how = PLATFORMS[name]
    for _, d in devices:
        if holds in d.platform.name.lower():
            return d
    known = "; ".join(list_platforms())
    why = "; ".join(icd.problems())
    raise StickleError(
        f"no {name} OpenCL platform here (platforms: {known}"
        + (f"; {why}" if why else "")
        + f"); to get it: {how}"
    )


def select_device(spec: str | None = None):
    """An OpenCL device: `spec` (a platform name among PLATFORMS for its first
    device, 'P:D' indices, 'P' for a platform's first device, or a name
    substring), else PYOPENCL_CTX, else PoCL's CPU device, else the first
    device."""
    devices = _devices()
    if not devices:
        raise StickleError(NO_PLATFORM)
    spec = spec if spec is not None else os.environ.get("PYOPENCL_CTX")
    if spec and spec.lower() in PLATFORMS:
        return _platform_device(spec.lower(), devices)
    if spec:
        for index, d in devices:
            if spec in (index, index.removesuffix(":0")):
                return d
            if (
                spec.lower() in d.name.lower()
                or spec.lower() in d.platform.name.lower()
            ):
                return d
        known = "; ".join(f"{s} = {n}" for s, n in list_devices())
        raise StickleError(f"no OpenCL device matches {spec!r} (devices: {known})")
    for _, d in devices:
        if "portable computing language" in d.platform.name.lower():
            return d
    return devices[0][1]


def is_gpu(device) -> bool:
    """Whether `device` is a GPU (its launch: `launch_config`)."""
    return bool(device.type & _cl().device_type.GPU)


def _warp(device) -> int:
    """The device's SIMD group (NVIDIA's warp, AMD's wavefront; 32 where the
    device does not say), asked only where its extension answers."""
    ext = device.extensions
    if NV_QUERY in ext:
        return int(device.warp_size_nv)
    if "cl_amd_device_attribute_query" in ext:
        return int(device.wavefront_width_amd)
    return 32


def launch_config(device, precision: str) -> tuple[int, int, str]:
    """(vw, local_size, why) from the device: on a GPU one stickle a lane
    and two warps a work-group (within its limit); elsewhere the native SIMD
    width of the precision and one chunk a work-group, so that small batches
    use every core."""
    if is_gpu(device):
        warp = _warp(device)
        size = max(warp, min(2 * warp, int(device.max_work_group_size)) // warp * warp)
        return 1, size, f"GPU: VW 1, work-group {size} (warp {warp})"
    width = (
        device.native_vector_width_float
        if precision == "float32"
        else device.native_vector_width_double
    )
    vw = max(1, min(16, int(width)))
    return vw, 1, f"native {precision} vector width {vw}, work-group 1"


def _source_hash() -> str:
    return _hash_folder(kernels_dir())


@functools.lru_cache(maxsize=8)
def _hash_folder(folder: Path) -> str:
    """A digest of the kernel sources (a build option, so that a changed
    header is never served from a compiler cache keyed on the main file)."""
    h = hashlib.sha256()
    for path in sorted(folder.glob("*")):
        if path.suffix in (".cl", ".h"):
            h.update(path.name.encode() + b"\0" + path.read_bytes())
    return h.hexdigest()[:16]


def build_options(
    precision: str,
    vw: int,
    max_v: int,
    max_bones: int,
    max_dof: int,
    topology: tuple[int, ...] | None = None,
    fast_math: bool = False,
    ns: int | None = None,
    descriptors: bool = False,
) -> list[str]:
    """The -D defines and flags of one program build (no fast-math, no mad).

    topology: the body ints shared by every chunk, built into the program so
    that the compiler unrolls the body loops (None: read them at run time);
    ns likewise for the controller's sum, when every chunk shares NS.
    fast_math: contraction, native sqrt and -cl-fast-relaxed-math; faster, but
    no longer bit-identical to the reference (to measure what exactness costs).
    descriptors: count each vertex group's contact frames (-DN_GROUPS); off,
    the kernel has no counter at all.
    """
    real = "float" if precision == "float32" else "double"
    opts = [
        f"-DREAL={real}",
        f"-DMASKT={'int' if real == 'float' else 'long'}",
        f"-DVW={vw}",
        f"-DMAX_V={max_v}",
        f"-DMAX_BONES={max_bones}",
        f"-DMAX_DOF={max_dof}",
        f"-DSTICKLE_SOURCE={_source_hash()}",
        *layout_defines(),
    ]
    if precision == "float64":
        opts.append("-DUSE_FP64")
    if topology is not None:
        opts.append("-DSPEC_ITAB=" + ",".join(str(x) for x in topology))
    if ns is not None:
        opts.append(f"-DSPEC_NS={ns}")
    if descriptors:
        opts.append(f"-DN_GROUPS={len(GROUPS)}")
    opts += _constant_defines(precision)
    if fast_math:
        opts += ["-DFAST_MATH", "-cl-fast-relaxed-math", "-cl-mad-enable"]
    else:
        opts.append("-cl-fp32-correctly-rounded-divide-sqrt")
    opts.append(f"-I{kernels_dir()}")
    return opts


@functools.cache
def _constant_defines(precision: str) -> list[str]:
    """-D NAME=hex-literal for every constant of the numerical recipe."""
    k = constants(precision)
    return [f"-D{name}={hex_literal(v, precision)}" for name, v in sorted(k.items())]


@dataclass
class _Program:
    kernel: Any
    options: list[str]
    build_seconds: float


class OpenCLEngine:
    """Kernel engine behind the same interface as the numpy reference.

    precision: "float32" or "float64" (needs cl_khr_fp64).
    device: a platform name, 'P:D' or a name substring; vw: stickles per
    work-item and local_size: work-items per work-group (default for each:
    `launch_config`'s, from the device);
    specialise: build the body topology into the program when a launch has one
    (False: always the generic, table-driven kernel); fast_math: see
    `build_options` (off by default: the default build is exact).
    """

    name = "opencl"
    _contexts: dict = {}
    _programs: dict = {}

    def __init__(
        self,
        precision: str,
        device: str | None = None,
        vw: int | None = None,
        local_size: int | None = None,
        specialise: bool = True,
        fast_math: bool = False,
    ):
        cl = _cl()
        self.precision = precision
        self.dtype = dtype_of(self.precision)
        self.device = select_device(device)
        if self.precision == "float64" and "cl_khr_fp64" not in self.device.extensions:
            raise StickleError(
                f"device {self.device.name.strip()!r} has no float64 (cl_khr_fp64): "
                "use --precision float32 or --engine numpy"
            )
        self.specialise = specialise
        self.fast_math = fast_math
        auto_vw, auto_ls, why = launch_config(self.device, self.precision)
        self.vw = vw or auto_vw
        if self.vw not in VECTOR_WIDTHS:
            raise StickleError(f"vector width must be 1, 2, 4, 8 or 16, got {self.vw}")
        self.local_size = local_size or auto_ls
        given = [f"{k} given" for k, v in (("VW", vw), ("work-group", local_size)) if v]
        self.launch = "; ".join([why, *given])
        key = self.device.int_ptr
        if key not in self._contexts:
            ctx = cl.Context([self.device])
            queue = cl.CommandQueue(
                ctx, properties=cl.command_queue_properties.PROFILING_ENABLE
            )
            self._contexts[key] = (ctx, queue)
        self.ctx, self.queue = self._contexts[key]
        self._buffers: dict[str, tuple[int, object]] = {}
        self._used_options: list[tuple[str, ...]] = []  # for `provenance`
        self.last_build_seconds = 0.0
        self.last_kernel_seconds = 0.0
        self.last_host_seconds = 0.0

    @property
    def device_name(self) -> str:
        return self.device.name.strip()

    def provenance(self) -> dict:
        """The platform, device and driver, and the options of every kernel
        build this engine has launched (stickles.results.provenance)."""
        d = self.device
        return {
            "engine": self.name,
            "precision": self.precision,
            "platform": d.platform.name.strip(),
            "platform_version": d.platform.version.strip(),
            "device": self.device_name,
            "driver_version": d.driver_version.strip(),
            "vw": self.vw,
            "local_size": self.local_size,
            "launch": self.launch,
            "fast_math": self.fast_math,
            "build_options": [" ".join(o) for o in self._used_options],
        }

    def program(self, packed: Packed, descriptors: bool = False) -> _Program:
        """The built kernel for this layout's bodies, counting the descriptors
        or not (built once per process, warmed by `_warm`); last_build_seconds:
        the time this call spent building and warming (0 when cached)."""
        cl = _cl()
        self.last_build_seconds = 0.0
        topology = packed.topology if self.specialise else None
        opts = build_options(
            self.precision,
            packed.vw,
            packed.max_v,
            packed.max_bones,
            packed.max_dof,
            topology,
            self.fast_math,
            packed.ns if self.specialise else None,
            descriptors,
        )
        key = (self.device.int_ptr, tuple(opts))
        if key[1] not in self._used_options:
            self._used_options.append(key[1])
        if key not in self._programs:
            src = (kernels_dir() / KERNEL_FILE).read_text()
            t0 = time.perf_counter()
            try:
                with warnings.catch_warnings():
                    # a successful build's log holds only the compiler's notes on
                    # loops it chose not to unroll; failures still raise below
                    warnings.simplefilter("ignore", cl.CompilerWarning)
                    prg = cl.Program(self.ctx, src).build(options=opts)
            except cl.Error as e:
                raise StickleError(
                    f"building {KERNEL_FILE} for {self.device_name} failed.\n"
                    f"options: {' '.join(opts)}\n{e}"
                ) from None
            kernel = prg.stickleworld
            self._warm(kernel)
            self._programs[key] = _Program(kernel, opts, time.perf_counter() - t0)
            self.last_build_seconds = self._programs[key].build_seconds
        return self._programs[key]

    def _warm(self, kernel) -> None:
        """One launch of no chunks with the work-group size every launch uses,
        so that a driver compiling per work-group size at the first enqueue
        (PoCL) does it now, inside the build: the first generation then costs
        what the others cost, and PoCL's cache keeps that binary as well."""
        ls = self.local_size
        scratch = self._buffer("warm", None, 16)
        no_chunks = [np.int32(0)] * 4  # load, n0, n1, n_chunks
        kernel(self.queue, (ls,), (ls,), *[scratch] * 8, *no_chunks).wait()

    def _buffer(self, name: str, array: np.ndarray | None, nbytes: int = 0):
        """A device buffer reused between launches, grown when too small."""
        cl = _cl()
        nbytes = max(array.nbytes if array is not None else nbytes, 16)
        size, buf = self._buffers.get(name, (0, None))
        if size < nbytes:
            buf = cl.Buffer(self.ctx, cl.mem_flags.READ_WRITE, nbytes)
            self._buffers[name] = (nbytes, buf)
        if array is not None:
            cl.enqueue_copy(self.queue, buf, np.ascontiguousarray(array))
        return buf

    def _launch(
        self,
        packed: Packed,
        n0: int,
        n1: int,
        state: np.ndarray | None = None,
        want_state: bool = False,
        descriptors: bool = False,
    ):
        """Run frames n0+1..n1 for every chunk; returns (fitness, state or None
        unless want_state, recordings or None, descriptor counts or None unless
        descriptors: (n_chunks * len(GROUPS), vw) REALs)."""
        cl = _cl()
        t0 = time.perf_counter()
        prog = self.program(packed, descriptors)
        n_chunks = packed.chunks.shape[0]
        slen = state_len(packed.max_v, packed.max_dof)
        bufs = [
            self._buffer("chunks", packed.chunks),
            self._buffer("itab", packed.itab),
            self._buffer("rtab", packed.rtab),
            self._buffer("coef", packed.coef),
        ]
        vw = packed.vw
        item = self.dtype().itemsize * vw
        st = self._buffer("state", state, n_chunks * slen * item)
        fit = self._buffer("fitness", None, n_chunks * item)
        rec = self._buffer("rec", None, packed.rec_vectors * item)
        n_desc = n_chunks * len(GROUPS) if descriptors else 1
        desc = self._buffer("desc", None, n_desc * item)
        ls = self.local_size
        gsize = -(-n_chunks // ls) * ls
        host = time.perf_counter() - t0
        ev = prog.kernel(
            self.queue,
            (gsize,),
            (ls,),
            *bufs,
            st,
            fit,
            rec,
            desc,
            np.int32(state is not None),
            np.int32(n0),
            np.int32(n1),
            np.int32(n_chunks),
        )
        ev.wait()
        t1 = time.perf_counter()
        fitness = np.empty(n_chunks * vw, dtype=self.dtype)
        cl.enqueue_copy(self.queue, fitness, fit)
        lanes = None
        if want_state:
            lanes = np.empty((n_chunks, slen, vw), dtype=self.dtype)
            cl.enqueue_copy(self.queue, lanes, st)
        recs = None
        if any(packed.rec_slots):
            recs = np.empty((packed.rec_vectors, vw), dtype=self.dtype)
            cl.enqueue_copy(self.queue, recs, rec)
        counts = None
        if descriptors:
            counts = np.empty((n_desc, vw), dtype=self.dtype)
            cl.enqueue_copy(self.queue, counts, desc)
        self.last_kernel_seconds = (ev.profile.end - ev.profile.start) * 1e-9
        self.last_host_seconds = host + (time.perf_counter() - t1)
        return fitness, lanes, recs, counts

    def evaluate_many(self, jobs: list[Job]) -> list[Evaluation]:
        """Evaluate several jobs (bodies, worlds, NS may differ) in ONE launch."""
        t0 = time.perf_counter()
        packed = pack(jobs, self.precision, self.vw)
        return self.evaluate_packed(packed, jobs, time.perf_counter() - t0)

    def evaluate_packed(
        self, packed: Packed, jobs: list[Job], pack_seconds: float = 0.0
    ) -> list[Evaluation]:
        """`evaluate_many` of jobs already laid out by `pack(jobs, ...)` with
        this engine's precision and vw; the genes in packed.coef are the ones
        evaluated (a caller may rewrite them in place, `layout.coef_lanes`).
        The launch counts the descriptors when any job asks for them."""
        n1 = max(j.world.frames for j in jobs)
        wanted = any(j.descriptors for j in jobs)
        fitness, _, recs, counts = self._launch(packed, 0, n1, None, False, wanted)
        t1 = time.perf_counter()
        out = []
        for job, (c0, _), slots in zip(
            jobs, packed.spans, packed.rec_slots, strict=True
        ):
            f = fitness[c0 * packed.vw : c0 * packed.vw + job.batch]
            f = f.astype(np.float64)
            sh = None
            if job.descriptors and counts is not None:
                n = descriptor_counts(counts, c0, job.batch, len(GROUPS))
                sh = shares(n, job.world.frames)
            if not slots:
                out.append(Evaluation(f, shares=sh))
                continue
            nv, frames = job.body.n_vertices, job.world.frames
            tr = np.stack(
                [
                    recs[off : off + (frames + 1) * 4 * nv, lane].reshape(
                        frames + 1, nv, 4
                    )
                    for off, lane in slots
                ]
            )
            out.append(Evaluation(f, tr[..., :3].copy(), tr[..., 3] > 0, sh))
        self.last_host_seconds += pack_seconds + (time.perf_counter() - t1)
        return out

    def evaluate(self, job: Job) -> Evaluation:
        return self.evaluate_many([job])[0]

    def initial_state(self, job: Job) -> State:
        return self.advance(job, None, 0)

    def advance(self, job: Job, state: State | None, frames: int) -> State:
        """The state after `frames` more frames (from t = 0 if state is None)."""
        packed = pack([job], self.precision, self.vw)
        n_chunks = packed.chunks.shape[0]
        n0 = 0 if state is None else state.frame
        lanes_in = None
        if state is not None:
            lanes_in = state_to_lanes(
                state, n_chunks, packed.vw, packed.max_v, packed.max_dof, self.dtype
            )
        _, lanes, _, _ = self._launch(packed, n0, n0 + frames, lanes_in, True)
        return lanes_to_state(
            lanes,
            n0 + frames,
            job.batch,
            job.body.n_vertices,
            job.body.n_dof,
            packed.max_v,
        )
