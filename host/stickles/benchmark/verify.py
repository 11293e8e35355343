"""Agreement of the OpenCL kernel with the numpy reference (`stickles verify`).

Two checks, the habit of gymnax's and brax's agreement tests:

* whole trajectories: the same random genomes through both engines with every
  stickle recorded and its gait descriptors counted; a stickle agrees when
  every vertex position, contact flag, its fitness and its contact shares
  (`Evaluation.shares`) are bit-identical over all frames. For one that
  differs, the first frame and quantity where they part, and the size of the
  difference.
* one step: states taken from the reference trajectory are loaded into both
  engines, stepped one frame, and every quantity (p, R, w, contacts) compared;
  this stays meaningful where bit-identity is lost on some device.
"""

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np

from ..body import Body
from ..engines.base import Job, State
from ..limbs import GROUPS
from ..limits import Work, check_work
from ..world import World

QUANTITIES = ("p", "R", "w", "contact", "theta")


@dataclass
class Divergence:
    """Where one stickle's two trajectories first part."""

    index: int
    frame: int
    quantity: str
    difference: float


@dataclass
class CaseReport:
    """Agreement for one (body, world, NS) case."""

    body: str
    world: str
    ns: int
    n: int
    identical: int
    divergences: list[Divergence] = field(default_factory=list)
    shares_identical: int = 0
    max_fitness_difference: float = 0.0
    step_checks: int = 0
    step_identical: int = 0
    step_max_difference: dict[str, float] = field(default_factory=dict)

    @property
    def fraction(self) -> float:
        return self.identical / self.n if self.n else 1.0


def random_genomes(rng: np.random.Generator, n: int, body: Body, ns: int) -> np.ndarray:
    """(n, n_dof, ns, 2) genomes with amplitudes in [-1, 1]: every joint moves
    over its whole range, so contacts, falls and limits are all exercised."""
    a = rng.uniform(-1.0, 1.0, (n, body.n_dof, ns))
    phi = rng.uniform(0.0, 1.0, (n, body.n_dof, ns))
    return np.stack([a, phi], axis=-1)


def _first_divergence(i: int, ref, ker, body: Body) -> Divergence:
    dv = np.abs(ref.vertices[i] - ker.vertices[i])  # (frames+1, nv, 3)
    dc = ref.contacts[i] != ker.contacts[i]
    bad = (dv > 0).any(axis=(1, 2)) | dc.any(axis=1)
    frame = int(np.argmax(bad))
    if (dv[frame] > 0).any():
        v, c = np.unravel_index(int(np.argmax(dv[frame])), dv[frame].shape)
        return Divergence(
            i, frame, f"{body.vertex_names[v]}.{'xyz'[c]}", float(dv[frame, v, c])
        )
    vertex = int(np.argmax(dc[frame]))
    return Divergence(i, frame, f"contact of {body.vertex_names[vertex]}", 1.0)


def _pick_state(traj_job: Job, ref_engine, frames: list[int]) -> list[State]:
    states, state = [], ref_engine.initial_state(traj_job)
    for f in sorted(frames):
        state = ref_engine.advance(traj_job, state, f - state.frame)
        states.append(state)
    return states


def _compare_states(a: State, b: State) -> dict[str, np.ndarray]:
    """Per quantity, the max absolute difference per stickle (batch,)."""
    out = {}
    for q in QUANTITIES:
        x = getattr(a, q).astype(np.float64)
        y = getattr(b, q).astype(np.float64)
        out[q] = np.abs(x - y).reshape(x.shape[0], -1).max(axis=1)
    return out


def check_case(
    body: Body,
    world: World,
    ns: int,
    n: int,
    rng: np.random.Generator,
    reference,
    kernel,
    step_frames: int = 4,
) -> CaseReport:
    """Whole-trajectory and one-step agreement of `kernel` with `reference`."""
    genomes = random_genomes(rng, n, body, ns)
    job = Job(genomes, body, world, record=tuple(range(n)), descriptors=True)
    ref = reference.evaluate(job)
    ker = kernel.evaluate(job)
    same_v = (ref.vertices == ker.vertices).all(axis=(1, 2, 3))
    same_c = (ref.contacts == ker.contacts).all(axis=(1, 2))
    same_f = ref.fitness == ker.fitness
    d_share = np.abs(ref.shares - ker.shares)  # (n, len(GROUPS))
    same_s = (d_share == 0).all(axis=1)
    ok = same_v & same_c & same_f & same_s
    rep = CaseReport(body.name, world.name, ns, n, int(ok.sum()))
    rep.shares_identical = int(same_s.sum())
    rep.max_fitness_difference = float(np.abs(ref.fitness - ker.fitness).max())
    for i in np.flatnonzero(~ok):
        if not (same_v[i] and same_c[i]):
            rep.divergences.append(_first_divergence(int(i), ref, ker, body))
        elif not same_f[i]:
            rep.divergences.append(
                Divergence(
                    int(i),
                    world.frames,
                    "fitness",
                    float(abs(ref.fitness[i] - ker.fitness[i])),
                )
            )
        else:
            g = int(np.argmax(d_share[i]))
            rep.divergences.append(
                Divergence(
                    int(i), world.frames, f"share of {GROUPS[g]}", float(d_share[i, g])
                )
            )
    frames = sorted(set(rng.integers(0, world.frames, step_frames).tolist()))
    plain = Job(genomes, body, world)
    worst = dict.fromkeys(QUANTITIES, 0.0)
    for state in _pick_state(plain, reference, frames):
        a = reference.advance(plain, state, 1)
        b = kernel.advance(plain, state, 1)
        diffs = _compare_states(a, b)
        same = np.ones(n, dtype=bool)
        for q, d in diffs.items():
            worst[q] = max(worst[q], float(d.max()))
            same &= d == 0
        rep.step_checks += n
        rep.step_identical += int(same.sum())
    rep.step_max_difference = worst
    return rep


def check_cases(cases: list[tuple[Body, World, int]], n: int) -> int:
    """The stickles a case gets when `n` are split over `cases`, each case's
    memory checked before any is simulated."""
    per = max(1, -(-n // len(cases)))
    for body, world, ns in cases:
        check_work(
            Work(per, world.frames, ns, body.n_dof, body.n_vertices, recorded=per),
            f"verify --n {n}: {per} stickles of {body.name} in {world.name}, NS={ns}",
        )
    return per


def verify(
    cases: Iterable[tuple[Body, World, int]],
    n: int,
    seed: int,
    reference,
    kernel,
    progress: Callable[[CaseReport], None] | None = None,
) -> list[CaseReport]:
    """Run `check_case` over the cases, `n` stickles in all (split evenly)."""
    cases = list(cases)
    rng = np.random.default_rng(seed)
    per = check_cases(cases, n)
    reports = []
    for body, world, ns in cases:
        rep = check_case(body, world, ns, per, rng, reference, kernel)
        reports.append(rep)
        if progress is not None:
            progress(rep)
    return reports


def verify_table(reports: list[CaseReport], width: int):
    """The agreement table, fitted to `width` columns with every case whole."""
    from ..grid import Column, Grid, terminal_table

    columns = (
        Column("body", "left", key=True),
        Column("world", "left", key=True),
        Column("NS", key=True),
        Column("stickles", short="n"),
        Column("bit-identical", short="identical", key=True),
        Column("shares", drop=2),
        Column("one-step", short="step", drop=1),
        Column("max |fitness diff|", short="|Δ fitness|"),
    )
    rows = [
        [
            r.body,
            r.world,
            str(r.ns),
            str(r.n),
            f"{r.fraction:.1%}",
            f"{r.shares_identical}/{r.n}",
            f"{r.step_identical}/{r.step_checks}",
            f"{r.max_fitness_difference:.3g}",
        ]
        for r in reports
    ]
    return terminal_table(Grid(columns, rows, "kernel against reference"), width)


SHIPPED_BODIES = ("stickle", "long-limbs", "short-limbs", "asym-leg", "long-legs")
SHIPPED_WORLDS = (
    "rotating",
    "torso-locked",
    "rotating-unlimited",
    "torso-locked-unlimited",
    "rotating-torque",
    "torso-locked-torque",
    "rotating-human",
    "torso-locked-human",
)
DEFAULT_NS = (2, 3, 15)
BAR = 1.0  # the documented bar: every stickle bit-identical on the device


def run_verify(
    n: int = 1000,
    seed: int = 0,
    precision: str = "float64",
    bodies: tuple[str, ...] = (),
    worlds: tuple[str, ...] = (),
    ns: tuple[int, ...] = (),
    frames: int | None = None,
    device: str | None = None,
    bar: float = BAR,
    console=None,
    vw: int | None = None,
) -> int:
    """`stickles verify`: print the agreement table; 0 when it meets `bar`.

    bodies, worlds: names or files (default: every shipped one); ns: NS values
    (default 2, 3, 15); frames: shorten the worlds (default: their own length);
    vw: the kernel's vector width (default: the device's, `launch_config`).
    """
    from rich.console import Console

    from ..body import load_body
    from ..engines.opencl import OpenCLEngine
    from ..engines.reference import ReferenceEngine
    from ..world import load_world

    console = console or Console()
    body_list = [load_body(b) for b in (bodies or SHIPPED_BODIES)]
    world_list = [load_world(w) for w in (worlds or SHIPPED_WORLDS)]
    if frames is not None:
        world_list = [w.with_frames(frames) for w in world_list]
    cases = [
        (b, w, k) for b in body_list for w in world_list for k in (ns or DEFAULT_NS)
    ]
    check_cases(cases, n)
    kernel = OpenCLEngine(precision, device=device, vw=vw)
    console.print(
        f"verify: {n} stickles over {len(cases)} cases, {precision}, "
        f"numpy reference against {kernel.device_name} (VW={kernel.vw})"
    )
    with console.status("simulating...") as status:

        def tick(rep: CaseReport) -> None:
            status.update(f"done {rep.body} / {rep.world} / NS={rep.ns}")

        reports = verify(cases, n, seed, ReferenceEngine(precision), kernel, tick)
    table = verify_table(reports, console.width)
    console.print(table)
    for r in reports:
        for d in r.divergences[:3]:
            console.print(
                f"  {r.body}/{r.world}/NS={r.ns} stickle {d.index}: parts at frame "
                f"{d.frame} in {d.quantity} by {d.difference:.3g}"
            )
        worst = {q: v for q, v in r.step_max_difference.items() if v > 0}
        if worst:
            console.print(f"  {r.body}/{r.world}/NS={r.ns} one-step max diff: {worst}")
    total = sum(r.n for r in reports)
    same = sum(r.identical for r in reports)
    fraction = same / total if total else 1.0
    ok = fraction >= bar
    shares = sum(r.shares_identical for r in reports)
    console.print(f"contact shares: {shares}/{total} stickles bit-identical")
    console.print(
        f"{'[green]PASS' if ok else '[red]FAIL'}[/]: {same}/{total} stickles "
        f"bit-identical ({fraction:.2%}; bar {bar:.0%})"
    )
    return 0 if ok else 1
