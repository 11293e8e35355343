"""The peers' inputs: a job as the tables, constants and coefficients the
numba and Taichi peers' kernels take, every real in the working precision
(numba promotes float32 * a Python float to float64, so no constant is a
literal), and the column indices into them.

Shapes: A, B (batch, n_dof, ns); S, Ctab (frames + 1, ns); BI (n_bones, 7)
int64; BR (n_bones, 7); AX (n_dof,) int64; DR (n_dof, 6); K (15,); SP, CP
(m,) the sincos recipe's polynomial coefficients.
"""

import numpy as np

from stickles.engines.base import Job
from stickles.engines.inputs import actuator, body_tables, gene_coefficients, sine_table
from stickles.numerics import constants, dtype_of

# Indices into the constants vector K (the working precision).
ZERO, ONE, HALF, PIO4, PIO4_3, PIO2_HI, PIO2_LO = range(7)
BALANCE_EPS, HULL_EPS, CUSHION, GRAVITY, DT, INF, ACC, ACC2 = range(7, 15)
# Columns of the per-bone int table BI and real table BR.
PARENT, START, END, BASE, HAS_OFFSET, DOF_FIRST, DOF_COUNT = range(7)
WEIGHT = 6  # BR: offset[0:3], ldir[3:6], weight
# Columns of the per-DOF real table DR.
NEUTRAL, UP, DOWN, LO, HI, LIM = range(6)


def kernel_inputs(job: Job, precision: str) -> tuple:
    """The arguments of the peers' `rollouts` for `job`, every real in `precision`."""
    dt = dtype_of(precision)
    t = body_tables(job.body, precision)
    k = constants(precision)
    w = job.world
    K = np.array(
        [0.0, 1.0, k["HALF"], k["PIO4"], k["PIO4_3"], k["PIO2_HI"], k["PIO2_LO"]]
        + [k["BALANCE_EPS"], k["HULL_EPS"], w.cushion, w.gravity, w.dt, np.inf]
        + list(w.accel_steps)
    ).astype(dt)
    m = sum(1 for name in k if name[0] == "S" and name[1:].isdigit())
    SP = np.array([k[f"S{i}"] for i in range(1, m + 1)]).astype(dt)
    CP = np.array([k[f"C{i}"] for i in range(2, m + 2)]).astype(dt)
    BI = np.stack(
        [t.parent, t.start, t.end, t.base, t.has_offset, t.dof_first, t.dof_count],
        axis=1,
    ).astype(np.int64)
    BR = np.concatenate([t.offset, t.ldir, t.weight[:, None]], axis=1).astype(dt)
    act = actuator(job.body, w, precision)
    DR = np.stack([t.neutral, t.up, t.down, act.lo, act.hi, act.lim], axis=1)
    S, Ctab = sine_table(w, job.ns, precision)
    A, B = gene_coefficients(job.genomes, precision)
    head = (t.n_vertices, w.frames, bool(w.rotation))
    return head + (A, B, S, Ctab, BI, BR, t.axis.astype(np.int64), DR, K, SP, CP)
