"""A numba peer of the Stickleworld physics (docs/physics.md).

What a performance-minded Python user would write instead of OpenCL: one
`@njit(parallel=True)` function, `prange` over stickles, plain scalar code per
stickle. It does the same operations in the same order as the numpy reference
(host/stickles/engines/reference.py), so its fitness has the same bits in
float64 and in float32. Two rules make that hold:

* fastmath is off (no contraction into FMAs, no reassociation);
* every floating-point constant comes from an array of the working precision,
  never a Python literal: numba promotes float32 * float (or * int) to float64.

Per stickle the peer may skip work that changes no bit: the hull scan visits
contact pairs only (vertex order, i <= j, first strictly smaller d2 wins,
exactly the spec's scan), and a stickle that does not fall skips the rotation.
"""

import numpy as np
from numba import njit, prange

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


@njit(fastmath=False)
def _sincos(x, K, SP, CP):
    """(sin x, cos x) by the recipe, |x| <= pi; SP = S1..Sm, CP = C2..C(m+1)."""
    zero, one = K[ZERO], K[ONE]
    n = ((one if x > K[PIO4] else zero) + (one if x > K[PIO4_3] else zero)) - (
        one if x < -K[PIO4] else zero
    )
    n = n - (one if x < -K[PIO4_3] else zero)
    r = (x - n * K[PIO2_HI]) - n * K[PIO2_LO]
    z = r * r
    m = SP.shape[0]
    ps = SP[m - 1]
    for i in range(m - 2, -1, -1):
        ps = SP[i] + z * ps
    s = r + (r * z) * ps
    pc = CP[m - 1]
    for i in range(m - 2, -1, -1):
        pc = CP[i] + z * pc
    c = (one - K[HALF] * z) + (z * z) * pc
    if n == zero:
        return s, c
    if n == one:
        return c, -s
    if n == -one:
        return -c, s
    return -s, -c


@njit(fastmath=False, inline="always")
def _target(s, j, n, A, B, S, Ctab, DR, K):
    """The controller's target for DOF j of stickle s at frame n (physics.md §2)."""
    zero, one = K[ZERO], K[ONE]
    F = zero
    for k in range(S.shape[1]):
        F = F + A[s, j, k] * S[n, k]
        F = F + B[s, j, k] * Ctab[n, k]
    F = F if F > -one else -one
    F = F if F < one else one
    Fp = F if F > zero else zero
    Fn = -F if -F > zero else zero
    return (DR[j, NEUTRAL] + Fp * DR[j, UP]) - Fn * DR[j, DOWN]


@njit(fastmath=False, inline="always")
def _actuate(th, om, tgt, j, DR, K):
    """(θ', ω') of DOF j one frame on toward tgt (physics.md §2): first order
    where K[ACC] is 0, else second order."""
    zero, lim, acc = K[ZERO], DR[j, LIM], K[ACC]
    d = tgt - th
    if not acc > zero:
        return (th + lim if d > lim else (th - lim if d < -lim else tgt)), om
    m = -d if d < zero else d
    sb = np.sqrt(K[ACC2] * m)
    v = sb if sb < lim else lim
    u = v if d > v else (-v if d < -v else d)
    e = u - om
    w1 = om + acc if e > acc else (om - acc if e < -acc else u)
    t1 = th + w1
    lo, hi = DR[j, LO], DR[j, HI]
    if t1 > hi:
        return hi, zero
    if t1 < lo:
        return lo, zero
    return t1, w1


@njit(fastmath=False, inline="always")
def _pose(s, n, A, B, S, Ctab, BI, BR, AX, DR, K, SP, CP, R, th, om, fr, rx, ry, rz):
    """Joint angles th and velocities om (n_dof,) at frame n, each following
    its target under the actuator (the target itself, at rest, at n = 0),
    then the offsets r (rx, ry, rz: (nv,)) from R (3, 3); fr (nb + 1, 3, 3)
    holds the bone frames by column, fr[b, col, row], and fr[nb] is scratch."""
    c = fr[BI.shape[0]]
    for bi in range(BI.shape[0]):
        st, en = BI[bi, START], BI[bi, END]
        parent = BI[bi, PARENT]
        if parent < 0:
            for col in range(3):
                for k in range(3):
                    c[col, k] = R[k, col]
            rx[st] = K[ZERO]
            ry[st] = K[ZERO]
            rz[st] = K[ZERO]
        else:
            for col in range(3):
                for k in range(3):
                    c[col, k] = fr[parent, col, k]
            if BI[bi, HAS_OFFSET]:
                b0 = BI[bi, BASE]
                o0, o1, o2 = BR[bi, 0], BR[bi, 1], BR[bi, 2]
                rx[st] = rx[b0] + ((c[0, 0] * o0 + c[1, 0] * o1) + c[2, 0] * o2)
                ry[st] = ry[b0] + ((c[0, 1] * o0 + c[1, 1] * o1) + c[2, 1] * o2)
                rz[st] = rz[b0] + ((c[0, 2] * o0 + c[1, 2] * o1) + c[2, 2] * o2)
            j0 = BI[bi, DOF_FIRST]
            for j in range(j0, j0 + BI[bi, DOF_COUNT]):
                tgt = _target(s, j, n, A, B, S, Ctab, DR, K)
                if n == 0:
                    th[j], om[j] = tgt, K[ZERO]
                else:
                    th[j], om[j] = _actuate(th[j], om[j], tgt, j, DR, K)
                sn, cs = _sincos(th[j], K, SP, CP)
                ax = AX[j]
                i1 = 1 if ax == 0 else (2 if ax == 1 else 0)
                i2 = 2 if ax == 0 else (0 if ax == 1 else 1)
                for k in range(3):
                    ci, cj = c[i1, k], c[i2, k]
                    c[i1, k] = cs * ci + sn * cj
                    c[i2, k] = cs * cj - sn * ci
        for col in range(3):
            for k in range(3):
                fr[bi, col, k] = c[col, k]
        l0, l1, l2 = BR[bi, 3], BR[bi, 4], BR[bi, 5]
        rx[en] = rx[st] + ((c[0, 0] * l0 + c[1, 0] * l1) + c[2, 0] * l2)
        ry[en] = ry[st] + ((c[0, 1] * l0 + c[1, 1] * l1) + c[2, 1] * l2)
        rz[en] = rz[st] + ((c[0, 2] * l0 + c[1, 2] * l1) + c[2, 2] * l2)


@njit(fastmath=False)
def _snap(rz):
    """p.z that puts the lowest vertex at z = 0."""
    m = rz[0]
    for v in range(1, rz.shape[0]):
        m = rz[v] if rz[v] < m else m
    return -m


@njit(fastmath=False)
def _contacts(pz, rz, K, C):
    for v in range(rz.shape[0]):
        C[v] = (pz + rz[v]) < K[CUSHION]


@njit(fastmath=False)
def _com_x(wx, BI, BR, K):
    """Centre of mass x from the vertices' x (nv,)."""
    X = K[ZERO]
    for bi in range(BI.shape[0]):
        X = X + BR[bi, WEIGHT] * (wx[BI[bi, START]] + wx[BI[bi, END]])
    return X


@njit(fastmath=False)
def _nearest(ux, uy, C, K):
    """(Qx, Qy): the nearest hull point, scanning contact pairs i <= j."""
    best, Qx, Qy = K[INF], K[ZERO], K[ZERO]
    zero, one = K[ZERO], K[ONE]
    nv = ux.shape[0]
    for i in range(nv):
        if not C[i]:
            continue
        for j in range(i, nv):
            if not C[j]:
                continue
            ex = ux[j] - ux[i]
            ey = uy[j] - uy[i]
            ee = ex * ex + ey * ey
            t = -(ux[i] * ex + uy[i] * ey) / ee if ee > zero else zero
            t = t if t > zero else zero
            t = t if t < one else one
            qx = ux[i] + t * ex
            qy = uy[i] + t * ey
            d2 = qx * qx + qy * qy
            if d2 < best:
                best, Qx, Qy = d2, qx, qy
    return Qx, Qy


@njit(fastmath=False)
def _rotate(M, x, y, z):
    """((M_i0 x + M_i1 y) + M_i2 z) for the three rows of M (9,), row-major."""
    return (
        (M[0] * x + M[1] * y) + M[2] * z,
        (M[3] * x + M[4] * y) + M[5] * z,
        (M[6] * x + M[7] * y) + M[8] * z,
    )


@njit(fastmath=False, inline="always")
def _fall_matrix(hx, hy, delta, H, K, SP, CP):
    """The rotation M of one frame's fall (physics.md §4), row-major (9,)."""
    zero, one = K[ZERO], K[ONE]
    L = np.sqrt(delta * delta + H * H)
    Ls = L if L > zero else one
    phi = (np.sqrt(K[GRAVITY] / Ls) * (delta / Ls)) * K[DT]
    cap = H / Ls
    phi = phi if phi < cap else cap
    s, c = _sincos(phi, K, SP, CP)
    ax, ay = -hy, hx
    kk = one - c
    M01 = (ax * ay) * kk
    return (
        c + (ax * ax) * kk,
        M01,
        ay * s,
        M01,
        c + (ay * ay) * kk,
        -(ax * s),
        -(ay * s),
        ax * s,
        c,
    )


@njit(fastmath=False, inline="always")
def _topple(p, R, rx, ry, rz, C, ux, uy, BI, BR, K, SP, CP):
    """Section 4 for one stickle: rotates p.xy, R and r in place if it falls."""
    zero, one = K[ZERO], K[ONE]
    G0, G1, G2 = zero, zero, zero
    for bi in range(BI.shape[0]):
        st, en, m = BI[bi, START], BI[bi, END], BR[bi, WEIGHT]
        G0 = G0 + m * (rx[st] + rx[en])
        G1 = G1 + m * (ry[st] + ry[en])
        G2 = G2 + m * (rz[st] + rz[en])
    for v in range(rx.shape[0]):
        ux[v] = rx[v] - G0
        uy[v] = ry[v] - G1
    Qx, Qy = _nearest(ux, uy, C, K)
    delta = np.sqrt(Qx * Qx + Qy * Qy)
    if delta <= K[BALANCE_EPS]:
        return
    ds = delta if delta > zero else one
    hx = -Qx / ds
    hy = -Qy / ds
    for v in range(rx.shape[0]):
        if C[v] and (ux[v] - Qx) * hx + (uy[v] - Qy) * hy > K[HULL_EPS]:
            return
    M = _fall_matrix(hx, hy, delta, p[2] + G2, K, SP, CP)
    for col in range(3):
        R[0, col], R[1, col], R[2, col] = _rotate(M, R[0, col], R[1, col], R[2, col])
    for v in range(rx.shape[0]):
        rx[v], ry[v], rz[v] = _rotate(M, rx[v], ry[v], rz[v])
    px, py = G0 + Qx, G1 + Qy
    vx, vy, _ = _rotate(M, -px, -py, p[2])
    p[0] = p[0] + (px + vx)
    p[1] = p[1] + (py + vy)


@njit(fastmath=False)
def _friction(p, rx, ry, wx, wy, C, K):
    """Move p.xy by the mean slip of the previous contacts C."""
    zero, one = K[ZERO], K[ONE]
    cnt, sx, sy = zero, zero, zero
    for v in range(rx.shape[0]):
        if C[v]:
            cnt = cnt + one
            sx = sx + (wx[v] - (p[0] + rx[v]))
            sy = sy + (wy[v] - (p[1] + ry[v]))
    some = cnt > zero
    safe = cnt if some else one
    p[0] = p[0] + (sx / safe if some else zero)
    p[1] = p[1] + (sy / safe if some else zero)


@njit(fastmath=False)
def _rollout(s, nv, frames, rotation, A, B, S, Ctab, BI, BR, AX, DR, K, SP, CP):
    """Fitness of stickle s after `frames` frames (physics.md §3)."""
    dt = K.dtype
    R = np.zeros((3, 3), dtype=dt)
    p = np.zeros(3, dtype=dt)
    fr = np.empty((BI.shape[0] + 1, 3, 3), dtype=dt)
    rx, ry, rz = np.empty(nv, dtype=dt), np.empty(nv, dtype=dt), np.empty(nv, dtype=dt)
    wx, wy, wz = np.empty(nv, dtype=dt), np.empty(nv, dtype=dt), np.empty(nv, dtype=dt)
    ux, uy = np.empty(nv, dtype=dt), np.empty(nv, dtype=dt)
    C = np.empty(nv, dtype=np.bool_)
    th = np.empty(AX.shape[0], dtype=dt)
    om = np.empty(AX.shape[0], dtype=dt)
    for i in range(3):
        R[i, i] = K[ONE]
    com0 = K[ZERO]
    for n in range(frames + 1):
        _pose(s, n, A, B, S, Ctab, BI, BR, AX, DR, K, SP, CP, R, th, om, fr, rx, ry, rz)
        if n:
            _friction(p, rx, ry, wx, wy, C, K)
        p[2] = _snap(rz)
        _contacts(p[2], rz, K, C)
        if n and rotation:
            _topple(p, R, rx, ry, rz, C, ux, uy, BI, BR, K, SP, CP)
            p[2] = _snap(rz)
            _contacts(p[2], rz, K, C)
        for v in range(nv):
            wx[v] = p[0] + rx[v]
            wy[v] = p[1] + ry[v]
            wz[v] = p[2] + rz[v]
        if n == 0:
            com0 = _com_x(wx, BI, BR, K)
    return _com_x(wx, BI, BR, K) - com0


@njit(parallel=True, fastmath=False)
def rollouts(nv, frames, rotation, A, B, S, Ctab, BI, BR, AX, DR, K, SP, CP):
    """Fitness (batch,) of every stickle; A, B: (batch, n_dof, ns)."""
    out = np.empty(A.shape[0], dtype=K.dtype)
    for s in prange(A.shape[0]):
        out[s] = _rollout(
            s, nv, frames, rotation, A, B, S, Ctab, BI, BR, AX, DR, K, SP, CP
        )
    return out


class NumbaEngine:
    """The numba peer behind the engines' `evaluate(job)` (fitness only)."""

    name = "numba"
    default_precision = "float64"

    def __init__(self, precision: str | None = None):
        self.precision = precision or self.default_precision
        dtype_of(self.precision)

    def evaluate(self, job: Job) -> Evaluation:
        out = rollouts(*kernel_inputs(job, self.precision))
        return Evaluation(out.astype(np.float64))
