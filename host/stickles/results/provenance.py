"""Provenance: what produced a run, stored with it and printed beside it.

`collect(engine)` gives a JSON-able dict: the versions of stickles, Python,
numpy, pyopencl and PoCL's wheel, the operating system, the CPU model, and
what the engine reports of itself (`engine.provenance()`: for the OpenCL
engine the platform's name and version, the device, the driver and every
kernel build's options). The store keeps one such dict per session of a run
(`Store.record_provenance`); `lines(info)` is how `stickles show` and the
sweep report print one.
"""

import platform
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__
from ..numerics import constants


def package_version(name: str) -> str | None:
    """An installed distribution's version, None if it is not installed."""
    try:
        return version(name)
    except PackageNotFoundError:
        return None


def cpu_model() -> str:
    """The CPU's model name (/proc/cpuinfo where there is one), else what the
    platform module knows."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        text = ""
    for line in text.splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "model name" and value.strip():
            return value.strip()
    return platform.processor() or platform.machine() or "unknown"


def collect(engine: Any) -> dict[str, Any]:
    """The provenance of work done now, in this process, on `engine`."""
    info: dict[str, Any] = {
        "stickles": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pyopencl": package_version("pyopencl"),
        "pocl_binary_distribution": package_version("pocl-binary-distribution"),
        "os": platform.platform(),
        "cpu": cpu_model(),
    }
    own = getattr(engine, "provenance", None)
    info.update(own() if own is not None else {"engine": type(engine).__name__})
    return info


def _options(options: str, precision: str | None) -> str:
    """A build's options, shortened for print: the recipe's -D constants
    counted (they follow from the precision and the version), the body table
    sized, the include folder left out."""
    names = set(constants(precision)) if precision in ("float32", "float64") else set()
    kept, dropped = [], 0
    for opt in options.split():
        if opt.startswith("-D") and opt[2:].partition("=")[0] in names:
            dropped += 1
        elif opt.startswith("-DSPEC_ITAB="):
            kept.append(f"-DSPEC_ITAB=<{opt.count(',') + 1} body ints>")
        elif not opt.startswith("-I"):
            kept.append(opt)
    more = f" (and {dropped} constants of the numerical recipe)" if dropped else ""
    return " ".join(kept) + more


def lines(info: dict[str, Any]) -> list[str]:
    """One provenance dict as the few lines `stickles show` prints."""
    get = info.get
    software = ", ".join(
        f"{name} {get(key)}"
        for name, key in (
            ("stickles", "stickles"),
            ("Python", "python"),
            ("numpy", "numpy"),
            ("pyopencl", "pyopencl"),
            ("pocl-binary-distribution", "pocl_binary_distribution"),
        )
        if get(key)
    )
    out = [f"software: {software}", f"machine: {get('cpu', '?')}; {get('os', '?')}"]
    if get("platform"):
        out.append(
            f"device: {get('device')} ({get('platform')}, "
            f"{get('platform_version')}; driver {get('driver_version')})"
        )
    elif get("device"):
        out.append(f"device: {get('device')}")
    for options in get("build_options", []):
        out.append(f"kernel build: {_options(options, get('precision'))}")
    return out


def summary(infos: list[dict[str, Any] | None]) -> list[str]:
    """The provenance of many runs (None: not recorded), identical ones
    together: "provenance of N runs:" and their lines, most runs first."""
    groups: dict[tuple[str, ...], int] = {}
    for info in infos:
        key = tuple(lines(info)) if info is not None else ()
        groups[key] = groups.get(key, 0) + 1
    out = []
    for key, n in sorted(groups.items(), key=lambda kv: -kv[1]):
        runs = f"{n} run{'' if n == 1 else 's'}"
        if not key:
            out.append(f"provenance of {runs}: not recorded")
        else:
            out += [f"provenance of {runs}:", *(f"  {line}" for line in key)]
    return out
