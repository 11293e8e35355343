#!/usr/bin/env bash
# The kernel on an NVIDIA GPU in one short run (under 8 minutes): installs
# stickles from this checkout with pyopencl and PoCL, lists the OpenCL
# devices, verifies the kernel on the GPU in both precisions (every shipped
# body, world and NS at 120 stickles and 300 frames), benches opencl-f32 and
# opencl-f64 on the GPU against PoCL on the same machine's CPU at batch 4096,
# 65536 and 262144, and writes one JSON report (format: docs/performance.md,
# "The GPU check").
#
#     bench/gpu_check.sh [REPORT.json]      (default: gpu-check.json)
#
# Without an NVIDIA GPU (nvidia-smi lists none) it says so in one line and
# exits 0, running nothing.
set -euo pipefail
cd "$(dirname "$0")/.."
report="${1:-gpu-check.json}"

if ! gpus=$(nvidia-smi -L 2>/dev/null) || [ -z "$gpus" ]; then
  echo "gpu_check: no NVIDIA GPU here (nvidia-smi lists none); nothing run"
  exit 0
fi

start=$(date +%s)
python -m pip install --quiet . pyopencl pocl-binary-distribution
work=$(mktemp -d)
stickles devices | tee "$work/devices.txt"
for precision in float32 float64; do
  # a failing verify is recorded in the report, not the end of the check
  stickles verify --device nvidia --precision "$precision" --n 120 --frames 300 \
    | tee "$work/verify-$precision.txt" || true
done
stickles bench --devices nvidia,pocl --engines opencl-f32,opencl-f64 \
  --batch 4096,65536,262144 --frames 300 --repeat 3 --json "$work/bench.json" \
  || true

python - "$work" "$report" "$start" "$gpus" <<'PY'
import json, sys, time
from pathlib import Path

import stickles

work, report, gpus = Path(sys.argv[1]), sys.argv[2], sys.argv[4]
start = float(sys.argv[3])


def verdict(path: Path) -> dict:
    lines = path.read_text().splitlines()
    last = [line for line in lines if line.startswith(("PASS", "FAIL"))]
    return {"passed": bool(last) and last[-1].startswith("PASS"),
            "verdict": last[-1] if last else "no verdict: " + " ".join(lines[-3:])}


bench = work / "bench.json"
out = {
    "stickles": stickles.__version__,
    "gpus": gpus.splitlines(),
    "devices": (work / "devices.txt").read_text().splitlines(),
    "verify": {
        p: {"size": "--n 120 --frames 300", **verdict(work / f"verify-{p}.txt")}
        for p in ("float32", "float64")
    },
    "bench": json.loads(bench.read_text()) if bench.is_file() else None,
    "seconds": time.time() - start,
}
Path(report).write_text(json.dumps(out, indent=1))
print(f"gpu_check: wrote {report} in {out['seconds']:.0f} s")
PY
