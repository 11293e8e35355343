"""The replay page (in headless Chromium), its data encoding, and the GIF."""

import io
import json
import re
import sys

import imageio_ffmpeg
import numpy as np
import pytest
from helpers import decode, page_data
from PIL import Image

from stickles.benchmark.verify import random_genomes
from stickles.body import load_body
from stickles.engines import evaluate
from stickles.errors import StickleError
from stickles.replay import Scene, build_page, camera, render_gif
from stickles.replay.camera import (
    LEAD,
    MARGIN,
    SMOOTH,
    Camera,
    lead_camera,
    lead_track,
)
from stickles.world import load_world

FRAMES = 60
SIZE = (1000, 640)  # browser viewport, CSS pixels
ROTATING_BG = (241, 214, 74)
LOCKED_BG = (199, 52, 42)


def simulate(world_name: str, seed: int, n: int, ns: int, gen: int) -> Scene:
    """n random stickles of the shipped body, all recorded (numpy engine), as
    generation `gen`."""
    body = load_body("stickle")
    world = load_world(world_name).with_frames(FRAMES)
    genomes = random_genomes(np.random.default_rng(seed), n, body, ns) * 0.6
    ev = evaluate(genomes, body, world, engine="numpy", record=tuple(range(n)))
    return Scene(f"generation {gen}", ev.vertices, ev.fitness, generation=gen)


@pytest.fixture(scope="module")
def body():
    return load_body("stickle")


@pytest.fixture(scope="module")
def worlds():
    return {w: load_world(w).with_frames(FRAMES) for w in ("rotating", "torso-locked")}


@pytest.fixture(scope="module")
def scenes():
    """Two generations in the rotating world and one in the torso-locked one."""
    return {
        "rotating": [
            simulate("rotating", 1, 5, 3, 0),
            simulate("rotating", 2, 4, 2, 1),
        ],
        "torso-locked": [simulate("torso-locked", 3, 4, 3, 7).in_lanes()],
    }


@pytest.fixture(scope="module")
def pages(tmp_path_factory, scenes, worlds, body):
    folder = tmp_path_factory.mktemp("pages")
    return {
        name: build_page(scenes[name], worlds[name], body, folder / f"{name}.html")
        for name in scenes
    }


@pytest.mark.parametrize("name", ["rotating", "torso-locked"])
def test_the_page_holds_the_engine_trajectories_within_the_step(
    name, pages, scenes, body
):
    data = page_data(pages[name])
    assert data["world"] == {
        "name": name,
        "rotation": name == "rotating",
        "fps": 60,
    }
    assert data["body"]["segments"] == [list(p) for p in body.segments()]
    assert len(data["scenes"]) == len(scenes[name])
    for got, want in zip(data["scenes"], scenes[name], strict=True):
        assert got["label"] == want.label
        assert got["frames"] == FRAMES and got["n"] == want.n_stickles
        assert got["step_mm"] == [1] * want.n_stickles
        assert got["scores"] == [float(x) for x in want.scores]
        assert got["best"] == int(np.argmax(want.scores))
        assert got["generation"] == want.generation
        error = np.abs(decode(got, body.n_vertices) - want.vertices).max()
        assert error <= 0.0005 + 1e-9  # half of the 1 mm step
        track, half = lead_track(want)
        lead = np.array(got["lead_mm"]).reshape(-1, 2) / 1000
        assert lead.shape == (FRAMES + 1, 2)
        assert np.abs(lead - track).max() <= 0.0005 + 1e-9
        assert got["lead_half"] == [round(h, 3) for h in half]


def test_the_lead_track_follows_the_best_stickles(scenes):
    scene = scenes["rotating"][0]
    track, (hx, hy) = lead_track(scene)
    group = np.argsort(-scene.scores)[:LEAD]
    pelvis = scene.vertices[group, :, 0, :2]  # (3, T, 2)
    # within the group's spread over the SMOOTH frames about each frame, and
    # the framed box holds the group at every frame
    half_window = SMOOTH // 2
    for f in range(FRAMES + 1):
        near = pelvis[:, max(0, f - half_window) : f + half_window + 1]
        assert (near.min(axis=(0, 1)) - 1e-9 <= track[f]).all()
        assert (track[f] <= near.max(axis=(0, 1)) + 1e-9).all()
    assert (np.abs(pelvis[..., 0] - track[:, 0]) <= hx - MARGIN + 1e-9).all()
    assert (np.abs(pelvis[..., 1] - track[:, 1]) <= hy - MARGIN + 1e-9).all()
    cam = lead_camera(track, (hx, hy), FRAMES, (640, 360))
    ahead = scene.vertices[group[0], FRAMES, 0] + np.array([1.0, 0, 0])
    behind = scene.vertices[group[0], FRAMES, 0] - np.array([1.0, 0, 0])
    sx = [cam.to_screen(cam.to_camera(p))[0] for p in (behind, ahead)]
    assert sx[1] > sx[0]  # +x is to the right: the camera is at the side


def test_lanes_spread_the_starts_in_a_row(scenes):
    scene = scenes["rotating"][0]
    lanes = scene.in_lanes(2.0)
    starts = lanes.vertices[:, 0, 0, 1] - scene.vertices[:, 0, 0, 1]
    assert np.allclose(starts, [-4, -2, 0, 2, 4])
    assert np.array_equal(lanes.vertices[..., [0, 2]], scene.vertices[..., [0, 2]])
    assert np.array_equal(lanes.scores, scene.scores)


def test_a_long_journey_gets_a_coarser_step(scenes, worlds, body, tmp_path):
    base = scenes["rotating"][0]
    drift = np.zeros(base.vertices.shape)
    drift[1, :, :, 0] = np.linspace(0.0, 100.0, FRAMES + 1)[:, None]  # stickle 1
    far = Scene("far", base.vertices + drift, base.scores)
    data = page_data(build_page([far], worlds["rotating"], body, tmp_path / "f.html"))
    assert data["scenes"][0]["step_mm"] == [1, 2, 1, 1, 1]
    error = np.abs(decode(data["scenes"][0], body.n_vertices) - far.vertices)
    assert error[1].max() <= 0.001 + 1e-9
    assert np.delete(error, 1, axis=0).max() <= 0.0005 + 1e-9


def test_the_page_is_one_file_with_nothing_to_fetch(pages):
    text = pages["rotating"].read_text(encoding="utf-8")
    outside_data = re.sub(
        r'<script type="application/json".*?</script>', "", text, flags=re.DOTALL
    )
    for needle in ("http:", "https:", "<link", " src=", "@import", "url("):
        assert needle not in outside_data.lower()
    assert "connect-src 'none'" in text  # the page may not fetch, by policy


def test_scenes_that_do_not_fit_the_body_are_refused(scenes, worlds, body, tmp_path):
    good = scenes["rotating"][0]
    bad = [
        Scene("cut", good.vertices[:, :, :5], good.scores),
        Scene("short", good.vertices, good.scores[:2]),
        Scene("best", good.vertices, good.scores, best=99),
    ]
    for scene in bad:
        with pytest.raises(StickleError, match=scene.label):
            build_page([scene], worlds["rotating"], body, tmp_path / "x.html")
    with pytest.raises(StickleError, match="at least one scene"):
        build_page([], worlds["rotating"], body, tmp_path / "x.html")


# ---- the page in a real browser ----


def load(browser, path, fragment=""):
    page = browser.open(path.resolve().as_uri() + fragment, SIZE)
    page.wait_for("window.stickles && window.stickles.ready")
    return page


def canvas_pixels(page) -> np.ndarray:
    """The canvas's part of a screenshot, (h, w, 3) uint8."""
    r = page.evaluate(
        "JSON.stringify(document.getElementById('view').getBoundingClientRect())"
    )
    r = json.loads(r)
    shot = np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB"))
    x, y = int(r["x"]), int(r["y"])
    return shot[y : y + int(r["height"]), x : x + int(r["width"])]


def assert_clean(page, path):
    assert page.errors == []
    assert {u.split("#")[0] for u in page.requests} == {path.resolve().as_uri()}


def test_the_page_draws_the_stickles_with_no_error_or_request(browser, pages):
    path = pages["rotating"]
    page = load(browser, path, "#frame=30")
    pixels = canvas_pixels(page).astype(np.int64)
    assert pixels.std() > 10  # not blank
    corner = pixels[5, -5]
    assert np.abs(corner - ROTATING_BG).max() <= 2  # the yellow world
    ink = (pixels.max(axis=2) < 60).sum()  # the stickles' near-black bones
    best = (
        np.abs(pixels - (23, 71, 209)).max(axis=2) < 40
    ).sum()  # the best one, highlighted
    assert ink > 200 and best > 50
    assert page.evaluate("document.getElementById('list').children.length") == 5
    assert_clean(page, path)


def test_the_torso_locked_world_is_red(browser, pages):
    path = pages["torso-locked"]
    page = load(browser, path, "#frame=0")
    pixels = canvas_pixels(page).astype(np.int64)
    assert np.abs(pixels[5, -5] - LOCKED_BG).max() <= 2
    assert "torso locked" in page.evaluate(
        "document.getElementById('world').textContent"
    )
    blue = (np.abs(pixels - (23, 71, 209)).max(axis=2) < 40).sum()
    white = (pixels.min(axis=2) > 235).sum()
    assert blue > 50 and white < 20  # the best in blue, as in the yellow world
    assert_clean(page, path)


def test_the_viewer_decodes_what_the_engine_recorded(browser, pages, scenes):
    page = load(browser, pages["rotating"])
    for i, scene in enumerate(scenes["rotating"]):
        got = np.array(page.evaluate(f"Array.from(window.stickles.decoded[{i}])"))
        error = np.abs(got.reshape(scene.vertices.shape) - scene.vertices).max()
        assert error <= 0.0005 + 1e-5  # half the step, plus float32 rounding


def test_the_url_fragment_picks_the_frame_and_the_generation(browser, pages):
    path = pages["rotating"]
    shots = {}
    for frag in ("#frame=0&gen=0", "#frame=60&gen=0", "#frame=60&gen=1"):
        page = load(browser, path, frag)
        state = page.evaluate("window.stickles.state()")
        assert (state["frame"], state["gen"], state["playing"]) == (
            int(frag.split("frame=")[1].split("&")[0]),
            int(frag[-1]),
            False,
        )
        assert page.evaluate("document.getElementById('notice').hidden")
        shots[frag] = canvas_pixels(page).astype(np.int64)
        assert_clean(page, path)
    clock = page.evaluate("document.getElementById('clock').textContent")
    assert clock == "t = 1.00 s · frame 60 / 60"
    keys = list(shots)
    for a, b in zip(keys, keys[1:], strict=False):
        assert np.abs(shots[a] - shots[b]).mean() > 0.05, (a, b)


def test_an_unknown_generation_in_the_fragment_is_named_not_clamped(browser, pages):
    path = pages["rotating"]
    page = load(browser, path, "#gen=29&frame=10&follow=77")
    assert page.evaluate("window.stickles.state().gen") == 0
    assert not page.evaluate("document.getElementById('notice').hidden")
    notice = page.evaluate("document.getElementById('notice').textContent")
    assert notice == (
        "no generation 29 in this replay (it holds 0, 1): showing generation 0\n"
        "no stickle 77 in generation 0: not following"
    )
    assert page.evaluate("window.stickles.state().follow") == -1
    assert_clean(page, path)


def test_the_default_camera_rides_along_the_leading_group(browser, pages, scenes):
    path = pages["rotating"]
    scene = scenes["rotating"][0]
    track, _ = lead_track(scene)
    for frame in (0, 30, 60):
        page = load(browser, path, f"#frame={frame}")
        state = page.evaluate("window.stickles.state()")
        assert state["lead"] and state["follow"] == -1
        target = state["camera"]["target"]
        assert np.allclose(target[:2], track[frame], atol=0.001)
        assert state["camera"]["yaw"] == pytest.approx(-np.pi / 2 - 0.15)
    pixels = canvas_pixels(page).astype(np.int64)
    assert pixels.std() > 10
    overlay = page.evaluate("document.getElementById('overlay').textContent")
    best = scene.best_index()
    assert overlay == f"generation 0 · best #{best} {scene.scores[best]:.2f} m"


def test_the_page_frames_with_the_camera_constants_it_receives(
    browser, scenes, worlds, body, tmp_path, monkeypatch
):
    """The viewer holds no camera constant of its own: built with other ones,
    the page looks from their angles and frames the group at their distance."""
    changed = {"YAW": -1.2, "PITCH": 0.9, "FOV": 0.7, "FRAME": 0.4, "HEIGHT": 2.5}
    for name, value in changed.items():
        monkeypatch.setattr(camera, name, value)
    camera.framing.cache_clear()
    scene = scenes["rotating"][0]
    path = build_page([scene], worlds["rotating"], body, tmp_path / "c.html")
    page = load(browser, path)
    state = page.evaluate("window.stickles.state()")["camera"]
    r = json.loads(
        page.evaluate(
            "JSON.stringify(document.getElementById('view').getBoundingClientRect())"
        )
    )
    half = page_data(path)["scenes"][0]["lead_half"]  # as the page holds it
    size = (r["width"], r["height"])
    want = camera.lead_camera(lead_track(scene)[0], half, 0, size)
    camera.framing.cache_clear()
    assert (state["yaw"], state["pitch"], state["fov"]) == (-1.2, 0.9, 0.7)
    assert (want.yaw, want.pitch, want.fov) == (-1.2, 0.9, 0.7)
    assert state["dist"] == pytest.approx(want.dist, rel=1e-6)
    assert_clean(page, path)


def test_the_followed_stickle_is_marked_and_named(browser, pages, scenes):
    path = pages["rotating"]
    scene = scenes["rotating"][0]
    other = int(np.argsort(scene.scores)[0])  # the worst: not the blue one
    plain = canvas_pixels(load(browser, path, "#frame=30")).astype(np.int64)
    page = load(browser, path, f"#frame=30&follow={other}")
    assert page.evaluate("window.stickles.state().follow") == other
    overlay = page.evaluate("document.getElementById('overlay').textContent")
    assert overlay.endswith(f"\nfollowing #{other}")
    marked = canvas_pixels(page).astype(np.int64)
    assert np.abs(marked - plain).mean() > 0.05
    assert_clean(page, path)


def test_the_scrubber_and_the_selector_change_the_picture(browser, pages):
    path = pages["rotating"]
    page = load(browser, path, "#frame=0")
    first = canvas_pixels(page).astype(np.int64)
    page.evaluate(
        "(() => { const s = document.getElementById('scrub'); s.value = '45';"
        " s.dispatchEvent(new Event('input')); })()"
    )
    assert page.evaluate("window.stickles.state().frame") == 45
    scrubbed = canvas_pixels(page).astype(np.int64)
    page.evaluate(
        "(() => { const g = document.getElementById('gen'); g.value = '1';"
        " g.dispatchEvent(new Event('change')); })()"
    )
    state = page.evaluate("window.stickles.state()")
    assert (state["gen"], state["frame"]) == (1, 45)
    other = canvas_pixels(page).astype(np.int64)
    assert np.abs(first - scrubbed).mean() > 0.05
    assert np.abs(scrubbed - other).mean() > 0.05
    assert page.evaluate("document.getElementById('list').children.length") == 4
    assert_clean(page, path)


def mouse(page, kind, x, y, **extra):
    page.call("Input.dispatchMouseEvent", type=kind, x=x, y=y, **extra)


def test_mouse_orbits_pans_zooms_hovers_and_follows(browser, pages, scenes):
    path = pages["rotating"]
    page = load(browser, path, "#frame=40")
    cam = page.evaluate("window.stickles.state().camera")
    mouse(page, "mousePressed", 300, 300, button="left", clickCount=1)
    mouse(page, "mouseMoved", 400, 330, button="left", buttons=1)
    mouse(page, "mouseReleased", 400, 330, button="left", clickCount=1)
    moved = page.evaluate("window.stickles.state().camera")
    assert moved["yaw"] != cam["yaw"] and moved["pitch"] != cam["pitch"]
    assert moved["target"] == cam["target"]
    mouse(page, "mousePressed", 300, 300, button="right", clickCount=1)
    mouse(page, "mouseMoved", 350, 300, button="right", buttons=2)
    mouse(page, "mouseReleased", 350, 300, button="right", clickCount=1)
    panned = page.evaluate("window.stickles.state().camera")
    assert panned["target"] != moved["target"]
    mouse(page, "mouseWheel", 300, 300, deltaX=0, deltaY=300)
    assert page.evaluate("window.stickles.state().camera.dist") > panned["dist"]

    # Clicking a stickle in the list makes the camera follow it.
    best = int(np.argmax(scenes["rotating"][0].scores))
    page.evaluate(f"document.querySelector('#list li[data-index=\"{best}\"]').click()")
    state = page.evaluate("window.stickles.state()")
    pelvis = scenes["rotating"][0].vertices[best, 40, 0]
    assert state["follow"] == best
    assert np.allclose(state["camera"]["target"][:2], pelvis[:2], atol=1e-3)

    # Hovering over a stickle names it and its score; clicking it follows it.
    # Where its torso is on screen: the page's camera, in Python (camera.py).
    rect = json.loads(
        page.evaluate(
            "JSON.stringify(document.getElementById('view').getBoundingClientRect())"
        )
    )
    c = state["camera"]
    camera = Camera(
        tuple(c["target"]),
        c["dist"],
        (rect["width"], rect["height"]),
        c["yaw"],
        c["pitch"],
        c["fov"],
    )
    torso = scenes["rotating"][0].vertices[best, 40, :2].mean(axis=0)
    x, y = camera.to_screen(camera.to_camera(torso))
    hit = (rect["x"] + x, rect["y"] + y)
    mouse(page, "mouseMoved", *hit)
    assert page.evaluate("window.stickles.state().hover") >= 0
    tip = page.evaluate("document.getElementById('tip').textContent")
    assert re.fullmatch(r"#\d+ · -?\d+\.\d\d m · rank \d+", tip)
    hovered = page.evaluate("window.stickles.state().hover")
    mouse(page, "mousePressed", *hit, button="left", clickCount=1)
    mouse(page, "mouseReleased", *hit, button="left", clickCount=1)
    assert page.evaluate("window.stickles.state().follow") == hovered
    assert_clean(page, path)


def test_touch_pinch_zooms(browser, pages):
    path = pages["rotating"]
    page = load(browser, path, "#frame=10")
    page.call("Emulation.setTouchEmulationEnabled", enabled=True, maxTouchPoints=2)
    dist = page.evaluate("window.stickles.state().camera.dist")

    def touch(kind, points):
        page.call(
            "Input.dispatchTouchEvent",
            type=kind,
            touchPoints=[{"x": x, "y": y, "id": i} for i, (x, y) in enumerate(points)],
        )

    touch("touchStart", [(300, 300), (400, 300)])
    touch("touchMove", [(250, 300), (450, 300)])
    touch("touchEnd", [])
    assert page.evaluate("window.stickles.state().camera.dist") < dist
    assert_clean(page, path)


# ---- the animation ----


def test_the_gif_has_one_image_per_shown_frame(scenes, worlds, body, tmp_path):
    out = render_gif(
        scenes["rotating"][0],
        worlds["rotating"],
        body,
        tmp_path / "a.gif",
        size=(320, 180),
        every=3,
    )
    with Image.open(out) as im:
        assert im.size == (320, 180)
        assert im.n_frames == FRAMES // 3 + 1
        assert im.info["duration"] == 50  # 60 fps / 3: real time
        im.seek(0)
        first = np.asarray(im.convert("RGB")).astype(np.int64)
        im.seek(im.n_frames - 1)
        last = np.asarray(im.convert("RGB")).astype(np.int64)
    assert np.abs(first[2, -2] - ROTATING_BG).max() <= 8
    assert np.abs(first - last).mean() > 0.05


def test_a_following_gif_in_the_red_world(scenes, worlds, body, tmp_path):
    scene = scenes["torso-locked"][0]
    out = render_gif(
        scene,
        worlds["torso-locked"],
        body,
        tmp_path / "b.gif",
        size=(240, 160),
        every=4,
        fps=10,
        follow=scene.best_index(),
    )
    with Image.open(out) as im:
        assert (im.size, im.n_frames, im.info["duration"]) == ((240, 160), 16, 100)
        assert np.abs(np.asarray(im.convert("RGB"))[2, -2] - LOCKED_BG).max() <= 8


def test_an_mp4_has_the_frames_size_and_pixels_of_the_gif(
    scenes, worlds, body, tmp_path
):
    scene, world = scenes["rotating"][0], worlds["rotating"]
    out = render_gif(scene, world, body, tmp_path / "a.mp4", size=(320, 180), every=2)
    frames = imageio_ffmpeg.read_frames(str(out))
    meta = next(frames)
    assert (tuple(meta["size"]), meta["fps"]) == ((320, 180), 30)
    video = [np.frombuffer(f, np.uint8).reshape(180, 320, 3) for f in frames]
    assert len(video) == FRAMES // 2 + 1
    gif = render_gif(scene, world, body, tmp_path / "a.gif", size=(320, 180), every=2)
    with Image.open(gif) as im:  # the same drawing, lossily compressed
        for i in (0, len(video) - 1):
            im.seek(i)
            drawn = np.asarray(im.convert("RGB"), dtype=np.float64)
            assert np.abs(video[i] - drawn).mean() < 6, i


def test_an_mp4_without_imageio_ffmpeg_is_one_clear_error(
    scenes, worlds, body, tmp_path, monkeypatch
):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import fails
    with pytest.raises(StickleError, match="needs imageio-ffmpeg"):
        render_gif(scenes["rotating"][0], worlds["rotating"], body, tmp_path / "a.mp4")
    assert not (tmp_path / "a.mp4").exists()


def test_bad_animation_requests_are_refused(scenes, worlds, body, tmp_path):
    scene, world = scenes["rotating"][0], worlds["rotating"]
    with pytest.raises(StickleError, match=".gif or an .mp4"):
        render_gif(scene, world, body, tmp_path / "a.png")
    with pytest.raises(StickleError, match="every"):
        render_gif(scene, world, body, tmp_path / "a.gif", every=0)
    with pytest.raises(StickleError, match="follow"):
        render_gif(scene, world, body, tmp_path / "a.gif", follow=scene.n_stickles)


def test_each_generations_best_side_by_side_is_named_by_generation(
    browser, scenes, worlds, body, tmp_path
):
    base = scenes["rotating"][0]
    gens = np.array([0, 3, 9, 12, 29])
    together = Scene(
        "generations 0..29: each one's best",
        base.vertices,
        base.scores,
        ids=gens,
        id_prefix="gen ",
    ).in_lanes()
    path = build_page([together], worlds["rotating"], body, tmp_path / "t.html")
    page = load(browser, path, "#frame=45&follow=29")
    assert page.evaluate("window.stickles.state().follow") == 4
    best = together.best_index()
    items = page.evaluate(
        "[...document.querySelectorAll('#list li span:first-child')]"
        ".map((e) => e.textContent)"
    )
    assert items[0] == f"1. gen {gens[best]} ★"
    assert sorted(items) == sorted(
        f"{r}. gen {g}{' ★' if g == gens[best] else ''}"
        for r, g in zip(range(1, 6), gens[np.argsort(-together.scores)], strict=True)
    )
    overlay = page.evaluate("document.getElementById('overlay').textContent")
    assert overlay == (
        f"generations 0..29: each one's best · best gen {gens[best]} "
        f"{together.scores[best]:.2f} m\nfollowing gen 29"
    )
    assert canvas_pixels(page).astype(np.int64).std() > 10
    assert_clean(page, path)
