"""The world a stickle moves in: clock, cushion, gait period, gravity, the
joints' actuator (speed and acceleration limits), rotation."""

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from .ranges import WORLD, problems
from .resources import resolve_named
from .tomlio import build, read_toml, to_table

# Peak sagittal angular velocities of human walking, rounded (rad/s; sources
# in docs/results.md): the per-joint limits of joint_speeds = "human".
HUMAN_JOINT_SPEEDS = {"hip": 4.0, "knee": 7.0, "shoulder": 2.5, "elbow": 3.5}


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
    # rad/s^2 (physics.md §2); 0: unlimited, the first-order actuator of every
    # run stored before the key existed
    max_joint_accel: float = 0.0
    # "uniform": every joint at max_joint_speed; "human": per joint group
    # (HUMAN_JOINT_SPEEDS), the other joints at max_joint_speed
    joint_speeds: Literal["uniform", "human"] = "uniform"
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

    def joint_speed(self, dof_name: str) -> float:
        """The speed limit (rad/s; 0: unlimited) of the DOF called `dof_name`:
        its joint group's under joint_speeds = "human", else max_joint_speed.

        Args:
            dof_name: A DOF's name in the body file (`left_knee`, ...).
        """
        if self.joint_speeds == "human":
            for word in dof_name.split("_"):
                if word in HUMAN_JOINT_SPEEDS:
                    return HUMAN_JOINT_SPEEDS[word]
        return self.max_joint_speed

    def joint_step(self, dof_name: str) -> float:
        """The most that DOF turns in one frame (rad, float64); inf: unlimited.

        Args:
            dof_name: A DOF's name in the body file (`left_knee`, ...).
        """
        speed = self.joint_speed(dof_name)
        if speed == 0:
            return float("inf")
        return speed * self.dt

    @property
    def accel_steps(self) -> tuple[float, float]:
        """(acc, acc2) = (a dt dt, 2 a dt dt) for a = max_joint_accel (rad per
        frame per frame, float64); (0, 0): the first-order actuator."""
        a = self.max_joint_accel
        return a * self.dt * self.dt, 2.0 * a * self.dt * self.dt

    def with_frames(self, frames: int) -> "World":
        """The same world, run for `frames` frames (for short tests and benches).

        Args:
            frames: Frames to simulate (the duration becomes frames / fps).
        """
        return dataclasses.replace(self, duration=frames / self.fps)


# Keys added after runs were first stored: left out of a world's stored table
# while at their defaults, so a world that uses none of them keeps the JSON (and
# the sweep run ids) it had before they existed.
LATER_KEYS = ("max_joint_accel", "joint_speeds")


def world_table(world: World) -> dict:
    """The world as a plain table for storing, LATER_KEYS at defaults left out."""
    default = World()
    table = to_table(world)
    for key in LATER_KEYS:
        if table[key] == getattr(default, key):
            del table[key]
    return table


def load_world(name_or_path: str | Path) -> World:
    """A shipped world by name (`rotating`, `torso-locked`, and each with
    `-unlimited`, `-torque` or `-human`) or a TOML file.

    Args:
        name_or_path: A shipped world's name, or the path of a `.toml` world file.

    Returns:
        The world, checked (a bad file raises `StickleError` naming the key).
    """
    path = resolve_named("worlds", name_or_path)
    table = read_toml(path)
    table.setdefault("name", path.stem)
    return build(World, table, str(path))
