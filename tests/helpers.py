"""Small, engine-independent helpers for the physics and body tests.

Everything here is a straightforward float64 recomputation from docs/physics.md
(rotation matrices, forward kinematics, centre of mass, a toppling step), written
independently of the engines so that the tests compare two implementations.
"""

import base64
import io
import json
import math
import os
import re
import zlib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rich.console import Console

from stickles.benchmark.engines import peer_engine, peer_status
from stickles.body import Body
from stickles.cli import main
from stickles.engines.base import Job, State
from stickles.engines.inputs import joint_targets
from stickles.numerics import dtype_of
from stickles.replay.page import DATA_ID
from stickles.world import World

# Tolerances per working precision, with the worst case measured on the numpy
# reference engine over the tests' ranges (shipped bodies, both worlds, up to
# 120 frames, amplitudes up to 3, NS up to 4). Another engine that follows
# docs/physics.md bit for bit measures the same.
TOL = {
    # Height of the lowest vertex above z = 0 (m): the spec's 1e-9 in float64;
    # float32 allows ~8 ulp at 1 m. Measured: exactly 0 in both.
    "ground": {"float64": 1e-9, "float32": 1e-6},
    # Relative change of a bone length (or an offset connector). R is never
    # re-orthonormalised and world positions grow as the stickle travels, so
    # rounding accumulates with the frames. Measured: 4e-15 (float64), 2.5e-6
    # (float32); over the full 900 frames 4e-14 and 3.2e-5.
    "length": {"float64": 1e-12, "float32": 2e-5},
    # Joint angle beyond [lo, hi] (rad): the limits rounded to the precision.
    # Measured: 0 (float64), 8.7e-8 (float32: float32(π) > π).
    "angle": {"float64": 1e-12, "float32": 1e-6},
    # Recorded vertices against an independent float64 forward kinematics (m).
    # Measured: 4.6e-15 (float64), 1.5e-6 (float32).
    "fk": {"float64": 1e-12, "float32": 2e-5},
    # Horizontal slip of a single contact point within a frame, and the mean
    # slip of several (m), absolute. Measured: 1.8e-15 (float64), 7.2e-7
    # (float32): a few ulp of positions a few metres from the origin.
    "slip": {"float64": 1e-12, "float32": 1e-5},
    # Fitness against the centre of mass recomputed from the recorded vertices
    # (m). Measured: 0 (float64), 7e-7 (float32).
    "fitness": {"float64": 1e-12, "float32": 1e-5},
    # Host joint angles against the paper's formula evaluated directly with
    # np.sin (rad). Measured: 1.1e-13 (float64: np.sin of arguments up to
    # ~60 rad), 1.6e-6 (float32: rounded tables, NS terms).
    "controller": {"float64": 1e-11, "float32": 2e-5},
    # One toppling step against the independent float64 recomputation:
    # positions (m), rotation matrix entries and angles (rad).
    # Measured: 2.2e-16 (float64), 1.7e-7 (float32).
    "topple": {"float64": 1e-12, "float32": 2e-6},
}


def tol(kind: str, precision: str) -> float:
    """The tolerance `kind` (a key of TOL) for `precision`."""
    return TOL[kind][precision]


# --------------------------------------------------------------------------
# Jobs and genomes


def random_genomes(
    rng: np.random.Generator, batch: int, n_dof: int, ns: int, amplitude: float
) -> np.ndarray:
    """Genomes (batch, n_dof, ns, 2): amplitudes in [-amplitude, amplitude],
    phases in [0, 1) turns."""
    g = np.empty((batch, n_dof, ns, 2))
    g[..., 0] = rng.uniform(-amplitude, amplitude, (batch, n_dof, ns))
    g[..., 1] = rng.uniform(0.0, 1.0, (batch, n_dof, ns))
    return g


def zero_job(body: Body, world: World, batch: int = 1, ns: int = 1) -> Job:
    """A job whose stickles all hold their neutral pose, all recorded."""
    return Job(np.zeros((batch, body.n_dof, ns, 2)), body, world, tuple(range(batch)))


def tilted_state(job: Job, precision: str, R: np.ndarray, pxy=(0.0, 0.0)) -> State:
    """A hand-made state at frame 0 with torso orientation R (3, 3) for every
    stickle, pelvis at (pxy, 0) and no contacts.

    Without contacts the first frame's friction step does nothing; the frame
    then snaps, finds the contacts and topples from the given orientation.
    """
    dt = dtype_of(precision)
    b, nv = job.batch, job.body.n_vertices
    p = np.zeros((b, 3), dtype=dt)
    p[:, 0], p[:, 1] = pxy
    return State(
        frame=0,
        p=p,
        R=np.broadcast_to(np.asarray(R, dtype=dt), (b, 3, 3)).copy(),
        w=np.zeros((b, nv, 3), dtype=dt),
        contact=np.zeros((b, nv), dtype=bool),
        com0=np.zeros(b, dtype=dt),
        theta=joint_targets(job.genomes, job.body, job.world, precision)[:, 0],
        omega=np.zeros((b, job.body.n_dof), dtype=dt),
    )


# --------------------------------------------------------------------------
# Geometry in float64


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Right-handed rotation about the unit vector `axis` (Rodrigues' formula)."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def elementary(axis: int, theta: np.ndarray) -> np.ndarray:
    """Rot(axis, θ) as (..., 3, 3) matrices for an array of angles."""
    theta = np.asarray(theta, dtype=np.float64)
    c, s = np.cos(theta), np.sin(theta)
    m = np.zeros(theta.shape + (3, 3))
    i, j = ((1, 2), (2, 0), (0, 1))[axis]
    m[..., axis, axis] = 1.0
    m[..., i, i] = c
    m[..., j, j] = c
    m[..., j, i] = s
    m[..., i, j] = -s
    return m


def axis_angle(M: np.ndarray) -> tuple[np.ndarray, float]:
    """Unit axis and angle (rad, in [0, π)) of a rotation matrix, well
    conditioned for small angles (from the skew part)."""
    w = 0.5 * np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]])
    s = np.linalg.norm(w)
    c = 0.5 * (np.trace(M) - 1.0)
    return w / s, math.atan2(s, c)


def forward_kinematics(body: Body, R: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Vertex offsets from the pelvis (..., n_vertices, 3), float64.

    R: (..., 3, 3) torso orientation; angles: (..., n_dof) radians. Plain matrix
    products, F_b = F_parent · Rot(axis_1, θ_1) · ..., independent of the
    engines' column recipe.
    """
    R = np.asarray(R, dtype=np.float64)
    angles = np.asarray(angles, dtype=np.float64)
    lead = np.broadcast_shapes(R.shape[:-2], angles.shape[:-1])
    r = np.zeros(lead + (body.n_vertices, 3))
    frames = []
    for bone in body.bones:
        if bone.parent < 0:
            F = np.broadcast_to(R, lead + (3, 3))
        else:
            Fp = frames[bone.parent]
            if bone.start != bone.base:
                r[..., bone.start, :] = r[..., bone.base, :] + Fp @ np.array(
                    bone.offset
                )
            F = Fp
            index = [j for j, d in enumerate(body.dofs) if d.bone == len(frames)]
            for j in index:
                F = F @ elementary(body.dofs[j].axis, angles[..., j])
        frames.append(F)
        ld = bone.length * np.array(bone.direction)
        r[..., bone.end, :] = r[..., bone.start, :] + F @ ld
    return r


def neutral_angles(body: Body) -> np.ndarray:
    """The neutral pose (n_dof,) in radians."""
    return np.radians([d.neutral for d in body.dofs])


def torso_rotation(body: Body, vertices: np.ndarray) -> np.ndarray:
    """The torso orientation (..., 3, 3) that best maps the torso-rigid vertices
    (root start and end, and offset attachment points on the root) from the
    body frame to `vertices` (..., n_vertices, 3): Kabsch with a proper rotation.
    """
    root = body.bones[0]
    rest = {root.start: np.zeros(3), root.end: root.length * np.array(root.direction)}
    for b in body.bones[1:]:
        if b.parent == 0 and b.start != b.base:
            rest[b.start] = rest[b.base] + np.array(b.offset)
    idx = sorted(rest)
    X = np.array([rest[v] for v in idx])  # (m, 3)
    Y = np.asarray(vertices, dtype=np.float64)[..., idx, :]
    Y = Y - Y[..., :1, :]
    X = X - X[:1]
    Hm = np.einsum("...mi,mj->...ij", Y, X)
    U, _, Vt = np.linalg.svd(Hm)
    d = np.sign(np.linalg.det(U @ Vt))
    D = np.zeros(d.shape + (3, 3))
    D[..., 0, 0] = 1.0
    D[..., 1, 1] = 1.0
    D[..., 2, 2] = d
    return U @ D @ Vt


def com_weights(body: Body) -> np.ndarray:
    """m_b = 0.5 · mass_b / Σ mass (float64), per bone."""
    total = math.fsum(b.mass for b in body.bones)
    return np.array([0.5 * b.mass / total for b in body.bones])


def centre_of_mass(body: Body, vertices: np.ndarray) -> np.ndarray:
    """Σ_b m_b (v_start + v_end) over (..., n_vertices, 3) -> (..., 3)."""
    v = np.asarray(vertices, dtype=np.float64)
    out = np.zeros(v.shape[:-2] + (3,))
    for m, b in zip(com_weights(body), body.bones, strict=True):
        out = out + m * (v[..., b.start, :] + v[..., b.end, :])
    return out


def rigid_pairs(body: Body) -> tuple[np.ndarray, np.ndarray]:
    """Vertex pairs (k, 2) that are rigidly joined, and their lengths (k,):
    every bone (start, end) and every offset connector (base, start)."""
    pairs, lengths = [], []
    for b in body.bones:
        if b.base >= 0 and b.base != b.start:
            pairs.append((b.base, b.start))
            lengths.append(math.sqrt(sum(x * x for x in b.offset)))
        pairs.append((b.start, b.end))
        lengths.append(b.length)
    assert sorted(pairs) == sorted(body.segments())
    return np.array(pairs), np.array(lengths)


def fall(
    world: World, body: Body, w: np.ndarray, R: np.ndarray, pivot_xy: np.ndarray
) -> dict[str, Any]:
    """One toppling step of docs/physics.md §4 about a known ground point.

    w: (n_vertices, 3) world vertices before the fall (already snapped); R the
    torso orientation; pivot_xy the nearest hull point in world x, y. The body
    turns about the horizontal axis through (pivot, 0) perpendicular to the
    direction from the pivot to the centre of mass, by
    φ = min(sqrt(g0 / L) · (δ / L) · dt, H / L), and is snapped again.
    Returns the axis, φ, δ, H, L, the uncapped rate, M, the new R and vertices.
    """
    g = centre_of_mass(body, w)
    d = g[:2] - pivot_xy
    delta = float(np.hypot(d[0], d[1]))
    h = d / delta
    axis = np.array([-h[1], h[0], 0.0])  # z × h: the COM moves along +h, down
    H = float(g[2])
    L = math.sqrt(delta * delta + H * H)
    rate = math.sqrt(world.gravity / L) * (delta / L) * world.dt
    phi = min(rate, H / L)
    M = rotation(axis, phi)
    pivot = np.array([pivot_xy[0], pivot_xy[1], 0.0])
    w1 = pivot + (w - pivot) @ M.T
    w1[:, 2] -= w1[:, 2].min()
    return {
        "axis": axis,
        "phi": phi,
        "delta": delta,
        "H": H,
        "L": L,
        "rate": rate,
        "cap": H / L,
        "M": M,
        "R": M @ R,
        "w": w1,
    }


# --------------------------------------------------------------------------
# Body files


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as TOML")


def body_toml(table: dict[str, Any]) -> str:
    """A body table ({'name': ..., 'bone': [{..., 'dof': [{...}]}]}) as TOML."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in table.items() if k != "bone"]
    for bone in table.get("bone", []):
        lines += ["", "[[bone]]"]
        lines += [f"{k} = {_toml_value(v)}" for k, v in bone.items() if k != "dof"]
        for dof in bone.get("dof", []):
            lines.append("  [[bone.dof]]")
            lines += [f"  {k} = {_toml_value(v)}" for k, v in dof.items()]
    return "\n".join(lines) + "\n"


def write_body(path: Path, table: dict[str, Any]) -> Path:
    """Write a body table as a TOML file and return its path."""
    path.write_text(body_toml(table))
    return path


def fixed_dof(name: str, axis: str = "y", angle: float = 0.0, group="left_leg"):
    """A DOF table held at `angle` degrees (lo = neutral = hi)."""
    return {
        "name": name,
        "axis": axis,
        "lo": angle,
        "neutral": angle,
        "hi": angle,
        "group": group,
    }


# --------------------------------------------------------------------------
# The command line


def run_cli(capsys, *args) -> tuple[int, str, str]:
    """(exit status, stdout, stderr) of `stickles ARGS` run in this process."""
    with pytest.raises(SystemExit) as info:
        main([str(a) for a in args])
    out, err = capsys.readouterr()
    return info.value.code, out, err


def one_error(code: int, err: str, *needles: str) -> str:
    """Assert exit status 2 and one `error:` line holding every needle (no
    traceback); returns the line."""
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


def quiet() -> Console:
    """A console that prints nowhere (for evolve, sweeps and reports)."""
    return Console(file=io.StringIO(), width=200)


def cannot_run_here(reason: str) -> None:
    """Skip a test that this machine cannot run; under CI (`CI` set), where
    every test must run, fail instead, so that a gap cannot pass green."""
    if os.environ.get("CI"):
        pytest.fail(f"{reason} (CI runs every test)", pytrace=False)
    pytest.skip(reason)


def peer(kind: str, precision: str, fast: bool = False):
    """A CPU peer's engine (bench/peers, found through its entry point), or a
    skip (under CI a failure) naming why this Python cannot run it."""
    why = peer_status()[kind]
    if why != "available":
        cannot_run_here(f"the {kind} peer: {why}")
    return peer_engine(kind, precision, fast)


# --------------------------------------------------------------------------
# Replay pages


def page_data(path) -> dict:
    """The JSON data embedded in a replay page."""
    text = path.read_text(encoding="utf-8")
    m = re.search(
        rf'<script type="application/json" id="{DATA_ID}">(.*?)</script>',
        text,
        re.DOTALL,
    )
    return json.loads(m.group(1))


def decode(scene: dict, n_vertices: int) -> np.ndarray:
    """The page's positions (n, frames + 1, n_vertices, 3) in metres, decoded
    as codec.py describes (independently of the viewer's decoder)."""
    raw = np.frombuffer(zlib.decompress(base64.b64decode(scene["positions"])), "u1")
    low, high = raw.reshape(2, -1).astype(np.uint16)
    deltas = (low | high << 8).view(np.int16)
    n, t = scene["n"], scene["frames"] + 1
    q = np.cumsum(deltas.reshape(n, 3, n_vertices, t), axis=-1, dtype=np.int16)
    offsets = np.array(scene["offsets_mm"], dtype=np.float64)[:, :, None, None]
    steps = np.array(scene["step_mm"], dtype=np.float64)[:, None, None, None]
    mm = q * steps + offsets
    return mm.transpose(0, 3, 2, 1) / 1000.0


PROBLEM_FRAMES = 30  # frames of the conftest's `problem`


def draw(problem, n: int, seed: int):
    """n candidates (n, problem.dim) around the problem's start point, at
    its scale, from `seed`."""
    rng = np.random.default_rng(seed)
    return problem.x0(seed) + problem.sigma0 * rng.standard_normal((n, problem.dim))
