"""Joint angles of the sum-of-sines controller, on the host (docs/physics.md §2).

The same tables, operations and order as the engines, so the angles match the
ones the engines pose the body with.
"""

import numpy as np

from .body import Body
from .numerics import dtype_of
from .tables import body_tables, check_genomes, gene_coefficients, sine_table
from .world import World


def joint_angles(genomes: np.ndarray, body: Body, world: World,
                 precision: str = "float64") -> np.ndarray:
    """Angles (batch, frames + 1, n_dof) in radians of genomes
    (batch, n_dof, ns, 2), at t = n * dt for n = 0 .. frames.

    In the working precision: F = 0; for k: F = F + A·S, then F = F + B·C;
    F clamped to [-1, 1]; θ = (neutral + max(F, 0)·up) - max(-F, 0)·down.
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
    F = np.minimum(np.maximum(F, dt(-1)), dt(1))
    up = np.maximum(F, dt(0)) * t.up
    down = np.maximum(-F, dt(0)) * t.down
    return (t.neutral + up) - down
