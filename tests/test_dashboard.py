"""The live page (`stickles serve`) on any results file, in headless
Chromium: a sweep's running runs drawn and growing, the runs table sorted
and filtered, a lone evolve run's page, a file of two sweeps listed, the
file replaced and gone; and the data routes paging their rows."""

import http.client
import json
import os
import threading
from contextlib import contextmanager

import pytest
from helpers import run_cli
from synthetic import SyntheticSweep

from stickles.report.results import table_rows
from stickles.report.serve import Dashboard, answer, make_server
from stickles.sweep.spec import load_sweep


def sweep_file(folder, name: str = "tiny"):
    """A sweep of 6 runs (NS 2 and 3, 3 seeds) of a 6-generation experiment."""
    exp = folder / "exp.toml"
    exp.write_text("engine = 'numpy'\ngenerations = 6\n")
    path = folder / f"{name}.toml"
    path.write_text(
        f"name = '{name}'\nbase = '{exp}'\nseeds = 3\n[axes]\n"
        "'controller.ns' = [2, 3]\n"
    )
    return path


@pytest.fixture
def tiny(tmp_path):
    return load_sweep(sweep_file(tmp_path))


@contextmanager
def serving(db, **options):
    server = make_server(db, port=0, **options)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()


def curve(plot: str, key: str) -> str:
    """JS: how many points the curve `key` of plot `plot` has (0: none)."""
    return (
        f"(document.querySelector('#{plot} path.series[data-key=\"{key}\"]')"
        "?.getAttribute('d').match(/[ML]/g) ?? []).length"
    )


def points(page, plot: str, key: str) -> int:
    return page.evaluate(curve(plot, key))


def rows(page) -> list[str]:
    return page.evaluate(
        "[...document.querySelectorAll('#runsbody tr')].map(tr => tr.dataset.run)"
    )


def test_a_sweep_mid_way_its_running_curves_grow_and_its_runs_sort(
    tiny, tmp_path, browser
):
    db = tmp_path / "live.db"
    writer = SyntheticSweep(db, tiny, seed=3)
    runs = list(tiny.runs)
    total = runs[0].setup.experiment.total_generations
    writer.start(runs[:4])
    writer.grow(runs[:2], total)  # two done
    writer.grow(runs[2:4], 2)  # two running
    running = runs[2].run_id
    claims = tmp_path / "claims.toml"
    claims.write_text(
        '[[claim]]\nname = "ns2"\ntext = "NS 2 learns"\nstatistic = "last_best"\n'
        'baseline = "gen0_best"\ntest = "paired-t"\ndirection = "greater"\n'
        'where = { "controller.ns" = 2 }\n'
    )
    try:
        with serving(db, claims=str(claims)) as base:
            page = browser.open(base, (1200, 900))
            page.wait_for("document.querySelectorAll('#runsbody tr').length === 4")
            page.wait_for(f"{curve('runplot', running)} === 2")
            assert points(page, "runplot", runs[0].run_id) == total
            assert points(page, "cellplot", "NS=2") == total  # its mean over 3
            writer.grow(runs[2:4], 2)
            page.wait_for(f"{curve('runplot', running)} === 4", 30)
            panels = page.evaluate(
                "document.querySelectorAll('#figure7 path.series').length"
            )
            assert panels == 2  # one panel, NS 2 and NS 3
            hover = page.evaluate(
                "(() => { const s = document.querySelector('#cellplot svg');"
                " const r = s.getBoundingClientRect();"
                " const at = (type, x) => s.dispatchEvent(new MouseEvent(type,"
                " {clientX: r.left + x * r.width, clientY: r.top + r.height / 2,"
                " bubbles: true}));"
                " at('mousemove', 0.5);"
                " const tip = document.querySelector('#cellplot .tip').textContent;"
                " at('mousedown', 0.1); at('mousemove', 0.4); at('mouseup', 0.4);"
                " const ticks = [...s.querySelectorAll('text')]"
                ".map(t => t.textContent);"
                " return [tip, ticks]; })()"
            )
            assert hover[0].startswith("generation ") and "NS=2 (n=3)" in hover[0]
            assert str(total - 1) not in hover[1]  # zoomed into the first gens
            page.evaluate("document.querySelector('#cellplot .legend span').click()")
            assert (
                page.evaluate(
                    "document.querySelectorAll('#cellplot path.series').length"
                )
                == 1
            )
            page.evaluate("document.querySelector('#cellplot .legend span').click()")
            page.evaluate("document.querySelector('#claims a').click()")  # its cells
            shown = "[...document.querySelectorAll('#cellplot path.series')]"
            assert page.evaluate(f"{shown}.map(p => p.dataset.key)") == ["NS=2"]
            page.evaluate(
                "document.querySelector('#runshead th[data-key=\"best_so_far\"]')"
                ".click()"
            )
            best = max(
                (r for r in table_rows(db, "runs") if r["generations"]),
                key=lambda r: r["best_so_far"],
            )
            assert rows(page)[0] == best["run_id"]
            page.evaluate(
                "(s => { s.value = 'running'; s.dispatchEvent(new Event('change')) })"
                "(document.getElementById('fstatus'))"
            )
            assert sorted(rows(page)) == sorted(r.run_id for r in runs[2:4])
            links = page.evaluate(
                "[...document.querySelectorAll('#runsbody a')].map(a => a.href)"
            )
            assert all(u.startswith(f"{base}replay/{u.split('/')[-2]}/") for u in links)
            assert len(links) == 2
            assert page.errors == []
            assert page.requests and all(u.startswith(base) for u in page.requests)
            writer.close()
            other = tmp_path / "other.db"
            SyntheticSweep(other, tiny, seed=4).close()
            os.replace(other, db)
            page.wait_for(
                "document.getElementById('notice').textContent"
                ".includes('the file was replaced')",
                30,
            )
            os.unlink(db)
            page.wait_for(
                "document.getElementById('error').textContent.includes('no such file')",
                30,
            )
    finally:
        writer.close()


def test_a_lone_evolve_run_and_a_file_of_two_sweeps_are_served(
    tiny, tmp_path, browser, capsys, small
):
    out = tmp_path / "run"
    code, _, err = run_cli(capsys, "evolve", "--config", str(small), "--out", str(out))
    assert code == 0, err
    [row] = table_rows(out, "runs")
    with serving(out) as base:
        page = browser.open(base, (1000, 800))
        page.wait_for("document.querySelectorAll('#gens tr').length > 0")
        assert points(page, "curve", "best") == row["generations"] == 3
        assert page.evaluate("document.querySelectorAll('#gens tr').length") == 3
        link = page.evaluate("document.querySelector('#runbest a').href")
        assert link.startswith(f"{base}replay/{row['run_id']}/")
        assert page.errors == [] and all(u.startswith(base) for u in page.requests)
    db = tmp_path / "two.db"
    for name in ("first", "second"):
        SyntheticSweep(db, load_sweep(sweep_file(tmp_path, name))).close()
    with serving(db) as base:
        page = browser.open(base, (1000, 800))
        names = page.wait_for(
            "[...document.querySelectorAll('#sweeplist a')].map(a => a.textContent)"
            ".join(',') || false"
        )
        assert names == "first,second"
        page = browser.open(f"{base}?sweep=second", (1000, 800))
        page.wait_for(
            "document.getElementById('title').textContent"
            ".startsWith('stickles sweep second')"
        )
        assert page.errors == []


def test_the_data_routes_page_their_rows_and_refuse_bad_parameters(tiny, tmp_path):
    db = tmp_path / "paged.db"
    writer = SyntheticSweep(db, tiny)
    runs = list(tiny.runs)
    writer.start(runs)
    writer.grow(runs, 3)
    writer.close()
    board = Dashboard(db)

    def get(path, **query):
        code, kind, body = answer(board, path, query)
        return code, json.loads(body) if kind == "application/json" else body

    seen, after = [], ""
    while True:
        _, page = get("/runs.json", limit="4", after=after)
        assert len(page["rows"]) <= 4
        seen += [r["run_id"] for r in page["rows"]]
        after = page["after"]
        if not page["more"]:
            break
    assert sorted(seen) == sorted(r.run_id for r in runs)
    _, data = get("/data.json")
    assert len(data["bands"]) == 2 and len(data["bands"][0]["mean"]) == 3
    [host] = data["time"]["hosts"]  # 18 generations of 0.05 s kernel, 0.01 s host
    assert (host["runs"], host["generations"]) == (6, 18)
    assert host["kernel"] == pytest.approx(0.9) and host["other"] == pytest.approx(0.18)
    rate = data["time"]["rate"]
    width = rate["start"][1] - rate["start"][0]
    assert sum(rate["hosts"][host["host"]]) * width == pytest.approx(18, rel=1e-3)
    later = "9999-01-01T00:00:00+00:00"
    _, quiet = get("/data.json", since=later)
    assert quiet["bands"] == [] and get("/runs.json", since=later)[1]["rows"] == []
    _, index = get("/index.json")
    assert [s["name"] for s in index["sweeps"]] == ["tiny"] and index["runs"] == []
    with serving(db) as base:
        for path in (
            "/runs.json?limit=0",
            "/runs.json?limit=x",
            "/run/zz.json",
            "/run/ab.json",
            "/runs.json?sweep=nope",
            "/data.json/x",
        ):
            conn = http.client.HTTPConnection(base[7:-1], timeout=30)
            conn.request("GET", path)
            reply = conn.getresponse()
            body = reply.read().decode()
            assert reply.status == 404 and len(body.splitlines()) == 1, (path, body)
