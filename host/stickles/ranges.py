"""The documented range of every number in a file read and on the command line.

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
            elite        at least 0 (at most top_k)
    cma_es  population   at least 2            sigma0   > 0
    openai_es population even, at least 2      sigma, learning_rate > 0
    qd      x_bins, y_bins 1 .. 1000           emitters, batch_size 1 .. 10000
            sigma        > 0
    controller ns        1 .. 1000
    experiment generations 1 .. 1e6            seed     0 .. 2**63 - 1
    sweep   seeds        at least 1 (a count) or a list of seeds
    claims  alpha, share in (0, 1)             margin > 0, ratio_margin > 1
    command line --frames 1 .. 1e9  --repeat 1 .. 1e4  --n at least 1
             --top at least 0, --shard-runs at least 1, --port 0 .. 65535,
             --every a finite number of seconds > 0

A whole number typed by a user (`--elite 12`, `--generation 3-7`, `--index
5`) is ASCII digits, read by `typed_whole` alone: `str.isdigit` also takes
superscripts and other scripts' digits.

The memory and time an evaluation needs (frames x stickles x vertices) are
checked separately, before it starts (stickles.limits).
"""

import math
import re
from dataclasses import dataclass

from .errors import StickleError

MAX_INT = 2**63 - 1  # SQLite's (and numpy's int64) largest integer
DIGITS = re.compile(r"[0-9]{1,19}")  # a whole number as typed, up to MAX_INT's


def typed_whole(text: str) -> int | None:
    """`text` (spaces around it aside) as a whole number >= 0 if it is 1 to
    19 ASCII digits, else None."""
    return int(text) if DIGITS.fullmatch(text.strip()) else None


@dataclass(frozen=True)
class Range:
    """lo <= value <= hi (lo < value where open_lo, value < hi where open_hi).

    Worded `>= lo and <= hi`, or `in lo .. hi` (an integer's span; `in (lo,
    hi)` when open) where span; without hi, a count is `at least lo` and an
    open lower bound `a finite number > lo`. unit (or a note) follows."""

    lo: float = -math.inf
    hi: float = math.inf
    unit: str = ""
    open_lo: bool = False
    open_hi: bool = False
    span: bool = False
    even: bool = False  # an even integer (a population of antithetic pairs)

    @property
    def text(self) -> str:
        """The range as a message words it: `>= 1e-06 and <= 1 m`."""
        unit = f" {self.unit}" if self.unit else ""
        lo, hi = _bound(self.lo), _bound(self.hi)
        if self.span and self.open_lo and self.open_hi:
            text = f"in ({lo}, {hi})"
        elif self.span:
            text = f"in {lo} .. {hi}"
        elif math.isinf(self.hi) and math.isinf(self.lo):
            text = "a finite number"
        elif math.isinf(self.hi):
            text = f"a finite number > {lo}" if self.open_lo else f"at least {lo}"
        else:
            text = f"{'>' if self.open_lo else '>='} {lo} and <= {hi}"
        return ("even and " if self.even else "") + text + unit

    def problem(self, value: float) -> str | None:
        """Why `value` is out of range, or None when it is in range."""
        if isinstance(value, float) and not math.isfinite(value):
            text = self.text if self.text.startswith("a finite") else "a finite number"
            return f"must be {text}, got {value}"
        low_ok = value > self.lo if self.open_lo else value >= self.lo
        high_ok = value < self.hi if self.open_hi else value <= self.hi
        if low_ok and high_ok and not (self.even and value % 2):
            return None
        return f"must be {self.text}, got {_short(value)}"


BONE = {
    "length": Range(1e-3, 100.0, "m"),
    "mass": Range(1e-3, 1e4, "kg"),
    "offset": Range(-100.0, 100.0, "m"),
    "direction": Range(-1e3, 1e3),
}
MIN_DIRECTION_NORM = 1e-6
DOF = {"lo": Range(), "neutral": Range(), "hi": Range()}  # and -180 .. 180 in order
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
    "elite": Range(0),  # and at most top_k
}
CONTROLLER = {"ns": Range(1, 1000)}
SEED = Range(0, MAX_INT, span=True)
EXPERIMENT = {"seed": SEED, "generations": Range(1, 1_000_000)}

POSITIVE = Range(0.0, open_lo=True)
CMA_ES = {"population": Range(2), "sigma0": POSITIVE}
OPENAI_ES = {
    "population": Range(2, even=True),
    "sigma": POSITIVE,
    "learning_rate": POSITIVE,
}
QD = {
    "x_bins": Range(1, 1000, span=True),
    "y_bins": Range(1, 1000, span=True),
    "emitters": Range(1, 10_000, span=True),
    "batch_size": Range(1, 10_000, span=True),
    "sigma": POSITIVE,
}
SWEEP_SEEDS = Range(1)  # `seeds = N`: seeds 0 .. N - 1
SHARE = Range(0.0, 1.0, open_lo=True, open_hi=True, span=True)
CLAIMS = {"alpha": SHARE}
CLAIM = {
    "margin": POSITIVE,
    "ratio_margin": Range(1.0, open_lo=True),
    "at_least": Range(),
    "at_most": Range(),
    "share": SHARE,
}
ENV_COUNT = Range(1, MAX_INT)  # a STICKLES_MAX_* environment variable
TOP = Range(0, unit="(0: all)")  # --top: each generation's N best
SHARD_RUNS = Range(1)  # --shard-runs
FRAME_STEP = Range(1)  # an animation's simulation frames per image


def _bound(bound: float) -> str:
    """A range's bound as %g; MAX_INT as 2**63 - 1."""
    return "2**63 - 1" if bound == MAX_INT else f"{bound:g}"


def _short(value: float) -> str:
    """`value` as Python writes it, or an integer too big for a float in
    scientific form."""
    if isinstance(value, int) and abs(value) >= 10**16:
        return f"{'-' if value < 0 else ''}about 1e{len(str(abs(value))) - 1}"
    return repr(value)


def problems(obj: object, table: dict[str, Range]) -> list[tuple[str, str]]:
    """(key, problem) for each attribute of `obj` named in `table` that is out
    of its range (each number of a vector; None, an optional value left out,
    is in range)."""
    out = []
    for key, rng in table.items():
        value = getattr(obj, key)
        values = value if isinstance(value, tuple) else (value,)  # a vector: each
        found = (rng.problem(v) for v in values if v is not None)
        problem = next((p for p in found if p is not None), None)
        if problem is not None:
            out.append((key, problem))
    return out


# The command line's numbers, by option (stickles bench, verify, replay,
# sweep run, status and serve; --ns is CONTROLLER's): a frame count is capped
# apart (stickles.limits).
CLI = {
    "--frames": Range(1, 1e9),
    "--repeat": Range(1, 10_000),
    "--n": Range(1),  # its memory is checked apart (stickles.limits)
    "--top": TOP,
    "--shard-runs": SHARD_RUNS,
    "--port": Range(0, 65_535, "(0: any free one)", span=True),
    "--every": Range(0.0, unit="s", open_lo=True),
}


def check_option(
    option: str, value: float | None, allowed: Range | None = None
) -> None:
    """Refuse a command-line value out of range in one line naming the
    option (`--top must be at least 0, got -1`); None (not given) passes.
    allowed: the option's range (default: its entry in CLI)."""
    allowed = CLI[option] if allowed is None else allowed
    problem = None if value is None else allowed.problem(value)
    if problem is not None:
        raise StickleError(f"{option} {problem}")
