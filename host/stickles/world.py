"""The world a stickle moves in: clock, cushion, gait period, gravity, joint
speed limit, rotation."""

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from .ranges import WORLD, problems
from .resources import resolve_named
from .tomlio import build, read_toml


@dataclass(frozen=True)
class World:
    """Frozen parameters of Stickleworld (docs/physics.md §3); the range of
    each number is in stickles.ranges.WORLD."""

    name: str = "rotating"
    fps: int = 60  # paper: "15 seconds at 60 frames/second"
    duration: float = 15.0  # s, paper: "15 seconds"
    cushion: float = 0.02  # m, T: paper's "small but positive" contact tolerance
    period: float = 1.0  # s, P: gait period of the controller's first harmonic
    gravity: float = 9.81  # m/s^2, g0 of the toppling rate
    # rad/s, the actuator's bound (physics.md §2); 0: unlimited, the paper's
    # literal kinematic joints and every run stored before the limit existed
    max_joint_speed: float = 0.0
    rotation: bool = True  # false: the paper's red, torso-locked world

    def check(self) -> list[tuple[str, str]]:
        out = problems(self, WORLD)
        if not out and self.frames < 1:
            out.append(("duration", "must last at least one frame"))
        return out

    @property
    def frames(self) -> int:
        """Number of simulated frames after t = 0."""
        return round(self.duration * self.fps)

    @property
    def dt(self) -> float:
        return 1.0 / self.fps

    @property
    def joint_step(self) -> float:
        """The most a joint turns in one frame (rad, float64); inf: unlimited."""
        if self.max_joint_speed == 0:
            return float("inf")
        return self.max_joint_speed * self.dt

    def with_frames(self, frames: int) -> "World":
        """The same world, run for `frames` frames (for short tests and benches)."""
        return dataclasses.replace(self, duration=frames / self.fps)


def load_world(name_or_path: str | Path) -> World:
    """A shipped world by name (`rotating`, `torso-locked`, `rotating-unlimited`,
    `torso-locked-unlimited`) or a TOML file."""
    path = resolve_named("worlds", name_or_path)
    table = read_toml(path)
    table.setdefault("name", path.stem)
    return build(World, table, str(path))
