"""The kernel's flops per stickle-frame by construction, and the achieved
fraction of the nominal peak."""

import numpy as np

from ..body import Body
from ..engines.base import Job
from ..engines.inputs import body_tables
from ..numerics import SINCOS_TERMS
from .common import SAMPLE
from .engines import paper_genomes
from .machine import nominal_peak


def hull_statistics(engine, job: Job) -> dict:
    """Per chunk of `engine.vw` lanes and frame, from a run frame by frame:
    contact slots filled, compaction steps (1 + 2 + ... + slots), the hull
    loops' trip count (the most contacts of a lane), slot pairs visited and
    whether any lane falls (the kernel's topple() compaction), and per lane
    the same for comparison.

    Contacts are those at the end of each frame (exact where nothing falls);
    a lane falls in frame n when its R changes. job.batch must be a multiple of
    engine.vw (no padding lanes).
    """
    vw = engine.vw
    state = engine.initial_state(job)
    slots, steps, tops, pairs, falls = [], [], [], [], []
    lane_pairs, lane_falls = [], []
    for _ in range(job.world.frames):
        nxt = engine.advance(job, state, 1)
        fell = (nxt.R != state.R).any(axis=(1, 2)).reshape(-1, vw)
        c = nxt.contact.reshape(-1, vw, nxt.contact.shape[1])  # (chunk, lane, v)
        cnt = c.sum(axis=2)
        top = cnt.max(axis=1)
        filled = c.any(axis=1).sum(axis=1)
        slots.append(filled)
        steps.append(filled * (filled + 1) / 2)
        tops.append(top)
        pairs.append(top * (top + 1) / 2)
        falls.append(fell.any(axis=1))
        lane_pairs.append(cnt * (cnt + 1) / 2)
        lane_falls.append(fell)
        state = nxt
    return {
        "vw": vw,
        "sample": job.batch,
        "slots": float(np.mean(slots)),
        "steps": float(np.mean(steps)),
        "top": float(np.mean(tops)),
        "pairs": float(np.mean(pairs)),
        "falls": float(np.mean(falls)),
        "lane_pairs": float(np.mean(lane_pairs)),
        "lane_falls": float(np.mean(lane_falls)),
    }


def flop_model(
    body: Body,
    ns: int,
    precision: str,
    rotation: bool,
    pairs: float = 0.0,
    slots: float = 0.0,
    falls: float = 0.0,
    steps: float = 0.0,
    top: float = 0.0,
) -> dict[str, float]:
    """Floating-point operations (+ - * / sqrt) per stickle-frame of the kernel
    by section of kernels/stickleworld.cl, as vector instructions per chunk and
    frame (each lane of a vector op counts once).

    pairs, slots, steps, top: per chunk-frame, hull slot pairs visited, slots
    filled, compaction steps and the hull loops' trip count; falls: fraction
    of chunk-frames where some lane falls (hull_statistics). The toppling's
    loop counters (REAL vectors counted up) count; compares, selects, min/max
    and negations do not.
    """
    t = body_tables(body, precision)
    nd, nb, nv = body.n_dof, len(t.parent), t.n_vertices
    m = SINCOS_TERMS[precision]
    sincos = 12 + 4 * m  # quadrant 3, reduction 4, z 1, sin 2(m-1)+3, cos 2m+3
    out: dict[str, float] = {
        # F: 2 mul 2 add per sine; the target 4; the speed limit 3 (d, th +- lim)
        "controller": nd * (4 * ns + 7),
        "joint sincos": nd * sincos,
        "joint rotations": nd * 18,  # 3 rows x (4 mul, 2 add)
        "bone points": 18 * (nb + int(t.has_offset.sum())),  # 3 x (3 mul 3 add)
        "friction": 7 * nv + 4,
        "contacts": nv,
        "remember": 3 * nv,
    }
    if rotation:
        out |= {
            "centre of mass": 9 * nb + 2 * nv,
            "contact compaction": slots + steps,  # the count, the slot counter
            # per pair: 8 mul, 8 add/sub (the pair counter too), 1 div
            "hull scan": 17 * pairs + top,
            "balance test": 6 + 6 * top,  # per slot: 2 mul, 4 add/sub
            "fall": falls * (97 + 4 * m + 15 * nv),
            "contacts again": nv,
        }
    out["total"] = sum(out.values())
    return out


def machine_limit(benchers, results, body, world, ns, seed, peak=None) -> dict:
    """Flops per stickle-frame of each OpenCL engine, GFLOP/s at each batch
    (kernel time) and the fraction of the nominal peak of its precision
    (peak: overrides of nominal_peak's factors)."""
    peak = nominal_peak(**(peak or {}))
    out = {"peak": peak, "engines": {}}
    for e in benchers:
        if e.kind != "opencl":
            continue
        sample = -(-SAMPLE // e.engine.vw) * e.engine.vw
        job = Job(paper_genomes(sample, body, ns, seed), body, world)
        stats = hull_statistics(e.engine, job) if world.rotation else {}
        model = flop_model(body, ns, e.precision, world.rotation, **hull_summary(stats))
        top = peak["gflops_fp32" if e.precision == "float32" else "gflops_fp64"]
        rows = []
        for r in results:
            if r["engine"] == e.name:
                gf = model["total"] * r["kernel_msfps"]["median"] / 1e3
                rows.append({"batch": r["batch"], "gflops": gf, "of_peak": gf / top})
        out["engines"][e.name] = {"hull": stats, "flops": model, "by_batch": rows}
    return out


def hull_summary(stats: dict) -> dict:
    keys = ("pairs", "slots", "falls", "steps", "top")
    return {k: stats.get(k, 0.0) for k in keys}
