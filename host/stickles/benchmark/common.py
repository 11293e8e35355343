"""Settings shared by the bench modules."""

from collections.abc import Callable

BATCHES = (32, 256, 1024, 4096, 16384)
ENGINES = ("opencl-f32", "opencl-f64", "numpy", "numba")
# Slow engines run fewer frames (their cost is linear in frames): at most this
# many stickle-frames per timed run, and never fewer than MIN_FRAMES frames.
BUDGET = {
    "numpy": 250_000,
    "numba": 4_000_000,
    "numba-vec": 4_000_000,
    "jax": 1_000_000,
    "taichi": 4_000_000,
}
MIN_FRAMES = 30
SAMPLE = 256  # stickles recorded for the hull statistics
# FMA units per core at the detected SIMD width, by CPU (an assumption).
FMA_NOTES = {
    "zen1": (
        1,
        "assumed for AMD family 17h model < 30h (Zen/Zen+): two 128-bit FMA "
        "pipes, one 256-bit FMA per cycle",
    ),
    "amd": (2, "assumed for AMD Zen 2 or later: two FMA pipes at full width"),
    "intel": (
        2,
        "assumed for Intel: two FMA ports at full width (one on some AVX-512 "
        "Silver/Bronze parts)",
    ),
    "other": (2, "unknown CPU: two FMA units assumed"),
}

Progress = Callable[[str], None] | None
# A bench's steps: (what runs now, steps done before it, steps in all).
Steps = Callable[[str, int, int], None] | None
