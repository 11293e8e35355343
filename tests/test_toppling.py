"""Hand-made toppling cases, one per branch of docs/physics.md §4.

Each case is a small body file written here, whose joints are pinned by
lo = neutral = hi so that a zero genome holds a known pose. One frame is
advanced through the public engine interface and compared with a float64
recomputation from the spec (helpers.fall): the pivot, the rotation axis, the
angle φ = min(sqrt(g0 / L) · (δ / L) · dt, H / L), the new orientation and
every vertex. Tolerance TOL["topple"]: 1e-12 (float64), 2e-6 (float32);
measured worst 2.2e-16 and 1.7e-7.
"""

import math

import numpy as np
import pytest
from helpers import (
    axis_angle,
    centre_of_mass,
    fall,
    fixed_dof,
    forward_kinematics,
    neutral_angles,
    rotation,
    tilted_state,
    tol,
    write_body,
    zero_job,
)

from stickles.body import load_body
from stickles.world import load_world


def unit(*v):
    v = np.array(v, dtype=np.float64)
    return (v / np.linalg.norm(v)).tolist()


def root(direction, length=1.0, mass=4.0):
    return {"name": "torso", "length": length, "mass": mass, "direction": direction}


def limb(name, parent, direction, length, attach="end", mass=1.0):
    return {
        "name": name,
        "parent": parent,
        "length": length,
        "mass": mass,
        "attach": attach,
        "direction": direction,
        "dof": [fixed_dof(name)],
    }


def make(tmp_path, name, bones):
    return load_body(
        write_body(tmp_path / f"{name}.toml", {"name": name, "bone": bones})
    )


def world(frames=1):
    return load_world("rotating").with_frames(frames)


def check_fall(engine, body, job, state, R0, pivot_xy, contacts, stay):
    """Advance one frame from `state` and compare it with helpers.fall.

    The expected pre-fall pose is the neutral pose under R0, snapped, placed at
    the state's pelvis x, y; `contacts` are its vertices within the cushion.
    `stay` are vertices on the rotation axis: they must not move. The contacts
    after the fall are those of the expected new pose. Returns (expected fall,
    new state).
    """
    eps = tol("topple", engine.precision)
    r = forward_kinematics(body, R0, neutral_angles(body))
    w = r + [state.p[0, 0], state.p[0, 1], -r[:, 2].min()]
    assert np.nonzero(w[:, 2] < job.world.cushion)[0].tolist() == contacts
    want = fall(job.world, body, w, R0, pivot_xy)
    after = engine.advance(job, state, 1)
    assert after.frame == state.frame + 1
    assert np.array_equal(after.contact[0], want["w"][:, 2] < job.world.cushion)
    got_R = after.R[0].astype(np.float64)
    got_w = after.w[0].astype(np.float64)
    assert np.abs(got_R - want["R"]).max() <= eps
    assert np.abs(got_w - want["w"]).max() <= eps
    axis, phi = axis_angle(got_R @ np.linalg.inv(R0))
    assert np.abs(axis - want["axis"]).max() <= eps
    assert abs(phi - want["phi"]) <= eps
    for v in stay:
        assert np.abs(got_w[v] - w[v]).max() <= eps
    g0, g1 = centre_of_mass(body, w), centre_of_mass(body, got_w)
    away = np.linalg.norm(g1[:2] - pivot_xy) - np.linalg.norm(g0[:2] - pivot_xy)
    assert away > 0  # away from the pivot ...
    drop = g0[2] - centre_of_mass(body, want["w"])[2]
    assert g1[2] < g0[2] if drop > eps else g1[2] <= g0[2] + eps  # ... and down
    return want, after


@pytest.mark.parametrize(
    "alpha, beta",
    [(0.2, 0.0), (0.5, 2.0), (0.9, -1.2), (1.54, math.pi / 2)],
    ids=["upright", "leaning", "low", "capped"],
)
def test_one_contact_falls_about_it(engine, tmp_path, alpha, beta):
    """One contact: the body falls about that point.

    A pole (torso of mass 3 up, a leg of mass 1 down, 1 m each) is tilted by α
    towards azimuth β (torso orientation set by hand, pelvis at (0.3, -0.2), no
    contacts yet, so the frame's friction does nothing). Its foot is the only
    vertex within the cushion. The pole must turn about the horizontal axis
    through the foot perpendicular to the foot->COM direction (z × h), by
    φ = min(sqrt(g0 / L) · (δ / L) · dt, H / L); the foot stays put and the
    centre of mass moves away from it and down. At α = 1.54 the pole is nearly
    flat and the cap H / L is the smaller term.
    """
    body = make(
        tmp_path,
        "pole",
        [root([0, 0, 1], mass=3.0), limb("leg", "torso", [0, 0, -1], 1.0, "start")],
    )
    job = zero_job(body, world())
    R0 = rotation([-math.sin(beta), math.cos(beta), 0.0], alpha)
    R0 = R0.astype(engine.precision).astype(np.float64)
    state = tilted_state(job, engine.precision, R0, pxy=(0.3, -0.2))
    foot = body.bones[1].end
    r = forward_kinematics(body, R0, neutral_angles(body))
    pivot = np.array([0.3, -0.2]) + r[foot, :2]
    want, _ = check_fall(engine, body, job, state, R0, pivot, [foot], stay=[foot])
    # The fall is towards the tilt: h points along the azimuth β.
    h = np.array([want["axis"][1], -want["axis"][0]])
    assert np.abs(h - [math.cos(beta), math.sin(beta)]).max() <= 1e-6
    assert (want["rate"] > want["cap"]) == (alpha > 1.5)


def test_one_contact_keeps_falling_about_the_same_point(engine, tmp_path):
    """While the foot is the only contact the pole keeps falling about it,
    frame after frame: the foot stays fixed (friction), the centre of mass
    moves away from it and down in one vertical plane (the plane of the
    initial tilt) and the fall speeds up. From a tilt of 0.1 rad this lasts
    about 60 frames at 60 fps, until the pelvis enters the cushion."""
    body = make(
        tmp_path,
        "pole",
        [root([0, 0, 1], mass=3.0), limb("leg", "torso", [0, 0, -1], 1.0, "start")],
    )
    job = zero_job(body, world(90))
    R0 = rotation([0.6, 0.8, 0.0], 0.1).astype(engine.precision).astype(np.float64)
    s = engine.advance(job, tilted_state(job, engine.precision, R0), 1)
    foot = body.bones[1].end
    at = s.w[0, foot].astype(np.float64)
    g, tilt = [], []
    while s.contact[0].tolist() == [v == foot for v in range(3)] and s.frame < 90:
        s = engine.advance(job, s, 1)
        w = s.w[0].astype(np.float64)
        assert np.abs(w[foot] - at).max() <= tol("slip", engine.precision)
        g.append(centre_of_mass(body, w))
        tilt.append(axis_angle(s.R[0].astype(np.float64))[1])
    assert len(g) >= 50
    g, step = np.array(g[:-1]), np.diff(tilt[:-1])
    assert (np.diff(g[:, 2]) < 0).all()  # down
    d = g[:, :2] - at[:2]
    assert (np.diff(np.hypot(d[:, 0], d[:, 1])) > 0).all()  # away from the foot
    azimuth = np.arctan2(d[:, 1], d[:, 0])  # the azimuth of the initial tilt
    assert np.abs(azimuth - math.atan2(R0[1, 2], R0[0, 2])).max() <= 1e-4
    assert (step > 0).all() and (np.diff(step) > 0).all()  # speeds up


def foot_body(tmp_path, torso_direction):
    """A torso (mass 4) from the pelvis along `torso_direction`, a shin
    straight down 0.5 m from the pelvis and a sole 0.4 m along +y from the
    shin's end: the two ends of the sole (vertices 2 and 3) are the contacts,
    on the segment x = 0, y in [0, 0.4] under the pelvis."""
    return make(
        tmp_path,
        "foot",
        [
            root(torso_direction),
            limb("shin", "torso", [0, 0, -1], 0.5, "start"),
            limb("sole", "shin", [0, 1, 0], 0.4),
        ],
    )


def test_two_contacts_topple_over_the_nearer_end(engine, tmp_path):
    """Two contacts, the centre of mass beyond one end of their segment
    (the nearest hull point is that end point): the body topples over that
    end as if it were the only contact, about an axis perpendicular to
    end->COM, which is not the segment's direction; the other contact lifts
    off the ground.

    Torso along (0.3, -0.6, 1): the centre of mass projects to y < 0, beyond
    the end at y = 0 (vertex 2).
    """
    body = foot_body(tmp_path, unit(0.3, -0.6, 1.0))
    job = zero_job(body, world())
    state = engine.initial_state(job)
    assert np.nonzero(state.contact[0])[0].tolist() == [2, 3]
    w = state.w[0].astype(np.float64)
    g = centre_of_mass(body, w)
    assert g[1] < w[2, 1]  # beyond the end
    want, after = check_fall(
        engine, body, job, state, np.eye(3), w[2, :2], [2, 3], stay=[2]
    )
    segment = (w[3] - w[2]) / np.linalg.norm(w[3] - w[2])
    assert abs(np.dot(want["axis"], segment)) < 0.99
    assert after.w[0, 3, 2] > 0  # the far end of the sole rises


def test_two_contacts_fall_about_the_segment(engine, tmp_path):
    """Two contacts, the centre of mass beside the segment between them (the
    nearest hull point lies inside the segment): the body falls about the
    segment's own axis, so both contacts stay where they are, on the ground
    and in contact, and the axis is parallel to the segment.

    Torso along (0.5, 0.3, 1): the centre of mass projects to x > 0 and a y
    within the sole's [0, 0.4].
    """
    body = foot_body(tmp_path, unit(0.5, 0.3, 1.0))
    job = zero_job(body, world())
    state = engine.initial_state(job)
    assert np.nonzero(state.contact[0])[0].tolist() == [2, 3]
    w = state.w[0].astype(np.float64)
    g = centre_of_mass(body, w)
    e = w[3, :2] - w[2, :2]
    s = np.dot(g[:2] - w[2, :2], e) / np.dot(e, e)
    assert 0 < s < 1  # inside the segment
    pivot = w[2, :2] + s * e
    want, after = check_fall(
        engine, body, job, state, np.eye(3), pivot, [2, 3], stay=[2, 3]
    )
    assert abs(abs(want["axis"][:2] @ e) / np.linalg.norm(e) - 1) <= 1e-12
    got_axis, _ = axis_angle(after.R[0].astype(np.float64))
    assert abs(abs(got_axis[:2] @ e) / np.linalg.norm(e) - 1) <= tol(
        "topple", engine.precision
    )
    assert after.contact[0, 2] and after.contact[0, 3]
    assert after.w[0, 2, 2] == 0 or after.w[0, 3, 2] == 0


def tripod(tmp_path, torso_direction):
    """A torso (mass 4) along `torso_direction` and three legs of 0.6 m from
    the pelvis, splayed 30 degrees from vertical at azimuths 0, 120 and 240
    degrees: three contacts on a circle of radius 0.3 (vertices 2, 3, 4)."""
    legs = []
    for i, az in enumerate((0.0, 120.0, 240.0)):
        a = math.radians(az)
        d = [0.5 * math.cos(a), 0.5 * math.sin(a), -math.sqrt(0.75)]
        legs.append(limb(f"leg{i}", "torso", d, 0.6, "start"))
    return make(tmp_path, "tripod", [root(torso_direction)] + legs)


def test_three_contacts_with_the_centre_of_mass_inside_are_balanced(engine, tmp_path):
    """Three contacts and the centre of mass over their triangle, off its
    centre (so δ > 1e-6 and the balance comes from a contact beyond q):
    balanced, nothing rotates or moves, frame after frame."""
    body = tripod(tmp_path, unit(0.1, -0.05, 1.0))
    job = zero_job(body, world(10))
    state = engine.initial_state(job)
    assert np.nonzero(state.contact[0])[0].tolist() == [2, 3, 4]
    w = state.w[0].astype(np.float64)
    g = centre_of_mass(body, w)
    feet = w[[2, 3, 4], :2]
    # Inside, and not within 1e-6 of any edge: distance to the nearest edge.
    edges = []
    for i in range(3):
        a, b = feet[i], feet[(i + 1) % 3]
        n = np.array([b[1] - a[1], a[0] - b[0]]) / np.linalg.norm(b - a)
        edges.append(np.dot(a - g[:2], n))
    assert min(edges) > 0.01 or max(edges) < -0.01
    after = engine.advance(job, state, 10)
    assert np.array_equal(after.R, state.R)
    assert np.array_equal(after.w, state.w)
    assert np.array_equal(after.contact, state.contact)


def test_three_contacts_with_the_centre_of_mass_outside_fall_over_an_edge(
    engine, tmp_path
):
    """Three contacts and the centre of mass outside their triangle, beside the
    edge between legs 0 and 1: the body falls about that edge (the nearest hull
    point is inside it); legs 0 and 1 stay, leg 2 lifts."""
    a = math.radians(50.0)
    body = tripod(tmp_path, unit(1.5 * math.cos(a), 1.5 * math.sin(a), 1.0))
    job = zero_job(body, world())
    state = engine.initial_state(job)
    assert np.nonzero(state.contact[0])[0].tolist() == [2, 3, 4]
    w = state.w[0].astype(np.float64)
    g = centre_of_mass(body, w)
    e = w[3, :2] - w[2, :2]
    s = np.dot(g[:2] - w[2, :2], e) / np.dot(e, e)
    assert 0 < s < 1
    pivot = w[2, :2] + s * e
    n = np.array([e[1], -e[0]])  # outward normal of the edge (0, 1)
    assert np.dot(g[:2] - pivot, n) > 0  # outside the triangle
    _, after = check_fall(
        engine, body, job, state, np.eye(3), pivot, [2, 3, 4], stay=[2, 3]
    )
    assert after.w[0, 4, 2] > 0


@pytest.mark.parametrize(
    "alpha, balanced", [(4e-7, True), (8e-5, False)], ids=["within-1e-6", "beyond"]
)
def test_a_centre_of_mass_within_1e_6_of_the_hull_is_balanced(
    engine, tmp_path, alpha, balanced
):
    """δ <= 1e-6 m counts as balanced: the pole tilted by 4e-7 rad has its
    centre of mass δ = 1.25 · sin α = 5e-7 m beside its foot and stands still
    (its orientation keeps its bits); tilted by 8e-5 rad (δ = 1e-4 m) it
    falls as the one-contact case says."""
    body = make(
        tmp_path,
        "pole",
        [root([0, 0, 1], mass=3.0), limb("leg", "torso", [0, 0, -1], 1.0, "start")],
    )
    job = zero_job(body, world())
    R0 = rotation([0.0, 1.0, 0.0], alpha).astype(engine.precision).astype(np.float64)
    state = tilted_state(job, engine.precision, R0)
    foot = body.bones[1].end
    if balanced:
        after = engine.advance(job, state, 1)
        assert np.array_equal(after.R, state.R)
        assert np.nonzero(after.contact[0])[0].tolist() == [foot]
    else:
        r = forward_kinematics(body, R0, neutral_angles(body))
        want, _ = check_fall(
            engine, body, job, state, R0, r[foot, :2], [foot], stay=[foot]
        )
        assert want["delta"] == pytest.approx(1e-4, rel=1e-3)


def test_three_collinear_contacts_fall_about_their_line(engine, tmp_path):
    """Three contacts on one line (a sole of two 0.2 m bones) with the centre of
    mass beside it: the hull is the segment, the middle contact lies on the
    edge that q lies on (within the 1e-5 m tolerance, not beyond it), so the
    body is not balanced and falls about the line; all three contacts stay."""
    body = make(
        tmp_path,
        "sole",
        [
            root(unit(0.5, 0.3, 1.0)),
            limb("shin", "torso", [0, 0, -1], 0.5, "start"),
            limb("heel", "shin", [0, 1, 0], 0.2),
            limb("toe", "heel", [0, 1, 0], 0.2),
        ],
    )
    job = zero_job(body, world())
    state = engine.initial_state(job)
    w = state.w[0].astype(np.float64)
    g = centre_of_mass(body, w)
    e = w[4, :2] - w[2, :2]
    pivot = w[2, :2] + (np.dot(g[:2] - w[2, :2], e) / np.dot(e, e)) * e
    _, after = check_fall(
        engine, body, job, state, np.eye(3), pivot, [2, 3, 4], stay=[2, 3, 4]
    )
    assert after.contact[0, [2, 3, 4]].all()
