"""llvm-mca of the kernel's frame loop in a PoCL-cached program.

    python bench/frame_mca.py PATH/stickleworld.so MCPU
    python bench/frame_mca.py PATH/parallel.bc MCPU

PATH is under POCL_CACHE_DIR after one evaluation. PoCL's parallel.bc (kept
with POCL_LEAVE_KERNEL_COMPILER_TEMP_FILES=1) is compiled here for MCPU with
`llc-14 -O3` after its target attributes are dropped, so that a build for a
CPU this machine is not (VW 16 for AVX-512 on an AVX2 machine) can be
modelled too. The frame loop is the backward jump of
`_pocl_kernel_stickleworld_workgroup` that spans the most code; its
instructions (jumps, calls and padding dropped) go to `llvm-mca -mcpu=MCPU` as
one block, and the script prints the predicted cycles per iteration (one
chunk-frame), the IPC and the block's reciprocal throughput (the cycles if
only the execution ports limited it).
"""

import re
import subprocess
import sys
import tempfile
from pathlib import Path

SKIP = re.compile(r"j\w+\s|call|nop|data16|xchg\s+%ax,%ax")


def instructions(path: str) -> list[tuple[int, str]]:
    """(address, text) of the workgroup function's instructions (AT&T)."""
    out = subprocess.run(
        ["objdump", "-d", "--no-show-raw-insn", path],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    body = out.split("<_pocl_kernel_stickleworld_workgroup>:")[1].split("\n\n")[0]
    found = []
    for line in body.splitlines():
        m = re.match(r"\s*([0-9a-f]+):\s+(.*)", line)
        if m:
            found.append((int(m.group(1), 16), m.group(2).split("#")[0].strip()))
    return found


def frame_loop(ins: list[tuple[int, str]]) -> list[str]:
    back = []
    for a, t in ins:
        m = re.match(r"j\w+\s+([0-9a-f]+)\s", t + " ")
        if m and int(m.group(1), 16) <= a:
            back.append((int(m.group(1), 16), a))
    lo, hi = max(back, key=lambda x: x[1] - x[0])
    return [t for a, t in ins if lo <= a <= hi and not SKIP.match(t)]


def compiled(bitcode: str, mcpu: str, folder: str) -> str:
    """An object file of PoCL's parallel.bc for `mcpu` (target attributes
    removed, so that llc's -mcpu decides the instruction set)."""
    ll = Path(folder) / "parallel.ll"
    subprocess.run(["llvm-dis-14", bitcode, "-o", str(ll)], check=True)
    attrs = r'"(target-cpu|target-features|tune-cpu)"="[^"]*"'
    ll.write_text(re.sub(attrs, "", ll.read_text()))
    obj = str(Path(folder) / f"{mcpu}.o")
    subprocess.run(
        ["llc-14", "-O3", f"-mcpu={mcpu}", "-filetype=obj", str(ll), "-o", obj],
        check=True,
    )
    return obj


def main(path: str, mcpu: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        if path.endswith(".bc"):
            path = compiled(path, mcpu, tmp)
        block = frame_loop(instructions(path))
    out = subprocess.run(
        ["llvm-mca", f"-mcpu={mcpu}", "-iterations=100"],
        input="\n".join(block),
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    g = dict(
        re.findall(r"^(Total Cycles|IPC|Block RThroughput):\s+([\d.]+)", out, re.M)
    )
    print(
        f"{mcpu}: {len(block)} instructions, "
        f"{float(g['Total Cycles']) / 100:.1f} cycles per iteration, IPC {g['IPC']}, "
        f"throughput bound {g['Block RThroughput']} cycles"
    )


if __name__ == "__main__":
    main(*sys.argv[1:3])
