"""The documented range of every number in a body, world, experiment or sweep file.

A value outside its range (NaN and infinities included) is refused where the
file is read, in one line naming the file and the key. The ranges keep every
sum the engines and the host form (total mass, reach, frames) far from
overflow in float32, and are generous for anything physically sensible:

    body    length       1e-3 .. 100 m         mass     1e-3 .. 1e4 kg
            offset       -100 .. 100 m each    direction -1e3 .. 1e3 each, norm >= 1e-6
            bones        at most 1000
    world   fps          1 .. 10000            duration 0 < d <= 86400 s
            cushion      1e-6 .. 1 m           period   1e-3 .. 3600 s
            gravity      1e-3 .. 1000 m/s^2
            max_joint_speed 0 .. 1e4 rad/s  max_joint_accel 0 .. 1e6 rad/s^2
    ga      mutation     0 .. 100              diversity 0 .. 100
            initial_population 1 .. 1e6        top_k    1 .. 1000
    controller ns        1 .. 1000
    experiment generations 1 .. 1e6            seed     0 .. 2**63 - 1
    command line --frames 1 .. 1e9  --repeat 1 .. 1e4  --n 1 .. 1e7  --top 0 .. 1e6

The memory and time an evaluation needs (frames x stickles x vertices) are
checked separately, before it starts (stickles.limits).
"""

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Range:
    """lo <= value <= hi (lo < value where open_lo); unit for messages."""

    lo: float
    hi: float
    unit: str = ""
    open_lo: bool = False

    def problem(self, value: float) -> str | None:
        """Why `value` is out of range, or None when it is in range."""
        if isinstance(value, float) and not math.isfinite(value):
            return f"must be a finite number, got {value}"
        low_ok = value > self.lo if self.open_lo else value >= self.lo
        if low_ok and value <= self.hi:
            return None
        unit = f" {self.unit}" if self.unit else ""
        low = f"> {self.lo:g}" if self.open_lo else f">= {self.lo:g}"
        return f"must be {low} and <= {self.hi:g}{unit}, got {_short(value)}"


BONE = {
    "length": Range(1e-3, 100.0, "m"),
    "mass": Range(1e-3, 1e4, "kg"),
    "offset": Range(-100.0, 100.0, "m"),
    "direction": Range(-1e3, 1e3),
}
MIN_DIRECTION_NORM = 1e-6
MAX_BONES = 1000

# One entry per numeric World field; a new field gets its line here.
WORLD = {
    "fps": Range(1, 10_000, "frames/s"),
    "duration": Range(0.0, 86_400.0, "s", open_lo=True),
    "cushion": Range(1e-6, 1.0, "m"),
    "period": Range(1e-3, 3600.0, "s"),
    "gravity": Range(1e-3, 1000.0, "m/s^2"),
    # 0: unlimited (the literal physics); a human joint turns a few rad/s
    "max_joint_speed": Range(0.0, 10_000.0, "rad/s"),
    # 0: unlimited (first order); a human joint reaches 10-100s of rad/s^2
    "max_joint_accel": Range(0.0, 1e6, "rad/s^2"),
}

GA = {
    "initial_population": Range(1, 1_000_000),
    "top_k": Range(1, 1000),
    "mutation": Range(0.0, 100.0),
    "diversity": Range(0.0, 100.0),
}
CONTROLLER = {"ns": Range(1, 1000)}
EXPERIMENT = {"generations": Range(1, 1_000_000)}


def _short(value: float) -> str:
    """`value` as %g, or an integer too big for a float in scientific form."""
    if isinstance(value, int) and abs(value) >= 10**16:
        return f"{'-' if value < 0 else ''}about 1e{len(str(abs(value))) - 1}"
    return f"{value:g}"


def problems(obj: object, table: dict[str, Range]) -> list[tuple[str, str]]:
    """(key, problem) for each attribute of `obj` named in `table` that is out
    of its range."""
    out = []
    for key, rng in table.items():
        problem = rng.problem(getattr(obj, key))
        if problem is not None:
            out.append((key, problem))
    return out


# The command line's counts, by option (stickles bench, verify and replay;
# --ns is CONTROLLER's): a frame count is capped apart (stickles.limits).
CLI = {
    "--frames": Range(1, 1e9),
    "--repeat": Range(1, 10_000),
    "--n": Range(1, 1e7),
    "--top": Range(0, 1e6),
}
