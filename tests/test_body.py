"""Body files (docs/physics.md §1): errors, the shipped bodies, geometry from file."""

import copy
import tomllib

import numpy as np
import pytest
from helpers import forward_kinematics, neutral_angles, random_genomes, write_body

from stickles.body import load_body
from stickles.engines.base import Job
from stickles.errors import StickleError
from stickles.resources import configs_dir
from stickles.world import load_world

SHIPPED = sorted(p.stem for p in (configs_dir() / "bodies").glob("*.toml"))


def mini():
    """A valid three-bone body: a torso, a thigh hanging from an offset on the
    pelvis, and a shin."""
    return {
        "name": "mini",
        "bone": [
            {"name": "torso", "length": 0.6, "mass": 30.0, "direction": [0, 0, 1]},
            {
                "name": "thigh",
                "parent": "torso",
                "length": 0.4,
                "mass": 8.0,
                "attach": "start",
                "offset": [0, 0.1, 0],
                "direction": [0, 0, -1],
                "dof": [
                    {
                        "name": "hip",
                        "axis": "y",
                        "lo": -90,
                        "neutral": 0,
                        "hi": 20,
                        "group": "left_leg",
                    }
                ],
            },
            {
                "name": "shin",
                "parent": "thigh",
                "length": 0.5,
                "mass": 5.0,
                "direction": [0, 0, -1],
                "dof": [
                    {
                        "name": "knee",
                        "axis": "y",
                        "lo": 0,
                        "neutral": 0,
                        "hi": 150,
                        "group": "left_leg",
                    }
                ],
            },
        ],
    }


def test_the_mini_body_loads_with_the_spec_vertices(tmp_path):
    """Vertex 0 is the pelvis; a bone with an offset adds its attachment
    point, every bone adds its end point, in file order."""
    b = load_body(write_body(tmp_path / "mini.toml", mini()))
    assert b.name == "mini" and b.n_dof == 2
    assert b.vertex_names == (
        "torso.start",
        "torso.end",
        "thigh.start",
        "thigh.end",
        "shin.end",
    )
    assert [(x.base, x.start, x.end) for x in b.bones] == [
        (-1, 0, 1),
        (0, 2, 3),
        (3, 3, 4),
    ]
    assert b.segments() == [(0, 1), (0, 2), (2, 3), (3, 4)]


def bone(t, name):
    return next(x for x in t["bone"] if x["name"] == name)


def dof(t, bone_name):
    return bone(t, bone_name)["dof"][0]


# (id, change to mini(), bone the message must name, key it must name)
BAD = [
    ("cycle", lambda t: bone(t, "thigh").update(parent="shin"), "thigh", "parent"),
    ("own-parent", lambda t: bone(t, "shin").update(parent="shin"), "shin", "parent"),
    (
        "unknown-parent",
        lambda t: bone(t, "shin").update(parent="calf"),
        "shin",
        "parent",
    ),
    (
        "lo>neutral",
        lambda t: dof(t, "shin").update(lo=10, hi=20),
        "shin",
        "dof 'knee': lo",
    ),
    (
        "neutral>hi",
        lambda t: dof(t, "shin").update(neutral=160),
        "shin",
        "dof 'knee': hi",
    ),
    ("hi>180", lambda t: dof(t, "shin").update(hi=200), "shin", "dof 'knee': hi"),
    ("length=0", lambda t: bone(t, "shin").update(length=0), "shin", "length"),
    ("length<0", lambda t: bone(t, "shin").update(length=-0.1), "shin", "length"),
    (
        "length-nan",
        lambda t: bone(t, "shin").update(length=float("nan")),
        "shin",
        "length",
    ),
    ("length-text", lambda t: bone(t, "shin").update(length="long"), "shin", "length"),
    ("mass=0", lambda t: bone(t, "thigh").update(mass=0), "thigh", "mass"),
    ("root-mass<0", lambda t: bone(t, "torso").update(mass=-1), "torso", "mass"),
    ("axis", lambda t: dof(t, "shin").update(axis="w"), "shin", "dof 'knee': axis"),
    (
        "axis-list",
        lambda t: dof(t, "shin").update(axis=[1, 2]),
        "shin",
        "dof 'knee': axis",
    ),
    (
        "group",
        lambda t: dof(t, "shin").update(group="tail"),
        "shin",
        "dof 'knee': group",
    ),
    ("missing-mass", lambda t: bone(t, "shin").pop("mass"), "shin", "mass"),
    (
        "missing-root-length",
        lambda t: bone(t, "torso").pop("length"),
        "torso",
        "length",
    ),
    (
        "missing-direction",
        lambda t: bone(t, "thigh").pop("direction"),
        "thigh",
        "direction",
    ),
    ("missing-dof-key", lambda t: dof(t, "shin").pop("hi"), "shin", "hi"),
    ("missing-dof", lambda t: bone(t, "shin").pop("dof"), "shin", "dof"),
    ("unknown-key", lambda t: bone(t, "shin").update(lenght=1), "shin", "lenght"),
    ("unknown-dof-key", lambda t: dof(t, "shin").update(limit=1), "shin", "limit"),
    (
        "root-offset",
        lambda t: bone(t, "torso").update(offset=[0, 0, 1]),
        "torso",
        "offset",
    ),
    ("root-attach", lambda t: bone(t, "torso").update(attach="end"), "torso", "attach"),
    (
        "root-dof",
        lambda t: bone(t, "torso").update(dof=[dof(t, "shin")]),
        "torso",
        "dof",
    ),
    ("duplicate-bone", lambda t: bone(t, "shin").update(name="thigh"), "thigh", "name"),
    (
        "duplicate-dof",
        lambda t: dof(t, "thigh").update(name="knee"),
        "thigh",
        "dof 'knee'",
    ),
    (
        "zero-direction",
        lambda t: bone(t, "shin").update(direction=[0, 0, 0]),
        "shin",
        "direction",
    ),
    ("short-offset", lambda t: bone(t, "shin").update(offset=[0, 1]), "shin", "offset"),
    ("attach", lambda t: bone(t, "shin").update(attach="middle"), "shin", "attach"),
]


@pytest.mark.parametrize(
    "change, bone_name, key", [c[1:] for c in BAD], ids=[c[0] for c in BAD]
)
def test_a_bad_body_file_gives_one_clear_error(tmp_path, change, bone_name, key):
    """Every broken body file is refused with a StickleError (never another
    exception): one line naming the file, the bone and the key."""
    table = mini()
    change(table)
    path = write_body(tmp_path / "broken.toml", table)
    with pytest.raises(StickleError) as info:
        load_body(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: bone {bone_name!r}: key ")
    assert f"key {key!r}" in message


def test_two_roots_or_none_are_refused(tmp_path):
    """Exactly one bone has no parent."""
    table = mini()
    bone(table, "thigh").pop("parent")
    path = write_body(tmp_path / "two-roots.toml", table)
    with pytest.raises(StickleError, match="exactly one root") as info:
        load_body(path)
    assert str(path) in str(info.value) and "thigh" in str(info.value)


def test_a_file_that_is_not_toml_or_missing_is_refused(tmp_path):
    """Syntax errors and missing files name the file; an unknown shipped name
    lists the shipped bodies."""
    path = tmp_path / "garbled.toml"
    path.write_text("[[bone]\nname = 'torso'\n")
    with pytest.raises(StickleError, match="not valid TOML") as info:
        load_body(path)
    assert str(path) in str(info.value)
    with pytest.raises(StickleError, match="no such file"):
        load_body(tmp_path / "absent.toml")
    with pytest.raises(StickleError, match="unknown body 'giant'") as info:
        load_body("giant")
    assert all(name in str(info.value) for name in SHIPPED)


# --------------------------------------------------------------------------
# The shipped bodies


def test_the_paper_bodies_are_shipped():
    assert SHIPPED == ["asym-leg", "long-legs", "long-limbs", "short-limbs", "stickle"]


def test_long_legs_is_asym_leg_made_symmetric_with_its_long_leg():
    """The paper compares asym-leg with "the symmetric version [with] limbs as
    long as the longer limb": both legs of long-legs are asym-leg's left leg,
    every other bone is the stickle's."""
    stickle, asym, long_legs = (
        load_body(n) for n in ("stickle", "asym-leg", "long-legs")
    )
    length = {
        b.name: {x.name: x.length for x in b.bones} for b in (stickle, asym, long_legs)
    }
    for part in ("upper_leg", "lower_leg"):
        assert (
            length["long-legs"][f"right_{part}"]
            == length["asym-leg"][f"left_{part}"]
            == length["long-legs"][f"left_{part}"]
        )
        assert length["asym-leg"][f"left_{part}"] > length["stickle"][f"left_{part}"]
    for name, value in length["long-legs"].items():
        if "leg" not in name:
            assert value == length["stickle"][name]
    assert [x.mass for x in long_legs.bones] == [x.mass for x in stickle.bones]


@pytest.mark.parametrize("name", SHIPPED)
def test_a_shipped_body_has_18_dofs_and_15_vertices(name):
    """Ten bones, 18 DOFs (neck 2, shoulders 3, elbows 1, hips 3, knees 1), 15
    vertices, every limb group present."""
    b = load_body(name)
    assert b.name == name
    assert b.n_dof == 18 and b.n_vertices == 15 and len(b.bones) == 10
    groups = [d.group for d in b.dofs]
    assert {g: groups.count(g) for g in set(groups)} == {
        "head": 2,
        "left_arm": 4,
        "right_arm": 4,
        "left_leg": 4,
        "right_leg": 4,
    }
    per_bone = [sum(d.bone == i for d in b.dofs) for i in range(10)]
    assert per_bone == [0, 2, 3, 1, 3, 1, 3, 1, 3, 1]
    assert load_body(configs_dir() / "bodies" / f"{name}.toml") == b


def test_the_stickle_stands_1_8_m_tall():
    """The neutral stickle is upright: head top 1.8 m above its feet, which
    are its lowest points, and its arms hang down."""
    b = load_body("stickle")
    r = forward_kinematics(b, np.eye(3), neutral_angles(b))
    names = [x.name for x in b.bones]
    end = {n: r[b.bones[names.index(n)].end] for n in names}
    feet = min(end["left_lower_leg"][2], end["right_lower_leg"][2])
    assert r[:, 2].min() == feet
    assert end["head"][2] - feet == pytest.approx(1.8, abs=1e-12)
    for side in ("left", "right"):
        hand = (
            end[f"{side}_lower_arm"]
            - r[b.bones[names.index(f"{side}_upper_arm")].start]
        )
        assert hand[2] < 0 and abs(hand[0]) < 1e-12


# The scale of each variant's limb groups relative to stickle.toml, as the
# first comment line of each file states it.
VARIANTS = {
    "long-limbs": ({"left_arm", "right_arm", "left_leg", "right_leg"}, 1.5),
    "short-limbs": ({"left_arm", "right_arm", "left_leg", "right_leg"}, 0.6),
    "asym-leg": ({"left_leg"}, 1.5),
}


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_a_variant_scales_its_limbs_as_its_comment_says(name):
    """Bones of the scaled limb groups are `factor` times as long as in the
    stickle; everything else (other lengths, masses, offsets, directions, DOF
    limits) is identical."""
    groups, factor = VARIANTS[name]
    text = (configs_dir() / "bodies" / f"{name}.toml").read_text()
    assert f"{factor:g}x" in text.splitlines()[0]
    base, var = load_body("stickle"), load_body(name)
    assert var.dofs == base.dofs and var.vertex_names == base.vertex_names
    for i, (a, b) in enumerate(zip(base.bones, var.bones, strict=True)):
        bone_groups = {d.group for d in base.dofs if d.bone == i}
        want = factor if bone_groups & groups else 1.0
        assert b.length == pytest.approx(want * a.length, rel=1e-12), b.name
        assert (b.name, b.parent, b.mass, b.attach, b.offset, b.direction) == (
            a.name,
            a.parent,
            a.mass,
            a.attach,
            a.offset,
            a.direction,
        )


# --------------------------------------------------------------------------
# Geometry comes from the file


def edited_stickle(tmp_path, bone_name, **change):
    """stickle.toml copied to tmp_path with one bone's keys changed."""
    table = tomllib.loads((configs_dir() / "bodies" / "stickle.toml").read_text())
    table = copy.deepcopy(table)
    bone(table, bone_name).update(change)
    return load_body(write_body(tmp_path / "edited.toml", table))


def test_a_copied_body_file_simulates_like_the_shipped_one(engine, tmp_path):
    """Written back unchanged, the stickle gives the same bits: what the
    engine simulates is what the file says."""
    base = load_body("stickle")
    copied = edited_stickle(tmp_path, "torso")
    g = random_genomes(np.random.default_rng(5), 2, 18, 2, 0.5)
    w = load_world("rotating").with_frames(40)
    a = engine.evaluate(Job(g, base, w, (0, 1)))
    b = engine.evaluate(Job(g, copied, w, (0, 1)))
    assert a.fitness.tobytes() == b.fitness.tobytes()
    assert a.vertices.tobytes() == b.vertices.tobytes()


def test_changing_a_length_in_the_file_changes_the_simulation(engine, tmp_path):
    """A longer left shin in a copied body file is longer in every recorded
    frame and changes the fitness; nothing in the code knows the number."""
    base = load_body("stickle")
    longer = edited_stickle(tmp_path, "left_lower_leg", length=0.65)
    g = random_genomes(np.random.default_rng(6), 3, 18, 3, 0.5)
    w = load_world("rotating").with_frames(60)
    a = engine.evaluate(Job(g, base, w, (0, 1, 2)))
    b = engine.evaluate(Job(g, longer, w, (0, 1, 2)))
    shin = longer.bones[[x.name for x in longer.bones].index("left_lower_leg")]
    v = b.vertices.astype(np.float64)
    got = np.linalg.norm(v[..., shin.end, :] - v[..., shin.start, :], axis=-1)
    assert np.abs(got - 0.65).max() <= 1e-4
    assert (a.fitness != b.fitness).all()
