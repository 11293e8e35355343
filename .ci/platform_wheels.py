"""Every requirement of the wheel that is active on a target platform has a
wheel for that platform.

pip's --platform does not evaluate a requirement's markers for the target, so
each requirement's marker is evaluated here with packaging.markers against the
target's environment, and each active one is fetched alone with
`pip download --no-deps --only-binary=:all: --platform ...`. Needs the
network.

    python .ci/platform_wheels.py dist/stickles-*.whl [--python 3.11]

Prints one line per target and requirement; exits 1 if any active
requirement has no wheel for its target.
"""

import argparse
import email.parser
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from packaging.requirements import Requirement

# target: (pip --platform tags, the marker environment there)
TARGETS = {
    "manylinux aarch64": (
        ["manylinux_2_28_aarch64", "manylinux2014_aarch64"],
        {
            "sys_platform": "linux",
            "platform_system": "Linux",
            "platform_machine": "aarch64",
            "os_name": "posix",
        },
    ),
    "macOS arm64": (
        ["macosx_14_0_arm64"],
        {
            "sys_platform": "darwin",
            "platform_system": "Darwin",
            "platform_machine": "arm64",
            "os_name": "posix",
        },
    ),
    "win_amd64": (
        ["win_amd64"],
        {
            "sys_platform": "win32",
            "platform_system": "Windows",
            "platform_machine": "AMD64",
            "os_name": "nt",
        },
    ),
}


def requirements(wheel: Path) -> list[Requirement]:
    """The wheel's Requires-Dist without extras' requirements."""
    with zipfile.ZipFile(wheel) as z:
        name = next(n for n in z.namelist() if n.endswith(".dist-info/METADATA"))
        meta = email.parser.Parser().parsestr(z.read(name).decode())
    reqs = [Requirement(r) for r in meta.get_all("Requires-Dist") or []]
    return [r for r in reqs if r.marker is None or "extra" not in str(r.marker)]


def resolve(req: Requirement, tags: list[str], python: str) -> str | None:
    """The wheel pip picks for `req` on the target, None if there is none."""
    with tempfile.TemporaryDirectory() as d:
        req = Requirement(str(req))
        req.marker = None
        cmd = [
            sys.executable,
            "-m",
            "pip",
            "download",
            "--quiet",
            "--no-deps",
            "--only-binary=:all:",
            "--python-version",
            python,
            "-d",
            d,
        ]
        for tag in tags:
            cmd += ["--platform", tag]
        done = subprocess.run(cmd + [str(req)], capture_output=True, text=True)
        files = [p.name for p in Path(d).glob("*.whl")]
        return files[0] if done.returncode == 0 and files else None


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("wheel", type=Path)
    parser.add_argument("--python", default="3.11")
    args = parser.parse_args()
    missing = 0
    for target, (tags, env) in TARGETS.items():
        env = {
            **env,
            "python_version": args.python,
            "python_full_version": f"{args.python}.0",
            "implementation_name": "cpython",
            "platform_python_implementation": "CPython",
            "extra": "",
        }
        for req in requirements(args.wheel):
            if req.marker is not None and not req.marker.evaluate(env):
                print(f"{target}: {req.name}: not required ({req.marker})")
                continue
            found = resolve(req, tags, args.python)
            missing += found is None
            print(f"{target}: {req.name}: {found or 'NO WHEEL'}", flush=True)
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main())
