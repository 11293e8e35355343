"""The machine: CPU model, cores, SIMD width, FMA units, clock; nominal peak."""

import importlib.util
import os
import platform
import re
from pathlib import Path
from typing import Any

import numpy as np

from .common import FMA_NOTES
from .engines import Bencher


def cpu_info() -> dict:
    """Model, family/model numbers, flags and clock from /proc/cpuinfo."""
    info: dict[str, Any] = {
        "model": platform.processor() or platform.machine(),
        "flags": set(),
    }
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return info
    first = text.split("\n\n")[0]
    fields = dict(
        (k.strip(), v.strip())
        for k, _, v in (line.partition(":") for line in first.splitlines())
    )
    info["model"] = fields.get("model name", info["model"])
    info["vendor"] = fields.get("vendor_id", "")
    info["family"] = int(fields.get("cpu family", "0") or 0)
    info["model_number"] = int(fields.get("model", "0") or 0)
    info["flags"] = set(fields.get("flags", "").split())
    if "cpu MHz" in fields:
        info["mhz"] = float(fields["cpu MHz"])
    return info


def _cores() -> tuple[int, str]:
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0)), "os.sched_getaffinity"
    return os.cpu_count() or 1, "os.cpu_count"


def _fma_units(cpu: dict) -> tuple[int, str]:
    vendor, family = cpu.get("vendor", ""), cpu.get("family", 0)
    if vendor == "AuthenticAMD" and family == 0x17 and cpu["model_number"] < 0x30:
        return FMA_NOTES["zen1"]
    if vendor == "AuthenticAMD":
        return FMA_NOTES["amd"]
    if vendor == "GenuineIntel":
        return FMA_NOTES["intel"]
    return FMA_NOTES["other"]


def _clock_ghz(cpu: dict) -> tuple[float, str]:
    m = re.search(r"@\s*([\d.]+)\s*GHz", cpu["model"])
    if m:
        return float(m.group(1)), "the model string"
    if "mhz" in cpu:
        return cpu["mhz"] / 1000, '/proc/cpuinfo "cpu MHz"'
    return 2.0, "unknown: 2 GHz assumed"


def nominal_peak(
    cores: int | None = None,
    simd_lanes: int | None = None,
    fma_units: int | None = None,
    ghz: float | None = None,
) -> dict:
    """The CPU's nominal fp32 peak: cores x SIMD lanes x FMA units x 2 x clock.

    Each factor is detected (and says how) unless given; fp64 is half of fp32.
    """
    cpu = cpu_info()
    flags = cpu["flags"]
    detected_lanes = (
        (16, "cpuinfo flag avx512f: 512-bit")
        if "avx512f" in flags
        else (8, "cpuinfo flag avx2/avx: 256-bit")
        if "avx" in flags
        else (4, "no avx flag: 128-bit SSE")
    )
    factors = {
        "cores": (cores, "given") if cores else _cores(),
        "simd_lanes_fp32": (simd_lanes, "given") if simd_lanes else detected_lanes,
        "fma_units": (fma_units, "given") if fma_units else _fma_units(cpu),
        "ghz": (ghz, "given") if ghz else _clock_ghz(cpu),
    }
    v = {k: f[0] for k, f in factors.items()}
    fp32 = v["cores"] * v["simd_lanes_fp32"] * v["fma_units"] * 2 * v["ghz"]
    return {
        "cpu": cpu["model"],
        "factors": {k: {"value": v, "source": s} for k, (v, s) in factors.items()},
        "gflops_fp32": fp32,
        "gflops_fp64": fp32 / 2,
    }


def machine_info(benchers: list[Bencher]) -> dict:
    """Device, driver, PoCL and library versions, CPU model (JSON-able); the
    top-level device is the first OpenCL engine's, "opencl" holds each
    OpenCL engine's device, platform and launch."""
    out = {
        "cpu": cpu_info()["model"],
        "cores": _cores()[0],
        "python": platform.python_version(),
        "numpy": np.__version__,
    }
    for mod in ("numba", "pyopencl"):
        spec = importlib.util.find_spec(mod)
        if spec is not None:
            out[mod] = __import__(mod).__version__
    for e in benchers:
        if e.kind == "opencl":
            dev = e.engine.device
            if "device" not in out:  # the first OpenCL engine's
                out["device"] = dev.name.strip()
                out["driver_version"] = dev.driver_version
                out["platform_version"] = dev.platform.version
            out.setdefault("opencl", {})[e.name] = {
                "device": dev.name.strip(),
                "platform": dev.platform.name.strip(),
                "platform_version": dev.platform.version.strip(),
                "driver_version": dev.driver_version.strip(),
                "vw": e.engine.vw,
                "local_size": e.engine.local_size,
                "launch": e.engine.launch,
            }
    return out
