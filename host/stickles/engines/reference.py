"""The numpy reference engine: docs/physics.md, clear rather than clever.

Vectorised over the batch (the last axis of every internal array), with a
Python loop over frames. Every operation is written in the order the spec
gives, so that the OpenCL kernel can reproduce it bit for bit: no np.sum, no
matmul, no np.sin in the physics, and every branch a masked select.
"""

import numpy as np

from ..limbs import group_matrix, shares
from ..numerics import constants, dtype_of, select_max, select_min
from .base import Evaluation, Job, State
from .inputs import (
    BodyTables,
    actuate,
    actuator,
    body_tables,
    gene_coefficients,
    sine_table,
)


def sincos(
    x: np.ndarray, k: dict[str, float], dt: type
) -> tuple[np.ndarray, np.ndarray]:
    """The recipe's polynomial sin and cos of x, |x| <= pi (physics.md §5)."""
    one = dt(1)
    n = ((x > dt(k["PIO4"])).astype(dt) + (x > dt(k["PIO4_3"])).astype(dt)) - (
        x < dt(-k["PIO4"])
    ).astype(dt)
    n = n - (x < dt(-k["PIO4_3"])).astype(dt)
    r = (x - n * dt(k["PIO2_HI"])) - n * dt(k["PIO2_LO"])
    z = r * r
    m = sum(1 for name in k if name[0] == "S" and name[1:].isdigit())
    ps = dt(k[f"S{m}"])
    for i in range(m - 1, 0, -1):
        ps = dt(k[f"S{i}"]) + z * ps
    s = r + (r * z) * ps
    pc = dt(k[f"C{m + 1}"])
    for i in range(m, 1, -1):
        pc = dt(k[f"C{i}"]) + z * pc
    c = (one - dt(0.5) * z) + (z * z) * pc
    q = np.mod(n, dt(4))
    sin = np.where(q == 0, s, np.where(q == 1, c, np.where(q == 2, -s, -c)))
    cos = np.where(q == 0, c, np.where(q == 1, -s, np.where(q == 2, -c, s)))
    return sin, cos


class _Rollout:
    """One job's physics, batch last: p (3, B), R (3, 3, B), r and w (3, nv, B)."""

    def __init__(self, job: Job, precision: str):
        self.dt = dtype_of(precision)
        self.k = constants(precision)
        self.body: BodyTables = body_tables(job.body, precision)
        self.world = job.world
        self.S, self.C = sine_table(job.world, job.ns, precision)
        A, B = gene_coefficients(job.genomes, precision)
        self.A = np.moveaxis(A, 0, -1)  # (n_dof, ns, batch)
        self.B = np.moveaxis(B, 0, -1)
        self.batch = job.batch
        self.ns = job.ns
        self.act = actuator(job.body, job.world, precision)
        self.pairs = np.array(
            [
                (i, j)
                for i in range(self.body.n_vertices)
                for j in range(i, self.body.n_vertices)
            ]
        )

    def targets(self, n: int) -> np.ndarray:
        """The controller's joint targets (n_dof, batch) at frame n."""
        dt, b = self.dt, self.body
        F = np.zeros(self.A.shape[::2], dtype=dt)
        for k in range(self.ns):
            F = F + self.A[:, k] * self.S[n, k]
            F = F + self.B[:, k] * self.C[n, k]
        F = select_min(select_max(F, dt(-1)), dt(1))
        Fp = select_max(F, dt(0))
        Fn = select_max(-F, dt(0))
        return (b.neutral[:, None] + Fp * b.up[:, None]) - Fn * b.down[:, None]

    def pose(self, theta: np.ndarray, R: np.ndarray) -> np.ndarray:
        """Vertex offsets from the pelvis r (3, nv, batch) for joint angles
        theta (n_dof, batch) and torso orientation R."""
        b = self.body
        sin, cos = sincos(theta, self.k, self.dt)
        r = np.zeros((3, b.n_vertices, self.batch), dtype=self.dt)
        frames: list[list[np.ndarray]] = []
        for bi in range(len(b.parent)):
            if b.parent[bi] < 0:
                cols = [R[:, 0], R[:, 1], R[:, 2]]
            else:
                pc = frames[b.parent[bi]]
                cols = list(pc)
                if b.has_offset[bi]:
                    o = b.offset[bi]
                    r[:, b.start[bi]] = r[:, b.base[bi]] + (
                        (pc[0] * o[0] + pc[1] * o[1]) + pc[2] * o[2]
                    )
                for j in range(b.dof_first[bi], b.dof_first[bi] + b.dof_count[bi]):
                    i1, i2 = ((1, 2), (2, 0), (0, 1))[b.axis[j]]
                    c, s = cos[j], sin[j]
                    ci, cj = cols[i1], cols[i2]
                    cols[i1] = c * ci + s * cj
                    cols[i2] = c * cj - s * ci
            frames.append(cols)
            ld = b.ldir[bi]
            r[:, b.end[bi]] = r[:, b.start[bi]] + (
                (cols[0] * ld[0] + cols[1] * ld[1]) + cols[2] * ld[2]
            )
        return r

    def snap(self, r: np.ndarray) -> np.ndarray:
        """p.z that puts the lowest vertex at z = 0."""
        m = r[2, 0]
        for v in range(1, self.body.n_vertices):
            m = np.where(r[2, v] < m, r[2, v], m)
        return -m

    def contacts(self, pz: np.ndarray, r: np.ndarray) -> np.ndarray:
        return (pz + r[2]) < self.dt(self.world.cushion)

    def com(self, r: np.ndarray) -> np.ndarray:
        """G (3, batch): centre of mass relative to the pelvis."""
        b = self.body
        G = np.zeros((3, self.batch), dtype=self.dt)
        for bi in range(len(b.parent)):
            G = G + b.weight[bi] * (r[:, b.start[bi]] + r[:, b.end[bi]])
        return G

    def init(self) -> State:
        dt = self.dt
        R = np.zeros((3, 3, self.batch), dtype=dt)
        for i in range(3):
            R[i, i] = dt(1)
        p = np.zeros((3, self.batch), dtype=dt)
        theta = self.targets(0)
        omega = np.zeros_like(theta)
        r = self.pose(theta, R)
        p[2] = self.snap(r)
        C = self.contacts(p[2], r)
        w = p[:, None] + r
        return self._pack(0, p, R, w, C, self.com_x(w[0]), theta, omega)

    def topple(self, p, R, r, C):
        """Section 4: returns the new (p.xy, R, r) and the falling mask."""
        dt, k = self.dt, self.k
        zero, one = dt(0), dt(1)
        G = self.com(r)
        ux = r[0] - G[0]
        uy = r[1] - G[1]
        i, j = self.pairs[:, 0], self.pairs[:, 1]
        ex = ux[j] - ux[i]
        ey = uy[j] - uy[i]
        ee = ex * ex + ey * ey
        pos = ee > zero
        t = np.where(pos, -(ux[i] * ex + uy[i] * ey) / np.where(pos, ee, one), zero)
        t = select_min(select_max(t, zero), one)
        qx = ux[i] + t * ex
        qy = uy[i] + t * ey
        d2 = np.where(C[i] & C[j], qx * qx + qy * qy, np.inf)
        best = np.argmin(d2, axis=0)[None]
        Qx = np.take_along_axis(qx, best, 0)[0]
        Qy = np.take_along_axis(qy, best, 0)[0]
        delta = np.sqrt(Qx * Qx + Qy * Qy)
        ds = np.where(delta > zero, delta, one)
        hx = -Qx / ds
        hy = -Qy / ds
        inside = np.zeros(self.batch, dtype=bool)
        for v in range(self.body.n_vertices):
            dot = (ux[v] - Qx) * hx + (uy[v] - Qy) * hy
            inside = inside | (C[v] & (dot > dt(k["HULL_EPS"])))
        falls = ~((delta <= dt(k["BALANCE_EPS"])) | inside)
        H = p[2] + G[2]
        L = np.sqrt(delta * delta + H * H)
        Ls = np.where(L > zero, L, one)
        g0 = dt(self.world.gravity)
        phi = (np.sqrt(g0 / Ls) * (delta / Ls)) * dt(self.world.dt)
        phi = select_min(phi, H / Ls)
        s, c = sincos(phi, k, dt)
        ax, ay = -hy, hx
        kk = one - c
        M01 = (ax * ay) * kk
        M = (
            (c + (ax * ax) * kk, M01, ay * s),
            (M01, c + (ay * ay) * kk, -(ax * s)),
            (-(ay * s), ax * s, c),
        )

        def mul(x, y, z):
            return tuple((Mi[0] * x + Mi[1] * y) + Mi[2] * z for Mi in M)

        R2 = np.empty_like(R)
        for col in range(3):
            R2[:, col] = mul(R[0, col], R[1, col], R[2, col])
        r2 = np.array(mul(r[0], r[1], r[2]))
        px, py = G[0] + Qx, G[1] + Qy
        vx, vy, _ = mul(-px, -py, p[2])
        pxy = np.array([p[0] + (px + vx), p[1] + (py + vy)])
        return (
            np.where(falls, pxy, p[:2]),
            np.where(falls, R2, R),
            np.where(falls, r2, r),
            falls,
        )

    def step(self, state: State, n: int) -> State:
        dt = self.dt
        p, R, w, C, theta, omega = self._unpack(state)
        theta, omega = actuate(theta, omega, self.targets(n), self.act, 0)
        r = self.pose(theta, R)
        cnt = np.zeros(self.batch, dtype=dt)
        sx = np.zeros(self.batch, dtype=dt)
        sy = np.zeros(self.batch, dtype=dt)
        for v in range(self.body.n_vertices):
            cnt = cnt + np.where(C[v], dt(1), dt(0))
            sx = sx + np.where(C[v], w[0, v] - (p[0] + r[0, v]), dt(0))
            sy = sy + np.where(C[v], w[1, v] - (p[1] + r[1, v]), dt(0))
        some = cnt > dt(0)
        safe = np.where(some, cnt, dt(1))
        p = p.copy()
        p[0] = p[0] + np.where(some, sx / safe, dt(0))
        p[1] = p[1] + np.where(some, sy / safe, dt(0))
        p[2] = self.snap(r)
        C = self.contacts(p[2], r)
        if self.world.rotation:
            p[:2], R, r, _ = self.topple(p, R, r, C)
            p[2] = self.snap(r)
            C = self.contacts(p[2], r)
        return self._pack(n, p, R, p[:, None] + r, C, state.com0, theta, omega)

    def com_x(self, wx: np.ndarray) -> np.ndarray:
        """World centre of mass x (batch,) from vertex x (nv, batch)."""
        b = self.body
        X = np.zeros(self.batch, dtype=self.dt)
        for bi in range(len(b.parent)):
            X = X + b.weight[bi] * (wx[b.start[bi]] + wx[b.end[bi]])
        return X

    def fitness(self, state: State) -> np.ndarray:
        X = self.com_x(np.moveaxis(state.w[:, :, 0], 0, -1))
        return (X - state.com0).astype(np.float64)

    def _pack(self, n, p, R, w, C, com0, theta, omega) -> State:
        return State(
            n,
            p.T.copy(),
            np.moveaxis(R, -1, 0).copy(),
            w.transpose(2, 1, 0).copy(),
            C.T.copy(),
            com0.copy(),
            theta.T.copy(),
            omega.T.copy(),
        )

    def _unpack(self, s: State):
        return (
            s.p.T.copy(),
            np.moveaxis(s.R, 0, -1).copy(),
            s.w.transpose(2, 1, 0).copy(),
            s.contact.T.copy(),
            s.theta.T.astype(self.dt),
            s.omega.T.astype(self.dt),
        )


class ReferenceEngine:
    """The numpy engine, in float64 or float32."""

    name = "numpy"

    def __init__(self, precision: str):
        self.precision = precision
        dtype_of(self.precision)

    def provenance(self) -> dict:
        """What stickles.results.provenance records of this engine."""
        return {"engine": self.name, "precision": self.precision, "device": "numpy"}

    def initial_state(self, job: Job) -> State:
        return _Rollout(job, self.precision).init()

    def advance(self, job: Job, state: State, frames: int) -> State:
        """The state after `frames` more frames (step-wise agreement checks)."""
        ro = _Rollout(job, self.precision)
        for n in range(state.frame + 1, state.frame + frames + 1):
            state = ro.step(state, n)
        return state

    def evaluate(self, job: Job) -> Evaluation:
        ro = _Rollout(job, self.precision)
        state = ro.init()
        rec = list(job.record)
        verts, conts = [], []
        groups = group_matrix(job.body)  # (n_groups, n_vertices)
        counts = np.zeros((job.batch, len(groups)), dtype=np.int64)
        for n in range(job.world.frames + 1):
            if n:
                state = ro.step(state, n)
                if job.descriptors:
                    counts += (state.contact[:, None, :] & groups).any(axis=2)
            if rec:
                verts.append(state.w[rec])
                conts.append(state.contact[rec])
        return Evaluation(
            ro.fitness(state),
            np.stack(verts, 1) if rec else None,
            np.stack(conts, 1) if rec else None,
            shares(counts, job.world.frames) if job.descriptors else None,
        )
