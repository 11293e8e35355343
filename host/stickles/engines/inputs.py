"""Host-computed inputs shared by both engines (docs/physics.md §1, §2, §5).

Everything here is computed in float64 and rounded once to the working
precision, so the numpy reference and the kernel start from the same bits.
"""

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..body import Body
from ..errors import StickleError
from ..numerics import dtype_of, select_max, select_min
from ..world import World


@dataclass(frozen=True)
class BodyTables:
    """A body as flat arrays in the working precision.

    Per bone (n_bones,): parent, start, end, base, has_offset, offset (n_bones, 3),
    ldir = length * direction (n_bones, 3), dof_first, dof_count, weight
    (0.5 * mass / total mass). Per DOF (n_dof,): axis, neutral, up, down (rad).
    """

    n_vertices: int
    parent: np.ndarray
    start: np.ndarray
    end: np.ndarray
    base: np.ndarray
    has_offset: np.ndarray
    offset: np.ndarray
    ldir: np.ndarray
    dof_first: np.ndarray
    dof_count: np.ndarray
    weight: np.ndarray
    axis: np.ndarray
    neutral: np.ndarray
    up: np.ndarray
    down: np.ndarray


def body_tables(body: Body, precision: str) -> BodyTables:
    """Flatten `body` for the engines, rounding once to `precision`."""
    dt = dtype_of(precision)
    bones = body.bones
    total = math.fsum(b.mass for b in bones)
    first, count = [], []
    for bi in range(len(bones)):
        idx = [j for j, d in enumerate(body.dofs) if d.bone == bi]
        first.append(idx[0] if idx else 0)
        count.append(len(idx))
    rad = math.pi / 180.0
    return BodyTables(
        n_vertices=body.n_vertices,
        parent=np.array([b.parent for b in bones], dtype=np.int32),
        start=np.array([b.start for b in bones], dtype=np.int32),
        end=np.array([b.end for b in bones], dtype=np.int32),
        base=np.array([b.base for b in bones], dtype=np.int32),
        has_offset=np.array([any(b.offset) for b in bones], dtype=np.int32),
        offset=np.array([b.offset for b in bones], dtype=np.float64).astype(dt),
        ldir=np.array(
            [[b.length * c for c in b.direction] for b in bones], dtype=np.float64
        ).astype(dt),
        dof_first=np.array(first, dtype=np.int32),
        dof_count=np.array(count, dtype=np.int32),
        weight=np.array([0.5 * b.mass / total for b in bones]).astype(dt),
        axis=np.array([d.axis for d in body.dofs], dtype=np.int32),
        neutral=np.array([d.neutral * rad for d in body.dofs]).astype(dt),
        up=np.array([(d.hi - d.neutral) * rad for d in body.dofs]).astype(dt),
        down=np.array([(d.neutral - d.lo) * rad for d in body.dofs]).astype(dt),
    )


def sine_table(world: World, ns: int, precision: str) -> tuple[np.ndarray, np.ndarray]:
    """S, C of shape (frames + 1, ns): sin and cos of 2*pi*k*t/P at t = n*dt."""
    n = np.arange(world.frames + 1, dtype=np.float64)[:, None]
    k = np.arange(1, ns + 1, dtype=np.float64)[None, :]
    arg = 2.0 * np.pi * k * (n / world.fps) / world.period
    dt = dtype_of(precision)
    return np.sin(arg).astype(dt), np.cos(arg).astype(dt)


def check_genomes(genomes: np.ndarray, body: Body) -> np.ndarray:
    """Validate a genome batch (batch, n_dof, ns, 2) for `body`; float64 copy."""
    g = np.asarray(genomes, dtype=np.float64)
    if g.ndim != 4 or g.shape[1] != body.n_dof or g.shape[3] != 2 or g.shape[2] < 1:
        raise StickleError(
            f"genomes must have shape (batch, {body.n_dof}, ns, 2) for body "
            f"{body.name!r}, got {g.shape}"
        )
    if not np.isfinite(g).all():
        raise StickleError("genomes contain NaN or infinity")
    return g


def gene_coefficients(
    genomes: np.ndarray, precision: str
) -> tuple[np.ndarray, np.ndarray]:
    """A = a*cos(2*pi*phi), B = a*sin(2*pi*phi), each (batch, n_dof, ns)."""
    A, B = gene_terms(genomes)
    dt = dtype_of(precision)
    return A.astype(dt, copy=False), B.astype(dt, copy=False)


def gene_terms(genomes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`gene_coefficients` before rounding: a*cos(2*pi*phi), a*sin(2*pi*phi)
    in float64, each (..., n_dof, ns) of genomes (..., n_dof, ns, 2), new arrays."""
    a = genomes[..., 0]
    phi = 2.0 * np.pi * genomes[..., 1]
    A = np.cos(phi)
    A *= a
    np.sin(phi, out=phi)
    phi *= a
    return A, phi


_TURN_STEPS = 256  # table steps a turn of `gene_terms32`'s angle addition
_STEP = 2.0 * np.pi / _TURN_STEPS
_STEP_COS = np.cos(np.arange(_TURN_STEPS + 1) * _STEP)
_STEP_SIN = np.sin(np.arange(_TURN_STEPS + 1) * _STEP)
# the approximation's error bound, relative to |a|, with a margin of 16:
# libm's sin and cos are within 1 ulp (2^-52 here), and the table, the
# polynomials (truncated beyond r^5 and r^6, |r| <= pi / 256: under 2^-55)
# and the combination add a few ulp
_TOLERANCE = 2.0**-47


def gene_terms32(genomes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`gene_coefficients(genomes, "float32")`, bit for bit, in a fraction of
    libm's time (physics.md §2): each cosine and sine of x = 2*pi*phi (the
    recipe's float64 angle) by angle addition from a table of 256 steps a
    turn and short polynomials of the rest, times a; where the float32
    rounding of every float64 within the error bound of that product is not
    one bit pattern, libm's term itself. Phases outside [0, 1] take libm's
    route throughout. Each (..., n_dof, ns) of genomes (..., n_dof, ns, 2)."""
    a = genomes[..., 0]
    x = 2.0 * np.pi * genomes[..., 1]
    if x.size == 0 or not (x.min() >= 0.0 and x.max() <= 2.0 * np.pi):
        A, B = gene_terms(genomes)
        return A.astype(np.float32), B.astype(np.float32)
    t = np.rint(x * (1.0 / _STEP))
    k = t.astype(np.intp)
    t *= _STEP
    np.subtract(x, t, out=t)  # r, exact: t is within a step of x
    z = t * t
    s = z * (1.0 / 120)
    s -= 1.0 / 6
    s *= z
    s *= t
    s += t  # sin r
    c = z * (-1.0 / 720)
    c += 1.0 / 24
    c *= z
    c -= 0.5
    c *= z
    c += 1.0  # cos r
    ck, sk = _STEP_COS.take(k), _STEP_SIN.take(k)  # (cos, sin) of t
    A = ck * c
    z = sk * s
    A -= z
    c *= sk
    s *= ck
    c += s  # B
    tol = np.abs(a) * _TOLERANCE
    tol += np.finfo(np.float64).tiny  # a zero product's sign is undecided
    return _decided(A, a, tol, x, np.cos), _decided(c, a, tol, x, np.sin)


def _decided(
    unit: np.ndarray,
    a: np.ndarray,
    tol: np.ndarray,
    x: np.ndarray,
    exact: Callable[[np.ndarray], np.ndarray],
) -> np.ndarray:
    """float32 of a * unit where every float64 within tol of it rounds to
    one bit pattern, else of a * exact(x) (libm's term)."""
    unit *= a
    lo = (unit - tol).astype(np.float32)
    unit += tol
    hi = unit.astype(np.float32)
    undecided = lo.view(np.int32) != hi.view(np.int32)
    if undecided.any():
        at = np.nonzero(undecided)
        lo[at] = (a[at] * exact(x[at])).astype(np.float32)
    return lo


@dataclass(frozen=True)
class Actuator:
    """A world's joint actuator for one body (physics.md §2), in the working
    precision: per DOF (n_dof,) the step lim (inf: unlimited) and the range
    lo, hi; acc and acc2 = 2 acc (rad per frame per frame; 0: first order)."""

    lim: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    acc: np.floating
    acc2: np.floating

    @property
    def second_order(self) -> bool:
        return bool(self.acc > 0)


def actuator(body: Body, world: World, precision: str) -> Actuator:
    """The host constants of `world`'s actuator for `body`, rounded once from
    float64 (lim, acc, acc2) or computed in `precision` (lo, hi)."""
    dt = dtype_of(precision)
    t = body_tables(body, precision)
    lim = np.array([world.joint_step(d.name) for d in body.dofs], dtype=np.float64)
    acc, acc2 = world.accel_steps
    return Actuator(
        lim=lim.astype(dt),
        lo=t.neutral - t.down,
        hi=t.neutral + t.up,
        acc=dt(acc),
        acc2=dt(acc2),
    )


def follow(theta: np.ndarray, target: np.ndarray, lim) -> np.ndarray:
    """The angles one frame on: each moves toward its target by at most lim.

    physics.md §2, first order, in the working precision: d = target - θ;
    θ + lim where d > lim, θ - lim where d < -lim, else the target itself.
    Any shapes that broadcast.
    """
    d = target - theta
    return np.where(d > lim, theta + lim, np.where(d < -lim, theta - lim, target))


def follow2(theta, omega, target, lim, lo, hi, acc, acc2):
    """(θ', ω') one frame on under the second-order actuator (physics.md §2):
    the velocity ω (rad per frame) toward the target bounded by lim and by
    sqrt(acc2 |d|), changed by at most acc, zeroed where the angle meets lo
    or hi. Working precision; any shapes that broadcast."""
    zero = theta.dtype.type(0)
    d = target - theta
    m = np.where(d < zero, -d, d)
    s = np.sqrt(acc2 * m)
    v = np.where(s < lim, s, lim)
    u = np.where(d > v, v, np.where(d < -v, -v, d))
    e = u - omega
    w1 = np.where(e > acc, omega + acc, np.where(e < -acc, omega - acc, u))
    t1 = theta + w1
    above, below = t1 > hi, t1 < lo
    return (
        np.where(above, hi, np.where(below, lo, t1)),
        np.where(above | below, zero, w1),
    )


def actuate(theta, omega, target, act: Actuator, dof_axis: int):
    """(θ', ω') one frame on under `act`; the arrays' DOF axis is `dof_axis`
    (0 for (n_dof, batch), -1 for (batch, n_dof)). First order: ω stays."""
    shape = [1] * theta.ndim
    shape[dof_axis] = -1
    lim = act.lim.reshape(shape)
    if not act.second_order:
        return follow(theta, target, lim), omega
    lo, hi = act.lo.reshape(shape), act.hi.reshape(shape)
    return follow2(theta, omega, target, lim, lo, hi, act.acc, act.acc2)


def joint_targets(
    genomes: np.ndarray, body: Body, world: World, precision: str
) -> np.ndarray:
    """The controller's targets (batch, frames + 1, n_dof) in radians.

    docs/physics.md §2 in the working precision and in the spec's order, from the
    same host tables the engines use: F = 0; for k: F = F + A·S, F = F + B·C;
    clamp F to [-1, 1]; θ = (neutral + max(F, 0)·up) - max(-F, 0)·down.
    """
    dt = dtype_of(precision)
    g = check_genomes(genomes, body)
    S, C = sine_table(world, g.shape[2], precision)  # (frames + 1, ns)
    A, B = gene_coefficients(g, precision)  # (batch, n_dof, ns)
    t = body_tables(body, precision)
    F = np.zeros((g.shape[0], world.frames + 1, body.n_dof), dtype=dt)
    for k in range(g.shape[2]):
        F = F + A[:, None, :, k] * S[None, :, None, k]
        F = F + B[:, None, :, k] * C[None, :, None, k]
    F = select_min(select_max(F, dt(-1)), dt(1))
    up = select_max(F, dt(0)) * t.up
    down = select_max(-F, dt(0)) * t.down
    return (t.neutral + up) - down


def joint_angles(
    genomes: np.ndarray, body: Body, world: World, precision: str
) -> np.ndarray:
    """Joint angles (batch, frames + 1, n_dof) in radians, as the engines pose
    them: the targets of `joint_targets`, followed by the world's actuator
    from the first frame's targets at rest (physics.md §2)."""
    targets = joint_targets(genomes, body, world, precision)
    act = actuator(body, world, precision)
    out = np.empty_like(targets)
    out[:, 0] = targets[:, 0]
    omega = np.zeros_like(targets[:, 0])
    for n in range(1, targets.shape[1]):
        out[:, n], omega = actuate(out[:, n - 1], omega, targets[:, n], act, -1)
    return out
