"""The kernel build includes the first launch's compile: PoCL compiles a
kernel again for each work-group size at its first enqueue, so the engine
warms the kernel at the launch's size when it builds it, and the first real
launch compiles nothing more (its binary is already in PoCL's cache)."""

import os
import subprocess
import sys
import textwrap

import pytest

cl = pytest.importorskip("pyopencl")
from stickles.engines import opencl  # noqa: E402
from stickles.errors import StickleError  # noqa: E402

SCRIPT = textwrap.dedent(
    """
    import pathlib, sys
    from stickles.benchmark import paper_genomes
    from stickles.body import load_body
    from stickles.engines.base import Job
    from stickles.engines.layout import pack
    from stickles.engines.opencl import OpenCLEngine
    from stickles.world import load_world

    cache = pathlib.Path(sys.argv[1])
    def binaries():
        return sorted(str(p.relative_to(cache)) for p in cache.rglob("*.so"))

    body = load_body("stickle")
    job = Job(paper_genomes(20, body, 3, 0), body, load_world("rotating"))
    engine = OpenCLEngine("float32")
    engine.program(pack([job], engine.precision, engine.vw))
    print(engine.last_build_seconds > 0, engine.local_size)
    print(*binaries(), sep=",")
    engine.evaluate(job)
    print(engine.last_build_seconds == 0)
    print(*binaries(), sep=",")
    """
)


def _pocl() -> bool:
    try:
        return "portable computing language" in (
            opencl.select_device().platform.name.lower()
        )
    except StickleError:
        return False


@pytest.mark.skipif(not _pocl(), reason="PoCL is not the default OpenCL device")
def test_the_build_compiles_the_first_launchs_work_group_size(tmp_path):
    env = dict(os.environ, POCL_CACHE_DIR=str(tmp_path))
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(tmp_path)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
    ).stdout.splitlines()
    built, local_size = out[0].split()
    after_build, cached, after_launch = out[1].split(","), out[2], out[3].split(",")
    assert built == "True" and cached == "True"
    # one binary, specialised for the launch's work-group size (PoCL names
    # its folder by the local sizes), before any stickle was evaluated
    assert len(after_build) == 1 and f"/{local_size}-1-1-" in after_build[0]
    assert after_launch == after_build  # the first launch compiled nothing
