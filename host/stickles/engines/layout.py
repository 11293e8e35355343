"""Packing jobs into the kernel's buffers (the layout in kernels/stickleworld.cl).

Stickles go into chunks of VW lanes (one work-item each). A chunk holds
stickles of one job only, so its lanes share a body, a world and NS; padding
lanes carry a zero genome and are dropped on the way out.

The field order of a chunk's ints, a bone's ints and the per bone and per DOF
reals is written here only: `layout_defines` hands it to the kernel's build as
-D CH_*, B_*, B_REALS and D_REALS.
"""

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..body import Body
from ..limbs import group_matrix
from ..numerics import dtype_of
from ..rows import over_rows
from .base import Job, State
from .inputs import actuator, body_tables, gene_terms, gene_terms32, sine_table

# a chunk's ints: its body's ints and reals (offsets into itab and rtab), its
# world's reals, NS, its first coef vector, its first rec vector (-1: none),
# the sine table's NS, the world's rotation and frames
CHUNK_FIELDS = (
    "IBODY",
    "RBODY",
    "WORLD",
    "NS",
    "COEF",
    "REC",
    "NS_STRIDE",
    "ROTATION",
    "FRAMES",
)
CH_INTS = len(CHUNK_FIELDS)
CH_COEF = CHUNK_FIELDS.index("COEF")
BONE_FIELDS = (  # a bone's ints in itab
    "PARENT",
    "START",
    "END",
    "BASE",
    "HAS_OFFSET",
    "DOF_FIRST",
    "DOF_COUNT",
)
B_INTS = len(BONE_FIELDS)
BONE_REALS = (("offset", 3), ("ldir", 3), ("weight", 1))  # a bone's reals in rtab
B_REALS = sum(n for _, n in BONE_REALS)
DOF_REALS = ("neutral", "up", "down", "lo", "hi", "lim")  # a DOF's reals in rtab
# a world's reals in rtab, before its sine table: acc and acc2 the actuator's
# acceleration step and its double (World.accel_steps)
WORLD_REALS = ("cushion", "gravity", "dt", "acc", "acc2")


def layout_defines() -> list[str]:
    """The layout as the kernel's -D build options: CH_<field> and CH_INTS,
    B_<field> and B_INTS, BR_<real> (where a bone's reals start) and
    B_REALS, D_<real> and D_REALS, W_<real> and W_REALS."""
    bone_reals = [n for n, size in BONE_REALS for _ in range(size)]
    fields = [(f"CH_{f}", i) for i, f in enumerate(CHUNK_FIELDS)]
    fields += [(f"B_{f}", i) for i, f in enumerate(BONE_FIELDS)]
    fields += [(f"BR_{n.upper()}", bone_reals.index(n)) for n, _ in BONE_REALS]
    fields += [(f"D_{n.upper()}", i) for i, n in enumerate(DOF_REALS)]
    fields += [(f"W_{n.upper()}", i) for i, n in enumerate(WORLD_REALS)]
    fields += [
        ("CH_INTS", CH_INTS),
        ("B_INTS", B_INTS),
        ("B_REALS", B_REALS),
        ("D_REALS", len(DOF_REALS)),
        ("W_REALS", len(WORLD_REALS)),
    ]
    return [f"-D{name}={value}" for name, value in fields]


def descriptor_counts(
    desc: np.ndarray, first: int, batch: int, n_groups: int
) -> np.ndarray:
    """The kernel's per-group frame counts (n_chunks * n_groups vectors of vw
    REALs) of one job's `batch` stickles from chunk `first`, as int64
    (batch, n_groups)."""
    vw = desc.shape[-1]
    n = -(-batch // vw)
    block = desc.reshape(-1, n_groups, vw)[first : first + n]
    return block.transpose(0, 2, 1).reshape(n * vw, n_groups)[:batch].astype(np.int64)


def state_len(max_v: int, max_dof: int) -> int:
    """Vectors of state per chunk: p, R, w, contact, com0, theta, omega."""
    return 3 + 9 + 3 * max_v + max_v + 1 + 2 * max_dof


@dataclass
class Packed:
    """The kernel's inputs for a list of jobs.

    chunks: (n_chunks, CH_INTS) int32; itab int32; rtab, coef: flat REAL arrays;
    spans: per job (first chunk, n_chunks); rec_slots: per job, per recorded
    stickle, (rec offset in vectors, lane).
    """

    chunks: np.ndarray
    itab: np.ndarray
    rtab: np.ndarray
    coef: np.ndarray
    spans: list[tuple[int, int]]
    rec_slots: list[list[tuple[int, int]]]
    rec_vectors: int
    max_v: int
    max_bones: int
    max_dof: int
    vw: int  # lanes per work-item of this layout
    topology: tuple[int, ...] | None  # the body ints, when every job shares them
    ns: int | None  # NS, when every job shares it


def vertex_group_bits(body: Body) -> np.ndarray:
    """(n_vertices,) int32: bit g set where the vertex belongs to group g of
    stickles.limbs.GROUPS (the kernel's descriptor counters)."""
    member = group_matrix(body)  # (n_groups, n_vertices)
    bits = 1 << np.arange(len(member))
    return (member * bits[:, None]).sum(axis=0).astype(np.int32)


def _body_arrays(job_body, world, precision):
    """The body's ints (n_bones, n_v, per bone BONE_FIELDS, per vertex its
    group bits, per DOF its axis), and its reals under `world`'s actuator: per
    bone BONE_REALS, per DOF DOF_REALS."""
    t = body_tables(job_body, precision)
    act = actuator(job_body, world, precision)
    nb = len(t.parent)
    ints = np.stack([getattr(t, f.lower()) for f in BONE_FIELDS], axis=1)
    head = [nb, t.n_vertices]
    groups = vertex_group_bits(job_body)
    itab = np.concatenate([head, ints.ravel(), groups, t.axis]).astype(np.int32)
    columns = {"weight": t.weight[:, None], "offset": t.offset, "ldir": t.ldir}
    reals = np.concatenate([columns[name] for name, _ in BONE_REALS], axis=1)
    per_dof = {"neutral": t.neutral, "up": t.up, "down": t.down}
    per_dof.update(lo=act.lo, hi=act.hi, lim=act.lim)
    dofs = np.stack([per_dof[name] for name in DOF_REALS], axis=1)
    return itab, np.concatenate([reals.ravel(), dofs.ravel()])


def pack(jobs: list[Job], precision: str, vw: int, genes: bool = True) -> Packed:
    """Lay out `jobs` for one launch with `vw` lanes per work-item; with
    `genes` False the coefficients are left zero, for a caller that writes
    every job's genes itself (`coef_lanes`, `write_genes`)."""
    dt = dtype_of(precision)
    itab, rtab, coef, spans, rec_slots = [], [], [], [], []
    chunks: list[list[int]] = []
    n_int = n_real = n_coef = n_rec = 0
    bodies: dict[int, int] = {}
    body_reals: dict[tuple, int] = {}
    topologies = set()
    worlds: dict[tuple, tuple[int, int]] = {}
    for job in jobs:
        key = id(job.body)
        rkey = (key, job.world)
        if key not in bodies or rkey not in body_reals:
            bi, br = _body_arrays(job.body, job.world, precision)
            if key not in bodies:
                bodies[key] = n_int
                topologies.add(tuple(int(x) for x in bi))
                itab.append(bi)
                n_int += bi.size
            body_reals[rkey] = n_real
            rtab.append(br.astype(dt))
            n_real += br.size
        ns = job.ns
        wkey = (job.world, ns)
        if wkey not in worlds:
            S, C = sine_table(job.world, ns, precision)
            w = job.world
            acc, acc2 = w.accel_steps
            reals = {"cushion": w.cushion, "gravity": w.gravity, "dt": w.dt}
            reals.update(acc=acc, acc2=acc2)
            head = np.array([reals[n] for n in WORLD_REALS]).astype(dt)
            table = np.stack([S, C], axis=2).ravel()
            worlds[wkey] = (n_real, ns)
            rtab.append(np.concatenate([head, table]))
            n_real += head.size + table.size
        n_chunks = -(-job.batch // vw)
        # (chunk, dof, k, 2, lane): lanes innermost, one vector per gene term
        g = np.zeros((n_chunks, job.body.n_dof, ns, 2, vw), dtype=dt)
        if genes:
            write_genes(g[None], job.genomes[None])
        per_chunk = job.body.n_dof * ns * 2  # coef vectors of a chunk
        spans.append((len(chunks), n_chunks))
        recorded = sorted({i // vw for i in job.record})
        frames = job.world.frames
        slot_of = {}
        fields = {
            "IBODY": bodies[key],
            "RBODY": body_reals[rkey],
            "WORLD": worlds[wkey][0],
            "NS": ns,
            "NS_STRIDE": worlds[wkey][1],
            "ROTATION": int(job.world.rotation),
            "FRAMES": frames,
        }
        for c in range(n_chunks):
            rec = -1
            if c in recorded:
                rec = n_rec
                slot_of[c] = rec
                n_rec += (frames + 1) * 4 * job.body.n_vertices
            fields["COEF"], fields["REC"] = n_coef + c * per_chunk, rec
            chunks.append([fields[f] for f in CHUNK_FIELDS])
        rec_slots.append([(slot_of[i // vw], i % vw) for i in job.record])
        coef.append(g.ravel())
        n_coef += n_chunks * per_chunk
    return Packed(
        chunks=np.array(chunks, dtype=np.int32),
        itab=np.concatenate(itab).astype(np.int32),
        rtab=np.concatenate(rtab).astype(dt),
        coef=np.concatenate(coef).astype(dt),
        spans=spans,
        rec_slots=rec_slots,
        rec_vectors=max(n_rec, 1),
        max_v=max(j.body.n_vertices for j in jobs),
        max_bones=max(len(j.body.bones) for j in jobs),
        max_dof=max(j.body.n_dof for j in jobs),
        vw=vw,
        topology=topologies.pop() if len(topologies) == 1 else None,
        ns=jobs[0].ns if len({j.ns for j in jobs}) == 1 else None,
    )


def write_genes(block: np.ndarray, population: np.ndarray) -> None:
    """The genes of population (runs, n, n_dof, ns, 2) into block (runs,
    n_chunks, n_dof, ns, 2, vw) of `coef_lanes`, rounded to the block's
    precision: the values `gene_coefficients` gives, in `pack`'s lanes, a
    block of runs at a time (`stickles.rows`; float32 by `gene_terms32`)."""
    runs, n, n_dof, ns, _ = population.shape
    vw = block.shape[-1]
    full, rest = divmod(n, vw)
    terms_of = gene_terms32 if block.dtype == np.float32 else gene_terms

    def rows(lo: int, hi: int) -> None:
        out = block[lo:hi]
        for part, terms in enumerate(terms_of(population[lo:hi])):
            if full:
                lanes = terms[:, : full * vw].reshape(hi - lo, full, vw, n_dof, ns)
                out[:, :full, :, :, part, :] = lanes.transpose(0, 1, 3, 4, 2)
            if rest:
                tail = terms[:, full * vw :].transpose(0, 2, 3, 1)
                out[:, full, :, :, part, :rest] = tail

    over_rows(rows, runs, population[0].nbytes)


def coef_lanes(
    packed: Packed, first: int, count: int, n_dof: int, ns: int
) -> np.ndarray:
    """The genes of jobs first .. first + count - 1 (one batch size, n_dof and
    NS), which `pack` lays back to back, as one writable view into packed.coef
    (count, n_chunks, n_dof, ns, 2, vw): [j, c, d, k, 0, l] is A and
    [j, c, d, k, 1, l] is B of stickle c * vw + l of job first + j; lanes past
    a job's batch are padding."""
    spans = packed.spans[first : first + count]
    n_chunks = spans[0][1]
    size = n_chunks * n_dof * ns * 2  # vectors per job
    starts = [int(packed.chunks[c0, CH_COEF]) for c0, _ in spans]
    if any(n != n_chunks for _, n in spans) or starts != list(
        range(starts[0], starts[0] + count * size, size)
    ):
        raise ValueError(f"jobs {first}..{first + count - 1} are not one block")
    vw = packed.vw
    block = packed.coef[starts[0] * vw : (starts[0] + count * size) * vw]
    return block.reshape(count, n_chunks, n_dof, ns, 2, vw)


def state_to_lanes(
    state: State,
    n_chunks: int,
    vw: int,
    max_v: int,
    max_dof: int,
    dtype: type[np.floating[Any]],
) -> np.ndarray:
    """A batch-first State as the kernel's (n_chunks, state_len, vw) array."""
    batch, nv = state.w.shape[:2]
    nd = state.theta.shape[1]
    out = np.zeros((n_chunks * vw, state_len(max_v, max_dof)), dtype=dtype)
    out[:batch, 0:3] = state.p
    out[:batch, 3:12] = state.R.reshape(batch, 9)
    out[:batch, 12 : 12 + 3 * nv] = state.w.reshape(batch, 3 * nv)
    c0 = 12 + 3 * max_v
    out[:batch, c0 : c0 + nv] = state.contact
    out[:batch, c0 + max_v] = state.com0
    out[:batch, c0 + max_v + 1 : c0 + max_v + 1 + nd] = state.theta
    o0 = c0 + max_v + 1 + max_dof
    out[:batch, o0 : o0 + nd] = state.omega
    return out.reshape(n_chunks, vw, -1).transpose(0, 2, 1).copy()


def lanes_to_state(
    lanes: np.ndarray, frame: int, batch: int, nv: int, nd: int, max_v: int
) -> State:
    """The inverse of `state_to_lanes` for the first `batch` lanes."""
    flat = lanes.transpose(0, 2, 1).reshape(-1, lanes.shape[1])[:batch]
    c0 = 12 + 3 * max_v
    o0 = c0 + max_v + 1 + (lanes.shape[1] - (c0 + max_v + 1)) // 2
    return State(
        frame=frame,
        p=flat[:, 0:3].copy(),
        R=flat[:, 3:12].reshape(batch, 3, 3).copy(),
        w=flat[:, 12 : 12 + 3 * nv].reshape(batch, nv, 3).copy(),
        contact=flat[:, c0 : c0 + nv] > 0,
        com0=flat[:, c0 + max_v].copy(),
        theta=flat[:, c0 + max_v + 1 : c0 + max_v + 1 + nd].copy(),
        omega=flat[:, o0 : o0 + nd].copy(),
    )
