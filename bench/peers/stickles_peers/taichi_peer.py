"""A Taichi peer of the Stickleworld physics (docs/physics.md), on the CPU.

What a Taichi user would write: one `@ti.kernel` whose outermost loop runs
over the batch (Taichi parallelises it over the CPU's threads), scalar
`@ti.func` code per stickle, on Taichi's CPU backend (LLVM) with its defaults,
fast math included (`ti.init(fast_math=True)` is the default: LLVM may
contract into FMAs, reassociate and use approximate division and square
roots). The reals are `ti.f64` or `ti.f32` (`real`); every constant comes
from the constants vector K, so float32 stays float32. Fast math changes bits,
so the fitness agrees with the reference only to rounding
(tests/test_fast_peers.py states how closely). The operations follow
numba_peer.py. A stickle's state lives in local `ti.Matrix` values, whose
sizes Taichi must know when it compiles: the kernel takes the body's sizes
as `ti.template()` arguments and is compiled once per body shape and
precision (Taichi caches the build on disk). K, SP and CP are copied into
local vectors too, so that LLVM keeps them in registers.

Per stickle: P (12,) p (3) then R (3, 3) row-major; V (8, nv) rows RX RY RZ
WX WY UX UY CON (offsets r, world x and y, centred u, contacts as 0 or 1);
FR (3 * nb, 3) bone frames by column, FR[3 * b + col, row]; T (2, n_dof)
joint angles and velocities.
"""

import numpy as np
import taichi as ti

from stickles.engines.base import Evaluation, Job
from stickles.numerics import dtype_of

from .inputs import (
    ACC,
    ACC2,
    BALANCE_EPS,
    BASE,
    CUSHION,
    DOF_COUNT,
    DOF_FIRST,
    DOWN,
    DT,
    END,
    GRAVITY,
    HALF,
    HAS_OFFSET,
    HI,
    HULL_EPS,
    INF,
    LIM,
    LO,
    NEUTRAL,
    ONE,
    PARENT,
    PIO2_HI,
    PIO2_LO,
    PIO4,
    PIO4_3,
    START,
    UP,
    WEIGHT,
    ZERO,
    kernel_inputs,
)

ti.init(arch=ti.cpu)  # Taichi's defaults otherwise: fast math on, all threads

RX, RY, RZ, WX, WY, UX, UY, CON = range(8)  # rows of a stickle's V
nd = ti.types.ndarray()


@ti.func
def _sincos(x, K: ti.template(), SP: ti.template(), CP: ti.template()):
    """(sin x, cos x) by the recipe, |x| <= pi; SP = S1..Sm, CP = C2..C(m+1)."""
    zero, one = K[ZERO], K[ONE]
    n = ((one if x > K[PIO4] else zero) + (one if x > K[PIO4_3] else zero)) - (
        one if x < -K[PIO4] else zero
    )
    n = n - (one if x < -K[PIO4_3] else zero)
    r = (x - n * K[PIO2_HI]) - n * K[PIO2_LO]
    z = r * r
    m = ti.static(SP.n)
    ps = SP[m - 1]
    pc = CP[m - 1]
    for t in ti.static(range(m - 1)):
        ps = SP[m - 2 - t] + z * ps
        pc = CP[m - 2 - t] + z * pc
    s = r + (r * z) * ps
    c = (one - K[HALF] * z) + (z * z) * pc
    sn, cs = -s, -c
    if n == zero:
        sn, cs = s, c
    elif n == one:
        sn, cs = c, -s
    elif n == -one:
        sn, cs = -c, s
    return ti.Vector([sn, cs])


@ti.func
def _target(
    s,
    j,
    n,
    A: ti.template(),
    B: ti.template(),
    S: ti.template(),
    Ctab: ti.template(),
    DR: ti.template(),
    K: ti.template(),
):
    """The controller's target for DOF j of stickle s at frame n (physics.md §2)."""
    zero, one = K[ZERO], K[ONE]
    F = zero
    for k in range(S.shape[1]):
        F = F + A[s, j, k] * S[n, k]
        F = F + B[s, j, k] * Ctab[n, k]
    F = ti.min(ti.max(F, -one), one)
    Fp = ti.max(F, zero)
    Fn = ti.max(-F, zero)
    return (DR[j, NEUTRAL] + Fp * DR[j, UP]) - Fn * DR[j, DOWN]


@ti.func
def _actuate(th, om, tgt, j, DR: ti.template(), K: ti.template()):
    """(θ', ω') of DOF j one frame on toward tgt (physics.md §2): first order
    where K[ACC] is 0, else second order."""
    zero, lim, acc = K[ZERO], DR[j, LIM], K[ACC]
    d = tgt - th
    t1, w1 = th, om
    if not acc > zero:
        t1 = th + lim if d > lim else (th - lim if d < -lim else tgt)
    else:
        m = -d if d < zero else d
        v = ti.min(ti.sqrt(K[ACC2] * m), lim)
        u = v if d > v else (-v if d < -v else d)
        e = u - om
        w1 = om + acc if e > acc else (om - acc if e < -acc else u)
        t1 = th + w1
        if t1 > DR[j, HI]:
            t1, w1 = DR[j, HI], zero
        elif t1 < DR[j, LO]:
            t1, w1 = DR[j, LO], zero
    return ti.Vector([t1, w1])


@ti.func
def _pose(
    s,
    n,
    A: ti.template(),
    B: ti.template(),
    S: ti.template(),
    Ctab: ti.template(),
    BI: ti.template(),
    BR: ti.template(),
    AX: ti.template(),
    DR: ti.template(),
    K: ti.template(),
    SP: ti.template(),
    CP: ti.template(),
    P: ti.template(),
    V: ti.template(),
    FR: ti.template(),
    T: ti.template(),
    c: ti.template(),
):
    """Joint angles and velocities T at frame n, then the offsets V[RX..RZ]
    from R = P[3:12] and the bone frames FR; the frame being built, c[col,
    row], is a local 3x3 with static indices only (one code path per joint
    axis), so that LLVM keeps it in registers."""
    for bi in range(BI.shape[0]):
        st, en = BI[bi, START], BI[bi, END]
        parent = BI[bi, PARENT]
        if parent < 0:
            for col, k in ti.static(ti.ndrange(3, 3)):
                c[col, k] = P[3 + 3 * k + col]
            V[RX, st] = K[ZERO]
            V[RY, st] = K[ZERO]
            V[RZ, st] = K[ZERO]
        else:
            for col, k in ti.static(ti.ndrange(3, 3)):
                c[col, k] = FR[3 * parent + col, k]
            if BI[bi, HAS_OFFSET]:
                b0 = BI[bi, BASE]
                o0, o1, o2 = BR[bi, 0], BR[bi, 1], BR[bi, 2]
                for q in ti.static(range(3)):
                    V[RX + q, st] = V[RX + q, b0] + (
                        (c[0, q] * o0 + c[1, q] * o1) + c[2, q] * o2
                    )
            j0 = BI[bi, DOF_FIRST]
            for j in range(j0, j0 + BI[bi, DOF_COUNT]):
                tgt = _target(s, j, n, A, B, S, Ctab, DR, K)
                if n == 0:
                    T[0, j], T[1, j] = tgt, K[ZERO]
                else:
                    to = _actuate(T[0, j], T[1, j], tgt, j, DR, K)
                    T[0, j], T[1, j] = to[0], to[1]
                sc = _sincos(T[0, j], K, SP, CP)
                for axis in ti.static(range(3)):  # the rotation about x, y or z
                    if AX[j] == axis:
                        i1, i2 = ti.static((axis + 1) % 3, (axis + 2) % 3)
                        for k in ti.static(range(3)):
                            ci, cj = c[i1, k], c[i2, k]
                            c[i1, k] = sc[1] * ci + sc[0] * cj
                            c[i2, k] = sc[1] * cj - sc[0] * ci
        for col, k in ti.static(ti.ndrange(3, 3)):
            FR[3 * bi + col, k] = c[col, k]
        l0, l1, l2 = BR[bi, 3], BR[bi, 4], BR[bi, 5]
        for q in ti.static(range(3)):
            V[RX + q, en] = V[RX + q, st] + (
                (c[0, q] * l0 + c[1, q] * l1) + c[2, q] * l2
            )


@ti.func
def _snap_contacts(V: ti.template(), P: ti.template(), K: ti.template()):
    """p.z that puts the lowest vertex at z = 0, and the contacts there."""
    m = V[RZ, 0]
    for v in range(1, V.m):
        m = ti.min(m, V[RZ, v])
    P[2] = -m
    for v in range(V.m):
        V[CON, v] = K[ONE] if (P[2] + V[RZ, v]) < K[CUSHION] else K[ZERO]


@ti.func
def _com_x(V: ti.template(), BI: ti.template(), BR: ti.template(), K: ti.template()):
    """Centre of mass x from the vertices' world x V[WX]."""
    X = K[ZERO]
    for bi in range(BI.shape[0]):
        X = X + BR[bi, WEIGHT] * (V[WX, BI[bi, START]] + V[WX, BI[bi, END]])
    return X


@ti.func
def _nearest(V: ti.template(), K: ti.template()):
    """(Qx, Qy): the nearest hull point, scanning contact pairs i <= j."""
    best, Qx, Qy = K[INF], K[ZERO], K[ZERO]
    zero, one = K[ZERO], K[ONE]
    nv = V.m
    for i in range(nv):
        if V[CON, i] > zero:
            uxi, uyi = V[UX, i], V[UY, i]
            for j in range(i, nv):
                if V[CON, j] > zero:
                    ex = V[UX, j] - uxi
                    ey = V[UY, j] - uyi
                    ee = ex * ex + ey * ey
                    t = -(uxi * ex + uyi * ey) / ee if ee > zero else zero
                    t = ti.min(ti.max(t, zero), one)
                    qx = uxi + t * ex
                    qy = uyi + t * ey
                    d2 = qx * qx + qy * qy
                    if d2 < best:
                        best, Qx, Qy = d2, qx, qy
    return ti.Vector([Qx, Qy])


@ti.func
def _fall_matrix(
    hx, hy, delta, H, K: ti.template(), SP: ti.template(), CP: ti.template()
):
    """The rotation M of one frame's fall (physics.md §4), a 3x3 ti.Matrix."""
    zero, one = K[ZERO], K[ONE]
    L = ti.sqrt(delta * delta + H * H)
    Ls = L if L > zero else one
    phi = ti.min((ti.sqrt(K[GRAVITY] / Ls) * (delta / Ls)) * K[DT], H / Ls)
    sc = _sincos(phi, K, SP, CP)
    s, c = sc[0], sc[1]
    ax, ay = -hy, hx
    kk = one - c
    M01 = (ax * ay) * kk
    return ti.Matrix(
        [
            [c + (ax * ax) * kk, M01, ay * s],
            [M01, c + (ay * ay) * kk, -(ax * s)],
            [-(ay * s), ax * s, c],
        ]
    )


@ti.func
def _rotate(M, x, y, z):
    """((M_i0 x + M_i1 y) + M_i2 z) for the three rows of M."""
    return ti.Vector(
        [
            (M[0, 0] * x + M[0, 1] * y) + M[0, 2] * z,
            (M[1, 0] * x + M[1, 1] * y) + M[1, 2] * z,
            (M[2, 0] * x + M[2, 1] * y) + M[2, 2] * z,
        ]
    )


@ti.func
def _topple(
    P: ti.template(),
    V: ti.template(),
    BI: ti.template(),
    BR: ti.template(),
    K: ti.template(),
    SP: ti.template(),
    CP: ti.template(),
):
    """Section 4 for one stickle: rotates p.xy, R and r in place if it falls."""
    zero, one = K[ZERO], K[ONE]
    G0, G1, G2 = zero, zero, zero
    for bi in range(BI.shape[0]):
        st, en, m = BI[bi, START], BI[bi, END], BR[bi, WEIGHT]
        G0 = G0 + m * (V[RX, st] + V[RX, en])
        G1 = G1 + m * (V[RY, st] + V[RY, en])
        G2 = G2 + m * (V[RZ, st] + V[RZ, en])
    nv = V.m
    for v in range(nv):
        V[UX, v] = V[RX, v] - G0
        V[UY, v] = V[RY, v] - G1
    Q = _nearest(V, K)
    Qx, Qy = Q[0], Q[1]
    delta = ti.sqrt(Qx * Qx + Qy * Qy)
    falls = delta > K[BALANCE_EPS]
    ds = delta if delta > zero else one
    hx = -Qx / ds
    hy = -Qy / ds
    for v in range(nv):
        if V[CON, v] > zero:
            if (V[UX, v] - Qx) * hx + (V[UY, v] - Qy) * hy > K[HULL_EPS]:
                falls = False
    if falls:
        M = _fall_matrix(hx, hy, delta, P[2] + G2, K, SP, CP)
        for col in range(3):
            r = _rotate(M, P[3 + col], P[6 + col], P[9 + col])
            P[3 + col], P[6 + col], P[9 + col] = r[0], r[1], r[2]
        for v in range(nv):
            r = _rotate(M, V[RX, v], V[RY, v], V[RZ, v])
            V[RX, v], V[RY, v], V[RZ, v] = r[0], r[1], r[2]
        px, py = G0 + Qx, G1 + Qy
        w = _rotate(M, -px, -py, P[2])
        P[0] = P[0] + (px + w[0])
        P[1] = P[1] + (py + w[1])


@ti.func
def _friction(P: ti.template(), V: ti.template(), K: ti.template()):
    """Move p.xy by the mean slip of the previous contacts."""
    zero, one = K[ZERO], K[ONE]
    cnt, sx, sy = zero, zero, zero
    for v in range(V.m):
        if V[CON, v] > zero:
            cnt = cnt + one
            sx = sx + (V[WX, v] - (P[0] + V[RX, v]))
            sy = sy + (V[WY, v] - (P[1] + V[RY, v]))
    if cnt > zero:
        P[0] = P[0] + sx / cnt
        P[1] = P[1] + sy / cnt


@ti.kernel
def rollouts(
    real: ti.template(),
    nv: ti.template(),
    nb: ti.template(),
    n_dof: ti.template(),
    frames: ti.i32,
    rotation: ti.i32,
    A: nd,
    B: nd,
    S: nd,
    Ctab: nd,
    BI: nd,
    BR: nd,
    AX: nd,
    DR: nd,
    Kin: nd,
    SPin: nd,
    CPin: nd,
    m: ti.template(),
    out: nd,
):
    """Fitness out (batch,) of every stickle (physics.md §3); the outermost
    loop, over stickles, runs in parallel; real is ti.f32 or ti.f64."""
    for s in range(A.shape[0]):
        K = ti.Vector([Kin[i] for i in ti.static(range(15))], dt=real)
        SP = ti.Vector([SPin[i] for i in ti.static(range(m))], dt=real)
        CP = ti.Vector([CPin[i] for i in ti.static(range(m))], dt=real)
        P = ti.Vector.zero(real, 12)
        V = ti.Matrix.zero(real, 8, nv)
        FR = ti.Matrix.zero(real, 3 * nb, 3)
        T = ti.Matrix.zero(real, 2, n_dof)
        c = ti.Matrix.zero(real, 3, 3)
        for i in ti.static(range(3)):
            P[3 + 4 * i] = K[ONE]
        com0 = K[ZERO]
        for n in range(frames + 1):
            _pose(s, n, A, B, S, Ctab, BI, BR, AX, DR, K, SP, CP, P, V, FR, T, c)
            if n:
                _friction(P, V, K)
            _snap_contacts(V, P, K)
            if n and rotation:
                _topple(P, V, BI, BR, K, SP, CP)
                _snap_contacts(V, P, K)
            for v in range(nv):
                V[WX, v] = P[0] + V[RX, v]
                V[WY, v] = P[1] + V[RY, v]
            if n == 0:
                com0 = _com_x(V, BI, BR, K)
        out[s] = _com_x(V, BI, BR, K) - com0


class TaichiEngine:
    """The Taichi peer behind the engines' `evaluate(job)` (fitness only)."""

    name = "taichi-fast"
    default_precision = "float64"

    def __init__(self, precision: str | None = None):
        self.precision = precision or self.default_precision
        self.dtype = dtype_of(self.precision)

    def evaluate(self, job: Job) -> Evaluation:
        nv, frames, rotation, A, B, S, Ctab, BI, BR, AX, DR, K, SP, CP = kernel_inputs(
            job, self.precision
        )
        BI, AX = BI.astype(np.int32), AX.astype(np.int32)  # Taichi's loop index
        real = ti.f32 if self.precision == "float32" else ti.f64
        sizes = (real, nv, BI.shape[0], A.shape[1])
        out = np.empty(A.shape[0], self.dtype)
        rollouts(
            *sizes,
            frames,
            int(rotation),
            A,
            B,
            S,
            Ctab,
            BI,
            BR,
            AX,
            DR,
            K,
            SP,
            CP,
            SP.shape[0],
            out,
        )
        return Evaluation(out.astype(np.float64))
