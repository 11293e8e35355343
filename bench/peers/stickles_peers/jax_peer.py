"""A JAX peer of the Stickleworld physics (docs/physics.md), on the CPU.

What a JAX user would write: the physics of ONE stickle and one frame as a
function of its state, `jax.vmap` over the batch, `jax.lax.scan` over the
frames, the whole rollout under one `jax.jit`. It does the same operations in
the same order as the numpy reference (host/stickles/engines/reference.py):
every branch a `jnp.where`, min and max as the spec's ternaries, the recipe's
polynomial sincos, the hull scan over all vertex pairs with the first smallest
distance winning (`argmin`). float64 needs `jax_enable_x64`, which this module
turns on when it is imported; every constant is a scalar of the working
precision, so float32 stays float32.

XLA's CPU backend always allows LLVM to fuse a multiply and an add into an
FMA (there is no flag against it), which changes bits. So unless XLA_FLAGS
already names an ISA, the peer caps the ISA at AVX (`--xla_cpu_max_isa=AVX`,
no FMA, 256-bit vectors) and sets `--xla_cpu_enable_fast_math=false` before
XLA starts: then its fitness has the reference's bits in both precisions
(tests/test_vec_peers.py). With `XLA_FLAGS=--xla_cpu_max_isa=AVX512` it uses
the whole CPU, FMAs included, and agrees only to rounding.

Shapes, per stickle: p (3,), R (3, 3), w (3, nv), C (nv,), theta and omega
(n_dof,).
"""

import os
import sys

EXACT_FLAGS = {"xla_cpu_max_isa": "AVX", "xla_cpu_enable_fast_math": "false"}
if "jax" not in sys.modules:  # the flags are read when XLA starts
    flags = os.environ.get("XLA_FLAGS", "")
    for name, value in EXACT_FLAGS.items():
        if name not in flags:
            flags = f"{flags} --{name}={value}"
    os.environ["XLA_FLAGS"] = flags.strip()

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from stickles.engines.base import Evaluation, Job  # noqa: E402
from stickles.engines.inputs import (  # noqa: E402
    actuator,
    body_tables,
    gene_coefficients,
    sine_table,
)
from stickles.numerics import constants, dtype_of  # noqa: E402

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_platforms", "cpu")


def _max(a, b):
    return jnp.where(a > b, a, b)


def _min(a, b):
    return jnp.where(a < b, a, b)


class _Physics:
    """One job's tables as constants of the traced functions."""

    def __init__(self, job: Job, precision: str):
        dt = dtype_of(precision)
        self.dt, self.k, self.w = dt, constants(precision), job.world
        self.b = body_tables(job.body, precision)
        self.act = actuator(job.body, job.world, precision)
        nv = self.b.n_vertices
        pairs = np.array([(i, j) for i in range(nv) for j in range(i, nv)])
        self.pi, self.pj = pairs[:, 0], pairs[:, 1]
        self.m = sum(1 for n in self.k if n[0] == "S" and n[1:].isdigit())

    def c(self, x):
        return self.dt(x)

    def sincos(self, x):
        k, c = self.k, self.c
        n = (
            jnp.where(x > c(k["PIO4"]), c(1), c(0))
            + jnp.where(x > c(k["PIO4_3"]), c(1), c(0))
        ) - jnp.where(x < c(-k["PIO4"]), c(1), c(0))
        n = n - jnp.where(x < c(-k["PIO4_3"]), c(1), c(0))
        r = (x - n * c(k["PIO2_HI"])) - n * c(k["PIO2_LO"])
        z = r * r
        ps = c(k[f"S{self.m}"])
        for i in range(self.m - 1, 0, -1):
            ps = c(k[f"S{i}"]) + z * ps
        s = r + (r * z) * ps
        pc = c(k[f"C{self.m + 1}"])
        for i in range(self.m, 1, -1):
            pc = c(k[f"C{i}"]) + z * pc
        co = (c(1) - c(0.5) * z) + (z * z) * pc
        sin = jnp.where(n == 0, s, jnp.where(n == 1, co, jnp.where(n == -1, -co, -s)))
        cos = jnp.where(n == 0, co, jnp.where(n == 1, -s, jnp.where(n == -1, s, -co)))
        return sin, cos

    def target(self, A, B, Sn, Cn):
        """The controller's targets (n_dof,); A, B (n_dof, ns), Sn, Cn (ns,)."""
        b, c = self.b, self.c
        F = jnp.zeros(A.shape[0], dtype=self.dt)
        for k in range(A.shape[1]):
            F = F + A[:, k] * Sn[k]
            F = F + B[:, k] * Cn[k]
        F = _min(_max(F, c(-1)), c(1))
        Fp = _max(F, c(0))
        Fn = _max(-F, c(0))
        return (b.neutral + Fp * b.up) - Fn * b.down

    def pose(self, theta, R):
        """Offsets r (3, nv) for angles theta (n_dof,) and orientation R."""
        b = self.b
        sin, cos = self.sincos(theta)
        r = [None] * b.n_vertices
        frames = []
        for bi in range(len(b.parent)):
            if b.parent[bi] < 0:
                cols = [R[:, 0], R[:, 1], R[:, 2]]
                r[b.start[bi]] = jnp.zeros(3, dtype=self.dt)
            else:
                pc = frames[b.parent[bi]]
                cols = list(pc)
                if b.has_offset[bi]:
                    o = b.offset[bi]
                    r[b.start[bi]] = r[b.base[bi]] + (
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
            r[b.end[bi]] = r[b.start[bi]] + (
                (cols[0] * ld[0] + cols[1] * ld[1]) + cols[2] * ld[2]
            )
        return jnp.stack(r, axis=1)

    def snap(self, rz):
        m = rz[0]
        for v in range(1, rz.shape[0]):
            m = jnp.where(rz[v] < m, rz[v], m)
        return -m

    def contacts(self, pz, rz):
        return (pz + rz) < self.c(self.w.cushion)

    def com(self, r):
        b = self.b
        G = jnp.zeros(3, dtype=self.dt)
        for bi in range(len(b.parent)):
            G = G + b.weight[bi] * (r[:, b.start[bi]] + r[:, b.end[bi]])
        return G

    def com_x(self, wx):
        b = self.b
        X = self.c(0)
        for bi in range(len(b.parent)):
            X = X + b.weight[bi] * (wx[b.start[bi]] + wx[b.end[bi]])
        return X

    def topple(self, p, R, r, C):
        """Section 4: the new (p, R, r) of one stickle."""
        k, c = self.k, self.c
        zero, one = c(0), c(1)
        G = self.com(r)
        ux, uy = r[0] - G[0], r[1] - G[1]
        i, j = self.pi, self.pj
        ex = ux[j] - ux[i]
        ey = uy[j] - uy[i]
        ee = ex * ex + ey * ey
        pos = ee > zero
        t = jnp.where(pos, -(ux[i] * ex + uy[i] * ey) / jnp.where(pos, ee, one), zero)
        t = _min(_max(t, zero), one)
        qx = ux[i] + t * ex
        qy = uy[i] + t * ey
        d2 = jnp.where(C[i] & C[j], qx * qx + qy * qy, c(np.inf))
        best = jnp.argmin(d2)
        Qx, Qy = qx[best], qy[best]
        delta = jnp.sqrt(Qx * Qx + Qy * Qy)
        ds = jnp.where(delta > zero, delta, one)
        hx, hy = -Qx / ds, -Qy / ds
        dot = (ux - Qx) * hx + (uy - Qy) * hy
        inside = jnp.any(C & (dot > c(k["HULL_EPS"])))
        falls = ~((delta <= c(k["BALANCE_EPS"])) | inside)
        H = p[2] + G[2]
        L = jnp.sqrt(delta * delta + H * H)
        Ls = jnp.where(L > zero, L, one)
        phi = (jnp.sqrt(c(self.w.gravity) / Ls) * (delta / Ls)) * c(self.w.dt)
        phi = _min(phi, H / Ls)
        s, co = self.sincos(phi)
        ax, ay = -hy, hx
        kk = one - co
        M01 = (ax * ay) * kk
        M = (
            (co + (ax * ax) * kk, M01, ay * s),
            (M01, co + (ay * ay) * kk, -(ax * s)),
            (-(ay * s), ax * s, co),
        )

        def mul(x, y, z):
            return [(Mi[0] * x + Mi[1] * y) + Mi[2] * z for Mi in M]

        R2 = jnp.stack(
            [jnp.stack(mul(R[0, cl], R[1, cl], R[2, cl])) for cl in range(3)], 1
        )
        r2 = jnp.stack(mul(r[0], r[1], r[2]))
        px, py = G[0] + Qx, G[1] + Qy
        vx, vy, _ = mul(-px, -py, p[2])
        pxy = jnp.stack([p[0] + (px + vx), p[1] + (py + vy), p[2]])
        return (
            jnp.where(falls, pxy, p),
            jnp.where(falls, R2, R),
            jnp.where(falls, r2, r),
        )

    def init(self, A, B, S0, C0):
        """The state at t = 0 of one stickle and its baseline com0."""
        R = jnp.eye(3, dtype=self.dt)
        theta = self.target(A, B, S0, C0)
        r = self.pose(theta, R)
        pz = self.snap(r[2])
        p = jnp.stack([self.c(0), self.c(0), pz])
        C = self.contacts(pz, r[2])
        w = p[:, None] + r
        return (p, R, w, C, theta, jnp.zeros_like(theta)), self.com_x(w[0])

    def actuate(self, theta, omega, tgt):
        """(θ', ω') one frame on toward tgt (physics.md §2), per DOF (n_dof,)."""
        a, c = self.act, self.c
        lim = a.lim
        d = tgt - theta
        if not a.second_order:
            down = jnp.where(d < -lim, theta - lim, tgt)
            return jnp.where(d > lim, theta + lim, down), omega
        m = jnp.where(d < c(0), -d, d)
        sb = jnp.sqrt(a.acc2 * m)
        v = _min(sb, lim)
        u = jnp.where(d > v, v, jnp.where(d < -v, -v, d))
        e = u - omega
        slower = jnp.where(e < -a.acc, omega - a.acc, u)
        w1 = jnp.where(e > a.acc, omega + a.acc, slower)
        t1 = theta + w1
        above, below = t1 > a.hi, t1 < a.lo
        return (
            jnp.where(above, a.hi, jnp.where(below, a.lo, t1)),
            jnp.where(above | below, c(0), w1),
        )

    def step(self, state, A, B, Sn, Cn):
        """One frame of one stickle (section 3)."""
        c = self.c
        p, R, w, C, theta, omega = state
        theta, omega = self.actuate(theta, omega, self.target(A, B, Sn, Cn))
        r = self.pose(theta, R)
        cnt, sx, sy = c(0), c(0), c(0)
        for v in range(self.b.n_vertices):
            cnt = cnt + jnp.where(C[v], c(1), c(0))
            sx = sx + jnp.where(C[v], w[0, v] - (p[0] + r[0, v]), c(0))
            sy = sy + jnp.where(C[v], w[1, v] - (p[1] + r[1, v]), c(0))
        some = cnt > c(0)
        safe = jnp.where(some, cnt, c(1))
        p = jnp.stack(
            [
                p[0] + jnp.where(some, sx / safe, c(0)),
                p[1] + jnp.where(some, sy / safe, c(0)),
                self.snap(r[2]),
            ]
        )
        C = self.contacts(p[2], r[2])
        if self.w.rotation:
            p, R, r = self.topple(p, R, r, C)
            p = p.at[2].set(self.snap(r[2]))
            C = self.contacts(p[2], r[2])
        return (p, R, p[:, None] + r, C, theta, omega)


def rollout_function(job: Job, precision: str):
    """A jitted f(A, B, S, Ctab) -> fitness (batch,) for jobs shaped like `job`
    (A, B: (batch, n_dof, ns); S, Ctab: (frames + 1, ns))."""
    ph = _Physics(job, precision)
    init = jax.vmap(ph.init, in_axes=(0, 0, None, None))
    step = jax.vmap(ph.step, in_axes=(0, 0, 0, None, None))

    def run(A, B, S, Ctab):
        state, com0 = init(A, B, S[0], Ctab[0])

        def frame(st, row):
            return step(st, A, B, row[0], row[1]), None

        state, _ = jax.lax.scan(frame, state, (S[1:], Ctab[1:]))
        return jax.vmap(ph.com_x)(state[2][:, 0]) - com0

    return jax.jit(run)


class JaxEngine:
    """The JAX peer behind the engines' `evaluate(job)` (fitness only). One
    compiled function per (body, world, NS, batch, precision)."""

    name = "jax"
    default_precision = "float64"

    def __init__(self, precision: str | None = None):
        self.precision = precision or self.default_precision
        dtype_of(self.precision)
        self._compiled = {}

    def evaluate(self, job: Job) -> Evaluation:
        w = job.world
        key = (repr(job.body), w, job.ns, job.batch)
        if key not in self._compiled:
            self._compiled[key] = rollout_function(job, self.precision)
        S, Ctab = sine_table(w, job.ns, self.precision)
        A, B = gene_coefficients(job.genomes, self.precision)
        out = self._compiled[key](A, B, S, Ctab)
        return Evaluation(np.asarray(out).astype(np.float64))
