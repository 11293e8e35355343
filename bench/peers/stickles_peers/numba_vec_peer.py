"""A batch-vectorised numba peer of the Stickleworld physics (docs/physics.md).

The other way a numba user would write it (numba_peer.py is the scalar
one): `prange` over blocks of LANES stickles, and inside a block every
quantity an array whose LAST axis is the lane, every loop over lanes innermost
and branch-free (ternaries LLVM turns into selects), so that LLVM vectorises
each of them across stickles, as the OpenCL kernel does by construction. The
operations and their order are the numpy reference's, and fastmath is off, so
the fitness has the reference's bits in both precisions. As in the kernel the
hull scan visits every vertex pair (i <= j) that some lane of the block has in
contact, and the fall is computed where any lane of the block falls.

Shapes inside a block of L lanes: p (3, L), R (3, 3, L), r, w (3, nv, L),
C (nv, L), th and om (n_dof, L), bone frames fr (nb + 1, 3, 3, L).
"""

import numpy as np
from numba import njit, prange

from stickles.engines.base import Evaluation, Job

from .inputs import (
    BALANCE_EPS,
    BASE,
    CUSHION,
    DOF_COUNT,
    DOF_FIRST,
    END,
    HALF,
    HAS_OFFSET,
    HULL_EPS,
    INF,
    ONE,
    PARENT,
    PIO2_HI,
    PIO2_LO,
    PIO4,
    PIO4_3,
    START,
    WEIGHT,
    ZERO,
    kernel_inputs,
)
from .numba_peer import NumbaEngine, _actuate, _com_x, _fall_matrix, _target

LANES = 64  # stickles per block: the inner loops' trip count


@njit(fastmath=False, inline="always")
def _sincos(x, K, SP, CP):
    """(sin x, cos x) by the recipe, branch-free (selects)."""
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
    sn = s if n == zero else (c if n == one else (-c if n == -one else -s))
    cs = c if n == zero else (-s if n == one else (s if n == -one else -c))
    return sn, cs


@njit(fastmath=False, inline="always")
def _pose(s0, L, n, A, B, S, Ctab, BI, BR, AX, DR, K, SP, CP, R, th, om, fr, r, sn, cs):
    """Angles th and velocities om at frame n (the targets, at rest, at n = 0),
    the angles' sines and cosines, then the offsets r from R, for lanes
    0..L-1 (stickles s0..s0+L-1)."""
    zero = K[ZERO]
    for j in range(AX.shape[0]):
        for la in range(L):
            tgt = _target(s0 + la, j, n, A, B, S, Ctab, DR, K)
            if n == 0:
                th[j, la], om[j, la] = tgt, zero
            else:
                th[j, la], om[j, la] = _actuate(th[j, la], om[j, la], tgt, j, DR, K)
            sn[j, la], cs[j, la] = _sincos(th[j, la], K, SP, CP)
    c = fr[BI.shape[0]]
    for bi in range(BI.shape[0]):
        st, en, parent = BI[bi, START], BI[bi, END], BI[bi, PARENT]
        if parent < 0:
            for col in range(3):
                for k in range(3):
                    for la in range(L):
                        c[col, k, la] = R[k, col, la]
            for k in range(3):
                for la in range(L):
                    r[k, st, la] = zero
        else:
            for col in range(3):
                for k in range(3):
                    for la in range(L):
                        c[col, k, la] = fr[parent, col, k, la]
            if BI[bi, HAS_OFFSET]:
                b0 = BI[bi, BASE]
                o0, o1, o2 = BR[bi, 0], BR[bi, 1], BR[bi, 2]
                for k in range(3):
                    for la in range(L):
                        r[k, st, la] = r[k, b0, la] + (
                            (c[0, k, la] * o0 + c[1, k, la] * o1) + c[2, k, la] * o2
                        )
            j0 = BI[bi, DOF_FIRST]
            for j in range(j0, j0 + BI[bi, DOF_COUNT]):
                ax = AX[j]
                i1 = 1 if ax == 0 else (2 if ax == 1 else 0)
                i2 = 2 if ax == 0 else (0 if ax == 1 else 1)
                for k in range(3):
                    for la in range(L):
                        ci, cj = c[i1, k, la], c[i2, k, la]
                        c[i1, k, la] = cs[j, la] * ci + sn[j, la] * cj
                        c[i2, k, la] = cs[j, la] * cj - sn[j, la] * ci
        for col in range(3):
            for k in range(3):
                for la in range(L):
                    fr[bi, col, k, la] = c[col, k, la]
        l0, l1, l2 = BR[bi, 3], BR[bi, 4], BR[bi, 5]
        for k in range(3):
            for la in range(L):
                r[k, en, la] = r[k, st, la] + (
                    (c[0, k, la] * l0 + c[1, k, la] * l1) + c[2, k, la] * l2
                )


@njit(fastmath=False, inline="always")
def _snap_contacts(L, p, r, C, K):
    """p.z = -min_v r.z, then the contacts C."""
    nv = r.shape[1]
    for la in range(L):
        m = r[2, 0, la]
        for v in range(1, nv):
            m = r[2, v, la] if r[2, v, la] < m else m
        p[2, la] = -m
    for v in range(nv):
        for la in range(L):
            C[v, la] = (p[2, la] + r[2, v, la]) < K[CUSHION]


@njit(fastmath=False, inline="always")
def _topple(L, p, R, r, C, BI, BR, K, SP, CP, u, q, tmp):
    """Section 4 for lanes 0..L-1: p.xy, R and r rotated where a lane falls.
    u (2, nv, L): contacts relative to G; q (4, L): Qx, Qy, best, falls;
    tmp (12, L): G, h, M row by row."""
    zero, one = K[ZERO], K[ONE]
    nv = r.shape[1]
    for la in range(L):
        G0, G1, G2 = zero, zero, zero
        for bi in range(BI.shape[0]):
            st, en, m = BI[bi, START], BI[bi, END], BR[bi, WEIGHT]
            G0 = G0 + m * (r[0, st, la] + r[0, en, la])
            G1 = G1 + m * (r[1, st, la] + r[1, en, la])
            G2 = G2 + m * (r[2, st, la] + r[2, en, la])
        tmp[0, la], tmp[1, la], tmp[2, la] = G0, G1, G2
        for v in range(nv):
            u[0, v, la] = r[0, v, la] - G0
            u[1, v, la] = r[1, v, la] - G1
        q[0, la], q[1, la], q[2, la] = zero, zero, K[INF]
    for i in range(nv):
        for j in range(i, nv):
            some = False
            for la in range(L):
                some = some | (C[i, la] & C[j, la])
            if not some:
                continue
            for la in range(L):
                ex = u[0, j, la] - u[0, i, la]
                ey = u[1, j, la] - u[1, i, la]
                ee = ex * ex + ey * ey
                pos = ee > zero
                t = -(u[0, i, la] * ex + u[1, i, la] * ey) / (ee if pos else one)
                t = t if pos else zero
                t = t if t > zero else zero
                t = t if t < one else one
                qx = u[0, i, la] + t * ex
                qy = u[1, i, la] + t * ey
                d2 = qx * qx + qy * qy
                better = C[i, la] & C[j, la] & (d2 < q[2, la])
                q[2, la] = d2 if better else q[2, la]
                q[0, la] = qx if better else q[0, la]
                q[1, la] = qy if better else q[1, la]
    anyfall = False
    for la in range(L):
        Qx, Qy = q[0, la], q[1, la]
        delta = np.sqrt(Qx * Qx + Qy * Qy)
        ds = delta if delta > zero else one
        hx, hy = -Qx / ds, -Qy / ds
        inside = False
        for v in range(nv):
            dot = (u[0, v, la] - Qx) * hx + (u[1, v, la] - Qy) * hy
            inside = inside | (C[v, la] & (dot > K[HULL_EPS]))
        falls = not ((delta <= K[BALANCE_EPS]) | inside)
        q[3, la] = one if falls else zero
        anyfall = anyfall | falls
        tmp[3, la], tmp[4, la], q[2, la] = hx, hy, delta
    if not anyfall:
        return
    for la in range(L):
        H = p[2, la] + tmp[2, la]
        M = _fall_matrix(tmp[3, la], tmp[4, la], q[2, la], H, K, SP, CP)
        f = q[3, la] > zero
        for col in range(3):
            x, y, z = R[0, col, la], R[1, col, la], R[2, col, la]
            for i in range(3):
                nx = (M[3 * i] * x + M[3 * i + 1] * y) + M[3 * i + 2] * z
                R[i, col, la] = nx if f else R[i, col, la]
        for v in range(nv):
            x, y, z = r[0, v, la], r[1, v, la], r[2, v, la]
            nx = (M[0] * x + M[1] * y) + M[2] * z
            ny = (M[3] * x + M[4] * y) + M[5] * z
            nz = (M[6] * x + M[7] * y) + M[8] * z
            r[0, v, la] = nx if f else x
            r[1, v, la] = ny if f else y
            r[2, v, la] = nz if f else z
        px, py = tmp[0, la] + q[0, la], tmp[1, la] + q[1, la]
        vx, vy, vz = -px, -py, p[2, la]
        mvx = (M[0] * vx + M[1] * vy) + M[2] * vz
        mvy = (M[3] * vx + M[4] * vy) + M[5] * vz
        p[0, la] = p[0, la] + (px + mvx) if f else p[0, la]
        p[1, la] = p[1, la] + (py + mvy) if f else p[1, la]


@njit(fastmath=False)
def _block(s0, L, nv, frames, rotation, A, B, S, Ctab, BI, BR, AX, DR, K, SP, CP):
    """Fitness of stickles s0..s0+L-1 after `frames` frames (physics.md §3)."""
    dt, W, nd = K.dtype, LANES, AX.shape[0]
    zero, one = K[ZERO], K[ONE]
    p = np.zeros((3, W), dtype=dt)
    R = np.zeros((3, 3, W), dtype=dt)
    fr = np.empty((BI.shape[0] + 1, 3, 3, W), dtype=dt)
    r = np.empty((3, nv, W), dtype=dt)
    w = np.empty((3, nv, W), dtype=dt)
    C = np.zeros((nv, W), dtype=np.bool_)
    th = np.zeros((nd, W), dtype=dt)
    om = np.zeros((nd, W), dtype=dt)
    sn, cs = np.empty((nd, W), dtype=dt), np.empty((nd, W), dtype=dt)
    u, q, tmp = np.empty((2, nv, W), dt), np.empty((4, W), dt), np.empty((5, W), dt)
    com0, out = np.zeros(W, dtype=dt), np.empty(W, dtype=dt)
    for i in range(3):
        R[i, i, :] = one
    for n in range(frames + 1):
        _pose(
            s0, L, n, A, B, S, Ctab, BI, BR, AX, DR, K, SP, CP, R, th, om, fr, r, sn, cs
        )
        if n:
            for la in range(L):
                cnt, sx, sy = zero, zero, zero
                for v in range(nv):
                    c = C[v, la]
                    cnt = cnt + (one if c else zero)
                    sx = sx + (w[0, v, la] - (p[0, la] + r[0, v, la]) if c else zero)
                    sy = sy + (w[1, v, la] - (p[1, la] + r[1, v, la]) if c else zero)
                some = cnt > zero
                safe = cnt if some else one
                p[0, la] = p[0, la] + (sx / safe if some else zero)
                p[1, la] = p[1, la] + (sy / safe if some else zero)
        _snap_contacts(L, p, r, C, K)
        if n and rotation:
            _topple(L, p, R, r, C, BI, BR, K, SP, CP, u, q, tmp)
            _snap_contacts(L, p, r, C, K)
        for k in range(3):
            for v in range(nv):
                for la in range(L):
                    w[k, v, la] = p[k, la] + r[k, v, la]
        if n == 0 or n == frames:
            for la in range(L):
                X = _com_x(w[0, :, la], BI, BR, K)
                if n == 0:
                    com0[la] = X
                out[la] = X - com0[la]
    return out


@njit(parallel=True, fastmath=False)
def rollouts(nv, frames, rotation, A, B, S, Ctab, BI, BR, AX, DR, K, SP, CP):
    """Fitness (batch,) of every stickle, LANES stickles per block."""
    batch = A.shape[0]
    n_blocks = (batch + LANES - 1) // LANES
    out = np.empty(batch, dtype=K.dtype)
    for blk in prange(n_blocks):
        s0 = blk * LANES
        L = min(LANES, batch - s0)
        f = _block(
            s0, L, nv, frames, rotation, A, B, S, Ctab, BI, BR, AX, DR, K, SP, CP
        )
        out[s0 : s0 + L] = f[:L]
    return out


class NumbaVecEngine(NumbaEngine):
    """The batch-vectorised numba peer behind `evaluate(job)` (fitness only)."""

    name = "numba-vec"

    def evaluate(self, job: Job) -> Evaluation:
        out = rollouts(*kernel_inputs(job, self.precision))
        return Evaluation(out.astype(np.float64))
