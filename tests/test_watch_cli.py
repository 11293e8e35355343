"""`stickles replay` and `stickles plot` on stored runs."""

import re

import numpy as np
import pytest
from helpers import decode, one_error, page_data, run_cli
from PIL import Image

from stickles.config import Setup
from stickles.engines import default_precision
from stickles.engines.base import Job
from stickles.engines.reference import ReferenceEngine
from stickles.report.plot import labels_by_difference
from stickles.results.store import open_store


@pytest.fixture
def runs(tmp_path, capsys, small):
    """Three short runs: NS=2 seed 2, NS=4 seeds 2 and 5 (numpy engine)."""
    out = {}
    for name, extra in (
        ("a", ["--ns", "2"]),
        ("b", ["--ns", "4"]),
        ("c", ["--ns", "4", "--seed", "5"]),
    ):
        out[name] = tmp_path / name
        code, _, err = run_cli(
            capsys, "evolve", "--config", str(small), "--out", str(out[name]), *extra
        )
        assert code is None or code == 0, err
    return out


def test_replay_page_holds_the_chosen_generations(runs, capsys):
    page = runs["a"] / "page.html"
    code, out, err = run_cli(
        capsys,
        "replay",
        str(runs["a"]),
        "--generation",
        "0,best,last",
        "--top",
        "5",
        "--out",
        str(page),
    )
    assert code in (None, 0), err
    assert "warning" not in out
    html = page.read_text()
    assert "http://" not in html and "https://" not in html  # nothing to fetch
    with open_store(runs["a"]) as store:
        info = store.run()
        gens = store.generations(info.run_id)
    best_gen = max(gens, key=lambda g: g.best).gen
    labels = re.findall(r"generation (\d+)", html)
    assert {"0", str(best_gen), str(gens[-1].gen)} <= set(labels)


def test_replay_gif_and_errors(runs, capsys, tmp_path):
    gif = tmp_path / "best.gif"
    code, _, err = run_cli(
        capsys, "replay", str(runs["b"]), "--top", "2", "--gif", str(gif)
    )
    assert code in (None, 0), err
    with Image.open(gif) as im:
        frames = getattr(im, "n_frames", 1)
    with open_store(runs["b"]) as store:
        world = Setup.from_json(store.run().config).world
    assert frames == world.frames // 3 + 1
    assert not (runs["b"] / "replay.html").exists()
    code, _, err = run_cli(capsys, "replay", str(runs["b"]), "--generation", "99")
    one_error(code, err, "--generation '99'", "0..2")
    code, _, err = run_cli(capsys, "replay", str(tmp_path / "nowhere"))
    assert code == 2 and "Traceback" not in err


def test_replay_follow_puts_the_camera_on_the_stored_best_stickle(
    runs, capsys, tmp_path
):
    """`replay --gif --follow`: the animation is the one whose camera follows
    the stickle with the stored generation's best score, not the lead
    camera's."""
    from stickles.replay import render_gif
    from stickles.replay.from_run import run_scenes

    gif = tmp_path / "follow.gif"
    code, out, err = run_cli(
        capsys,
        "replay",
        runs["a"],
        "--generation",
        "last",
        "--top",
        "3",
        "--gif",
        gif,
        "--follow",
    )
    assert code in (None, 0) and f"wrote {gif}" in out, err
    with open_store(runs["a"]) as store:
        info = store.run()
        last = store.generations(info.run_id)[-1]
    setup, (scene,), _ = run_scenes(runs["a"], "last", 3, animation=True)
    best = list(scene.ids).index(last.best_index)
    assert float(scene.scores[best]) == last.best
    drawn = {}
    for name, follow in (("best", best), ("lead", None)):
        drawn[name] = render_gif(
            scene, setup.world, setup.body, tmp_path / f"{name}.gif", follow=follow
        )
    assert gif.read_bytes() == drawn["best"].read_bytes()
    assert gif.read_bytes() != drawn["lead"].read_bytes()


def test_plot_labels_runs_by_their_difference(runs, capsys, tmp_path):
    png = tmp_path / "fig7.png"
    code, out, err = run_cli(
        capsys,
        "plot",
        str(runs["a"]),
        str(runs["b"]),
        str(runs["c"]),
        "--out",
        str(png),
    )
    assert code in (None, 0), err
    assert "3 runs as 2 lines (NS=2; NS=4)" in out
    with Image.open(png) as im:
        assert im.size[0] > 100
    code, out, err = run_cli(capsys, "plot", str(runs["a"]))
    assert code in (None, 0), err
    assert f"wrote {runs['a'] / 'figure7.png'}: 1 run as 1 line (NS=2, " in out
    assert (runs["a"] / "figure7.png").read_bytes().startswith(b"\x89PNG")


def test_labels_by_difference():
    a = {"controller.ns": 3, "world": "rotating", "ga.mutation": 0.15}
    b = dict(a, **{"controller.ns": 15})
    c = dict(a, **{"ga.mutation": 0.3})
    assert labels_by_difference([a, b, c]) == [
        "NS=3, mutation=0.15",
        "NS=15, mutation=0.15",
        "NS=3, mutation=0.3",
    ]
    assert labels_by_difference([a, a]) == ["NS=3, rotating"] * 2
    # an axis key reads as in the sweep report's tables: its last part
    d = dict(a, **{"ga.top_k": 4})
    e = dict(a, **{"ga.top_k": 2})
    assert labels_by_difference([d, e]) == ["top_k=4", "top_k=2"]


def test_replayed_positions_match_the_run(runs, capsys, tmp_path):
    """`replay --no-lanes`: the page's embedded trajectories are a reference
    re-simulation of the stored last generation's best genomes, from the
    shared origin, to within half the quantisation step."""
    page = tmp_path / "page.html"
    code, out, err = run_cli(
        capsys,
        "replay",
        runs["a"],
        "--generation",
        "last",
        "--top",
        "3",
        "--no-lanes",
        "--out",
        page,
    )
    assert code in (None, 0) and "warning" not in out, err
    with open_store(runs["a"]) as store:
        info = store.run()
        setup = Setup.from_json(info.config)
        last = store.generations(info.run_id)[-1].gen
        genomes, fitness = store.population(info.run_id, last)
    (scene,) = page_data(page)["scenes"]
    ids = scene["ids"]
    assert sorted(fitness[ids]) == sorted(fitness)[-3:]  # the 3 best
    assert scene["scores"] == [float(fitness[i]) for i in ids]
    engine = ReferenceEngine(
        setup.experiment.precision or default_precision(setup.experiment.engine)
    )
    ev = engine.evaluate(Job(genomes[ids], setup.body, setup.world, (0, 1, 2)))
    assert (ev.fitness == fitness[ids]).all()
    error = np.abs(decode(scene, setup.body.n_vertices) - ev.vertices).max()
    assert error <= max(scene["step_mm"]) / 2000 + 1e-9
