"""Invariants of docs/physics.md, checked on every engine (see conftest.ENGINES).

Random genomes on every shipped body in both worlds, through the public engine
interface only: `evaluate`, `initial_state`, `advance`. Tolerances are per
working precision (helpers.TOL), measured margins in their comments.
"""

import math
from functools import cache

import numpy as np
import pytest
from helpers import (
    centre_of_mass,
    forward_kinematics,
    random_genomes,
    rigid_pairs,
    rotation,
    tol,
    torso_rotation,
    write_body,
    zero_job,
)
from hypothesis import given, settings
from hypothesis import strategies as st

from stickles.body import load_body
from stickles.engines.base import Job
from stickles.engines.inputs import joint_angles, joint_targets
from stickles.engines.reference import sincos
from stickles.numerics import constants, dtype_of
from stickles.world import load_world

BODIES = ("stickle", "long-limbs", "short-limbs", "asym-leg")
WORLDS = ("rotating", "torso-locked", "rotating-unlimited", "torso-locked-unlimited")
WORLDS += ("torso-locked-torque", "rotating-human")  # the second order, per group

# Each example simulates 60..120 frames of a batch of 1..3 stickles.
INVARIANTS = settings(max_examples=8, deadline=None)


@cache
def body(name):
    return load_body(name)


@cache
def world(name):
    return load_world(name)


@st.composite
def jobs(draw, worlds=WORLDS):
    """A short job: a shipped body, a world, 60..120 frames, NS in 1..4 and a
    batch of 1..3 random genomes (all recorded) with amplitudes up to 0.15 (the
    paper's initial diversity) or up to 3 (joints often pinned at a limit)."""
    b = body(draw(st.sampled_from(BODIES)))
    w = world(draw(st.sampled_from(worlds))).with_frames(draw(st.integers(60, 120)))
    ns = draw(st.integers(1, 4))
    batch = draw(st.integers(1, 3))
    amplitude = draw(st.sampled_from([0.15, 0.5, 1.0, 3.0]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    genomes = random_genomes(rng, batch, b.n_dof, ns, amplitude)
    return Job(genomes, b, w, tuple(range(batch)))


def evaluate(engine, job):
    """Evaluate and check what comes back: shapes, and fitness as float64
    holding working-precision values (engines/base.py)."""
    ev = engine.evaluate(job)
    n, f, nv = len(job.record), job.world.frames + 1, job.body.n_vertices
    assert ev.fitness.shape == (job.batch,) and ev.fitness.dtype == np.float64
    rounded = ev.fitness.astype(dtype_of(engine.precision)).astype(np.float64)
    assert np.array_equal(rounded, ev.fitness)
    assert ev.vertices.shape == (n, f, nv, 3)
    assert ev.contacts.shape == (n, f, nv) and ev.contacts.dtype == bool
    return ev


# --------------------------------------------------------------------------
# Invariants on random genomes


@INVARIANTS
@given(job=jobs())
def test_lowest_vertex_is_on_the_ground(engine, job):
    """Every frame the lowest vertex is at z = 0: no stickle flies or sinks.

    Tolerance TOL["ground"]: 1e-9 m (float64, the issue's figure), 1e-6 m
    (float32). Measured: exactly 0 in both (snap is p.z = -min r.z).
    """
    z = evaluate(engine, job).vertices[..., 2].astype(np.float64)
    lowest = z.min(axis=-1)
    assert np.abs(lowest).max() <= tol("ground", engine.precision)


@INVARIANTS
@given(job=jobs())
def test_contacts_are_the_vertices_within_the_cushion(engine, job):
    """C_v = z_v < T every frame, and every frame has at least one contact."""
    ev = evaluate(engine, job)
    T = dtype_of(engine.precision)(job.world.cushion)
    assert np.array_equal(ev.contacts, ev.vertices[..., 2] < T)
    assert ev.contacts.any(axis=-1).all()


@INVARIANTS
@given(job=jobs())
def test_rigid_lengths_never_change(engine, job):
    """Bones (start, end) and offset connectors (base, start) keep their length.

    Relative tolerance TOL["length"]: 1e-12 (float64), 2e-5 (float32). R is
    never re-orthonormalised, so float32 rounding accumulates with the frames:
    measured worst 4e-15 (float64) and 2.5e-6 (float32) over 120 frames.
    """
    pairs, lengths = rigid_pairs(job.body)
    v = evaluate(engine, job).vertices.astype(np.float64)
    got = np.linalg.norm(v[..., pairs[:, 1], :] - v[..., pairs[:, 0], :], axis=-1)
    assert np.abs(got / lengths - 1.0).max() <= tol("length", engine.precision)


@pytest.mark.parametrize("precision", ["float64", "float32"])
@settings(max_examples=25, deadline=None)
@given(job=jobs())
def test_joint_angles_stay_within_limits(precision, job):
    """The controller's angles (tables.joint_angles, physics.md §2) never
    leave [lo, hi], even with amplitudes far beyond 1.

    Tolerance TOL["angle"]: 1e-12 rad (float64), 1e-6 rad (float32); measured
    0 and 8.7e-8 (float32 rounds ±π outward by half an ulp).
    """
    theta = joint_angles(job.genomes, job.body, job.world, precision)
    assert theta.shape == (job.batch, job.world.frames + 1, job.body.n_dof)
    assert theta.dtype == dtype_of(precision)
    theta = theta.astype(np.float64)
    lo = np.radians([d.lo for d in job.body.dofs])
    hi = np.radians([d.hi for d in job.body.dofs])
    eps = tol("angle", precision)
    assert (theta >= lo - eps).all() and (theta <= hi + eps).all()


@pytest.mark.parametrize("precision", ["float64", "float32"])
@settings(max_examples=25, deadline=None)
@given(job=jobs())
def test_joint_targets_follow_the_controller(precision, job):
    """joint_targets equals the paper's formula evaluated directly in float64:
    F = Σ_k a sin(2π(k t / P + φ)), clamped, then mapped onto [lo, hi].

    Tolerance TOL["controller"]: 1e-11 rad (float64), 2e-5 rad (float32);
    measured 1.1e-13 (the direct formula's np.sin of arguments up to ~60 rad)
    and 1.6e-6 (float32 tables and sums).
    """
    g, w = job.genomes, job.world
    t = np.arange(w.frames + 1)[:, None] / w.fps  # (frames + 1, 1)
    k = np.arange(1, job.ns + 1)
    arg = 2 * np.pi * (k * t[..., None] / w.period + g[:, None, :, :, 1])
    F = np.clip((g[:, None, :, :, 0] * np.sin(arg)).sum(-1), -1, 1)
    d = job.body.dofs
    lo, neutral, hi = (
        np.radians([getattr(x, a) for x in d]) for a in ("lo", "neutral", "hi")
    )
    want = (
        neutral + np.maximum(F, 0) * (hi - neutral) - np.maximum(-F, 0) * (neutral - lo)
    )
    got = joint_targets(g, job.body, w, precision).astype(np.float64)
    assert np.abs(got - want).max() <= tol("controller", precision)


@INVARIANTS
@given(job=jobs())
def test_vertices_follow_forward_kinematics(engine, job):
    """Recorded vertices equal an independent float64 forward kinematics of the
    controller's joint angles (so the engine poses every joint within its
    limits): in the torso-locked world with R = I, in the rotating world with
    the torso orientation fitted to the torso's own vertices.

    Tolerance TOL["fk"]: 1e-12 m (float64), 2e-5 m (float32); measured
    worst 5e-15 and 1.5e-6 m.
    """
    v = evaluate(engine, job).vertices.astype(np.float64)
    theta = joint_angles(job.genomes, job.body, job.world, engine.precision)
    if job.world.rotation:
        R = torso_rotation(job.body, v)
    else:
        R = np.eye(3)
    r = forward_kinematics(job.body, R, theta.astype(np.float64))
    assert np.abs((v - v[..., :1, :]) - r).max() <= tol("fk", engine.precision)


def single_contact_slips(ev):
    """Horizontal moves (k, 2) of the only contact of frame n - 1 into frame n,
    over every recorded stickle and frame where there was exactly one."""
    C, v = ev.contacts[:, :-1], ev.vertices.astype(np.float64)
    s, n = np.nonzero(C.sum(axis=-1) == 1)
    vi = C[s, n].argmax(axis=-1)
    return v[s, n + 1, vi, :2] - v[s, n, vi, :2]


@INVARIANTS
@given(job=jobs(worlds=("torso-locked",)))
def test_a_single_contact_does_not_slip(engine, job):
    """Infinite friction: when frame n - 1 has exactly one contact and nothing
    topples (the torso-locked world), that point's x, y do not move in frame n.

    Absolute tolerance TOL["slip"]: 1e-12 m (float64), 1e-5 m (float32);
    measured 2e-15 and 5e-7 m (a few ulp of the positions).
    """
    slips = single_contact_slips(evaluate(engine, job))
    if len(slips):
        assert np.abs(slips).max() <= tol("slip", engine.precision)


def test_single_contact_frames_are_common(engine):
    """The slip invariant above is not vacuous: wide gaits stand on one point
    in many frames; those points do not slip."""
    b, w = body("stickle"), world("torso-locked").with_frames(60)
    g = random_genomes(np.random.default_rng(7), 4, b.n_dof, 3, 1.0)
    slips = single_contact_slips(evaluate(engine, Job(g, b, w, (0, 1, 2, 3))))
    assert len(slips) >= 20
    assert np.abs(slips).max() <= tol("slip", engine.precision)


@INVARIANTS
@given(job=jobs(worlds=("torso-locked",)))
def test_several_contacts_share_the_slip(engine, job):
    """Friction shifts the body by the mean slip: the contacts of frame n - 1
    move, on average, by zero in x and y in frame n (torso-locked world)."""
    ev = evaluate(engine, job)
    C, v = ev.contacts[:, :-1], ev.vertices.astype(np.float64)
    move = (v[:, 1:, :, :2] - v[:, :-1, :, :2]) * C[..., None]
    mean = move.sum(axis=2) / C.sum(axis=2)[..., None]
    assert np.abs(mean).max() <= tol("slip", engine.precision)


@settings(max_examples=4, deadline=None)
@given(job=jobs())
def test_fitness_is_the_distance_the_centre_of_mass_travelled(engine, job):
    """Fitness = x of the centre of mass (mass-weighted bone midpoints) after
    the last frame minus its x at t = 0, from the recorded vertices.

    Tolerance TOL["fitness"]: 1e-12 m (float64), 1e-5 m (float32); measured 0
    and 7e-7 m.
    """
    ev = evaluate(engine, job)
    x = centre_of_mass(job.body, ev.vertices.astype(np.float64))[..., 0]
    want = x[:, -1] - x[:, 0]
    assert np.abs(ev.fitness - want).max() <= tol("fitness", engine.precision)


# --------------------------------------------------------------------------
# The zero genome


@pytest.mark.parametrize("name", BODIES)
def test_zero_genome_stands_still_in_the_torso_locked_world(engine, name):
    """A zero genome holds the neutral pose; without rotation nothing moves:
    fitness exactly 0 and every frame bit-identical to the first."""
    ev = engine.evaluate(zero_job(body(name), world("torso-locked").with_frames(90)))
    assert ev.fitness[0] == 0.0
    v = ev.vertices[0]
    assert (v == v[0]).all()
    assert (ev.contacts[0] == ev.contacts[0, 0]).all()


@pytest.mark.parametrize("name", ["stickle", "long-limbs", "short-limbs"])
def test_zero_genome_stands_balanced_in_the_rotating_world(engine, name):
    """A symmetric stickle standing neutral has its two feet on the ground and
    its centre of mass over the segment between them: balanced, it never
    moves, fitness exactly 0."""
    b = body(name)
    ev = engine.evaluate(zero_job(b, world("rotating").with_frames(90)))
    feet = {x.end for x in b.bones if x.name.endswith("lower_leg")}
    assert set(np.nonzero(ev.contacts[0, 0])[0]) == feet
    assert ev.fitness[0] == 0.0
    v = ev.vertices[0]
    assert (v == v[0]).all()


def test_zero_genome_asym_leg_falls_towards_its_short_leg(engine):
    """The asymmetric stickle stands on its long left leg alone, its centre of
    mass to the right (-y) of that foot: it falls to the right, about the
    foot, which stays where it is."""
    b = body("asym-leg")
    ev = engine.evaluate(zero_job(b, world("rotating").with_frames(30)))
    foot = b.bones[[x.name for x in b.bones].index("left_lower_leg")].end
    assert np.nonzero(ev.contacts[0, 0])[0].tolist() == [foot]
    v = ev.vertices[0].astype(np.float64)
    g = centre_of_mass(b, v)
    assert (np.diff(g[:, 1]) < 0).all() and (np.diff(g[:, 2]) < 0).all()
    assert np.abs(v[:, foot, :2] - v[0, foot, :2]).max() <= tol(
        "topple", engine.precision
    )


# --------------------------------------------------------------------------
# Conventions of §1


def test_positive_angles_follow_the_right_hand_rule(engine, tmp_path):
    """Rot(y, +θ) swings a downward bone backward (-x), Rot(x, +θ) to the left
    (+y), Rot(z, +θ) turns a forward bone to the left (+y) (physics.md §1);
    the DOFs of one joint apply in the listed order (z then y here).

    The body: a vertical torso and three children held at fixed angles by
    lo = neutral = hi.
    """
    th = 30.0

    def child(name, direction, dofs, offset):
        return {
            "name": name,
            "parent": "torso",
            "length": 1.0,
            "mass": 1.0,
            "attach": "start",
            "offset": offset,
            "direction": direction,
            "dof": [
                {
                    "name": f"{name}_{a}",
                    "axis": a,
                    "lo": th,
                    "neutral": th,
                    "hi": th,
                    "group": "left_arm",
                }
                for a in dofs
            ],
        }

    table = {
        "name": "conventions",
        "bone": [
            {"name": "torso", "length": 1.0, "mass": 1.0, "direction": [0, 0, 1]},
            child("pitch", [0, 0, -1], "y", [0.0, 0.0, 0.5]),
            child("roll", [0, 0, -1], "x", [0.0, 0.0, 0.5]),
            child("yaw_pitch", [1, 0, 0], "zy", [0.0, 0.0, 0.5]),
        ],
    }
    b = load_body(write_body(tmp_path / "conventions.toml", table))
    state = engine.initial_state(zero_job(b, world("torso-locked").with_frames(1)))
    w = state.w[0].astype(np.float64)
    c, s = math.cos(math.radians(th)), math.sin(math.radians(th))
    ends = {x.name: w[x.end] - w[x.start] for x in b.bones}
    eps = tol("fk", engine.precision)
    assert np.abs(ends["pitch"] - [-s, 0, -c]).max() <= eps
    assert np.abs(ends["roll"] - [0, s, -c]).max() <= eps
    # Rot(z, θ) then Rot(y, θ) of the parent's frame, applied to +x.
    assert np.abs(ends["yaw_pitch"] - [c * c, s * c, -s]).max() <= eps


def test_forward_kinematics_of_a_custom_body(engine, tmp_path):
    """Multi-DOF joints, offsets on rotated (non-root) parents, `attach =
    "start"` and a tilted torso: the engine's pose equals the independent
    forward kinematics, F_b = F_parent · Rot(axis_1, θ_1) · ..., offsets in the
    parent's frame. The torso-locked world keeps the hand-set orientation."""

    def unit(*v):
        return (np.array(v) / np.linalg.norm(v)).tolist()

    def pinned(name, *angles):
        return [
            {
                "name": f"{name}_{a}",
                "axis": a,
                "lo": t,
                "neutral": t,
                "hi": t,
                "group": "right_arm",
            }
            for a, t in angles
        ]

    table = {
        "name": "chain",
        "bone": [
            {
                "name": "torso",
                "length": 0.7,
                "mass": 20.0,
                "direction": unit(0.2, -0.3, 1),
            },
            {
                "name": "arm",
                "parent": "torso",
                "length": 0.4,
                "mass": 2.0,
                "offset": [0.05, 0.2, -0.1],
                "direction": unit(0.1, 0.2, -1),
                "dof": pinned("arm", ("z", 20.0), ("y", -35.0), ("x", 50.0)),
            },
            {
                "name": "forearm",
                "parent": "arm",
                "length": 0.3,
                "mass": 1.5,
                "offset": [0.03, -0.02, 0.05],
                "direction": unit(0, 0.3, -1),
                "dof": pinned("forearm", ("y", -60.0)),
            },
            {
                "name": "hand",
                "parent": "forearm",
                "length": 0.1,
                "mass": 0.5,
                "attach": "start",
                "offset": [0.0, 0.05, -0.1],
                "direction": [1, 0, 0],
                "dof": pinned("hand", ("x", 15.0), ("z", -25.0)),
            },
            {
                "name": "leg",
                "parent": "torso",
                "length": 0.9,
                "mass": 8.0,
                "attach": "start",
                "direction": [0, 0, -1],
                "dof": pinned("leg", ("x", 10.0)),
            },
        ],
    }
    b = load_body(write_body(tmp_path / "chain.toml", table))
    assert b.n_vertices == 9
    job = zero_job(b, world("torso-locked").with_frames(1))
    theta = np.radians([d.neutral for d in b.dofs])
    eps = tol("fk", engine.precision)
    s0 = engine.initial_state(job)
    r = forward_kinematics(b, np.eye(3), theta)
    assert np.abs((s0.w[0] - s0.p[0]).astype(np.float64) - r).max() <= eps
    R0 = rotation([0.3, -0.5, 0.8], 0.7)
    s0.R[0] = R0
    s0.contact[0] = False
    s1 = engine.advance(job, s0, 1)
    assert np.array_equal(s1.R, s0.R)
    R0 = s0.R[0].astype(np.float64)
    r = forward_kinematics(b, R0, theta)
    assert np.abs((s1.w[0] - s1.p[0]).astype(np.float64) - r).max() <= eps


# --------------------------------------------------------------------------
# Determinism and the engine interface


def paper_like_job(frames=60, batch=5, world_name="rotating"):
    b = body("stickle")
    g = random_genomes(np.random.default_rng(3), batch, b.n_dof, 3, 0.5)
    return Job(g, b, world(world_name).with_frames(frames), tuple(range(batch)))


def same_bits(a, b):
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.mark.parametrize("world_name", WORLDS)
def test_same_job_gives_identical_bits(engine, world_name):
    """Evaluating the same job twice gives bit-identical fitness, vertices and
    contacts."""
    job = paper_like_job(world_name=world_name)
    a, b = engine.evaluate(job), engine.evaluate(job)
    assert same_bits(a.fitness, b.fitness)
    assert same_bits(a.vertices, b.vertices)
    assert same_bits(a.contacts, b.contacts)


def test_a_stickle_does_not_depend_on_its_batch(engine):
    """Stickles never interact: each one's fitness and trajectory are the same
    bits alone, in a batch, and in a reversed batch."""
    job = paper_like_job()
    full = engine.evaluate(job)
    rev = engine.evaluate(
        Job(job.genomes[::-1].copy(), job.body, job.world, job.record)
    )
    assert same_bits(full.fitness, rev.fitness[::-1].copy())
    assert same_bits(full.vertices, rev.vertices[::-1].copy())
    for i in (0, 3):
        one = engine.evaluate(Job(job.genomes[i : i + 1], job.body, job.world, (0,)))
        assert same_bits(full.fitness[i : i + 1], one.fitness)
        assert same_bits(full.vertices[i : i + 1], one.vertices)
        assert same_bits(full.contacts[i : i + 1], one.contacts)


def test_record_selects_stickles(engine):
    """`record` keeps exactly the chosen stickles' trajectories, in its order;
    an empty record still gives every fitness."""
    job = paper_like_job(frames=20)
    full = engine.evaluate(job)
    some = engine.evaluate(Job(job.genomes, job.body, job.world, (3, 1)))
    none = engine.evaluate(Job(job.genomes, job.body, job.world, ()))
    assert same_bits(some.vertices, full.vertices[[3, 1]])
    assert same_bits(some.contacts, full.contacts[[3, 1]])
    assert same_bits(none.fitness, full.fitness)


@pytest.mark.parametrize("world_name", WORLDS)
def test_advance_in_steps_matches_evaluate(engine, world_name):
    """initial_state is frame 0 of the recording; advancing 1 + 12 + 27 frames
    gives the same bits as evaluate's frame 40 (and as one advance of 40)."""
    job = paper_like_job(frames=40, batch=3, world_name=world_name)
    ev = engine.evaluate(job)
    s0 = engine.initial_state(job)
    assert s0.frame == 0
    assert same_bits(s0.w, ev.vertices[:, 0])
    assert same_bits(s0.contact, ev.contacts[:, 0])
    s = s0
    for n in (1, 12, 27):
        s = engine.advance(job, s, n)
        assert same_bits(s.w, ev.vertices[:, s.frame])
        assert same_bits(s.contact, ev.contacts[:, s.frame])
    assert s.frame == 40
    once = engine.advance(job, engine.initial_state(job), 40)
    for key in ("p", "R", "w", "contact", "com0"):
        assert same_bits(getattr(once, key), getattr(s, key))


# --------------------------------------------------------------------------
# The recipe's sincos (reference engine; the kernel's own is checked by the
# agreement tests)

SINCOS_TOL = {"float64": 1e-15, "float32": 1e-6}


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_sincos_is_accurate_on_minus_pi_to_pi(precision):
    """sincos against np.sin/np.cos (float64) at the same inputs on [-π, π],
    computed in the working precision. The inputs include ±π rounded to the
    precision (a joint at a ±180 degree limit): in float32 that is 8.7e-8
    beyond π, still reduced correctly.

    Tolerance: 1e-15 (float64) and 1e-6 (float32, in float32 arithmetic).
    Measured max error: 2.2e-16 (float64) and 9.1e-8 (float32; np.sin in
    float32 itself is off by up to 6.1e-8).
    """
    dt = dtype_of(precision)
    x = np.linspace(-np.pi, np.pi, 400_001).astype(dt)
    x = np.concatenate(
        [
            x,
            dt(
                [
                    0.0,
                    np.pi,
                    -np.pi,
                    np.pi / 4,
                    -np.pi / 4,
                    3 * np.pi / 4,
                    -3 * np.pi / 4,
                ]
            ),
        ]
    )
    s, c = sincos(x, constants(precision), dt)
    assert s.dtype == dt and c.dtype == dt
    x64 = x.astype(np.float64)
    assert np.abs(s.astype(np.float64) - np.sin(x64)).max() < SINCOS_TOL[precision]
    assert np.abs(c.astype(np.float64) - np.cos(x64)).max() < SINCOS_TOL[precision]


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_sincos_is_exactly_odd_and_even(precision):
    """sin(-x) = -sin(x) and cos(-x) = cos(x) bit for bit: the range reduction
    and both polynomials are odd/even operation by operation."""
    dt = dtype_of(precision)
    x = np.concatenate([np.linspace(0, np.pi, 100_001).astype(dt), dt([np.pi])])
    k = constants(precision)
    s, c = sincos(x, k, dt)
    sn, cn = sincos(-x, k, dt)
    assert np.array_equal(sn, -s)
    assert np.array_equal(cn, c)
