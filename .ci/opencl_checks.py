"""The kernel on each OpenCL implementation the package index holds (PoCL,
and the `intel` and `oclgrind` extras), sized to add about three minutes to CI
on a 2-core machine:

* `stickles verify` in both precisions on PoCL and on Intel's CPU runtime:
  every shipped body, world and NS (120 cases), one stickle a case over 20
  frames (about 15 s a run where the compiled kernels are cached, a minute
  where Intel's compiler builds them); the bar is bit-identity, but for a
  device without float64 (cl_khr_fp64; Intel's runtime on some CPUs), whose
  float64 run the engine refuses and the check reports as not run.
* a reduced verify under Oclgrind, the simulator that checks every memory
  access, with its API and data-race checks on, at every vector width the
  kernel builds (--vw), and its uninitialised-read check at VW 1 (Oclgrind
  21.10's uninitialised-value plugin crashes the simulator, a segmentation
  fault, on the kernel's vector builds), in float32 and, at VW 1 and 4,
  float64 (about 30 s in all); the check fails on any error Oclgrind
  prints, as well as on a verify that does not pass.

    python .ci/opencl_checks.py [--only pocl|intel|oclgrind]

Prints each run's verdict and exits 1 on the first failing one.
"""

import argparse
import os
import re
import subprocess
import sys
import time

from stickles.engines.opencl import VECTOR_WIDTHS

RUNTIMES = ("pocl", "intel")
EVERY_CASE = ["--n", "120", "--frames", "20"]
# two bodies (one asymmetric), a world of each kind of joint limit, two NS:
# 8 cases, 4 stickles each (lanes beyond a batch are padding, also checked)
OCLGRIND = [
    "--n", "32", "--frames", "12",
    "--body", "stickle", "--body", "asym-leg",
    "--world", "rotating", "--world", "torso-locked-human",
    "--ns", "2", "--ns", "15",
]  # fmt: skip
NO_FP64 = "has no float64"  # the engine's refusal (stickles.engines.opencl)
CHECKS = {"OCLGRIND_CHECK_API": "1", "OCLGRIND_DATA_RACES": "1"}
SCALAR_CHECKS = {**CHECKS, "OCLGRIND_UNINITIALIZED": "1"}  # VW 1 only
# what Oclgrind prints for an error it finds (its API check's header, an
# out-of-bounds access, a race, a read of an uninitialised value)
OCLGRIND_ERROR = re.compile(
    r"Oclgrind - |Invalid (read|write)|data race|[Uu]ninitiali[sz]ed|"
    r"Oclgrind: .*(error|fail)"
)


def run(label: str, args: list[str], env: dict[str, str]) -> bool:
    """One `stickles verify`; True when it passes and Oclgrind said nothing.
    The first error Oclgrind prints ends the run (a broken index would print
    one for every access)."""
    cmd = [sys.executable, "-m", "stickles", "verify", *args]
    t0 = time.perf_counter()
    child = subprocess.Popen(
        cmd,
        env={**os.environ, **env},
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    assert child.stdout is not None
    lines: list[str] = []
    error = None
    for line in child.stdout:
        lines.append(line.rstrip("\n"))
        if OCLGRIND_ERROR.search(line):
            error = lines[-1]
            child.kill()
            break
    code = child.wait()
    tail = [*lines[-12:], *child.stdout.read().splitlines()[:12]]
    verdict = [line for line in lines if line.startswith(("PASS", "FAIL"))]
    seconds = time.perf_counter() - t0
    said = f"Oclgrind: {error.strip()}" if error else " ".join(verdict) or "no verdict"
    if error is None and code != 0 and any(NO_FP64 in line for line in lines):
        # the one exception to bit-identity: no float64 to be identical in
        print(f"{label}: not run, the device has no float64 (cl_khr_fp64)")
        return True
    print(f"{label}: {said} ({seconds:.0f} s)", flush=True)
    if error is None and code != 0:
        print("\n".join(tail), flush=True)
    return error is None and code == 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", choices=(*RUNTIMES, "oclgrind"))
    only = parser.parse_args().only
    runs = [
        (f"{d} {p}", ["--device", d, "--precision", p, *EVERY_CASE], {})
        for d in RUNTIMES
        if only in (None, d)
        for p in ("float32", "float64")
    ]
    if only in (None, "oclgrind"):
        runs += [
            (
                f"oclgrind float32 VW={vw}",
                ["--device", "oclgrind", "--precision", "float32", "--vw", str(vw)]
                + OCLGRIND,
                SCALAR_CHECKS if vw == 1 else CHECKS,
            )
            for vw in VECTOR_WIDTHS
        ]
        runs += [
            (
                f"oclgrind float64 VW={vw}",
                ["--device", "oclgrind", "--precision", "float64", "--vw", str(vw)]
                + OCLGRIND,
                SCALAR_CHECKS if vw == 1 else CHECKS,
            )
            for vw in (1, 4)
        ]
    for label, args, env in runs:
        if not run(label, args, env):
            print(f"{label}: failed", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
