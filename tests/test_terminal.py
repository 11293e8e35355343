"""Tables at 80 and 120 columns: the cells that identify a row stay whole."""

import io
import re

import numpy as np
import pytest
from rich.console import Console

from stickles import benchmark
from stickles.benchmark.verify import CaseReport, verify_table
from stickles.grid import Column, Grid, markdown, terminal_table, text_columns
from stickles.report.cells import fmt_interval
from stickles.report.show import show_run
from stickles.results.records import Checkpoint, GenerationStats
from stickles.results.store import Store
from stickles.stats import Interval
from stickles.terminal import progress, short_ids

WIDTHS = (80, 120)
BODIES = ("stickle", "long-limbs", "short-limbs", "asym-leg")
WORLDS = ("rotating", "torso-locked")


def render(table_or_call, width: int) -> list[str]:
    """The lines a Console of `width` columns prints."""
    console = Console(file=io.StringIO(), width=width, highlight=False)
    if callable(table_or_call):
        table_or_call(console)
    else:
        console.print(table_or_call)
    lines = console.file.getvalue().splitlines()
    assert max(len(line) for line in lines) <= width
    return lines


def assert_whole(lines: list[str], cells: list[list[str]]) -> None:
    """Every row's identifying cells on one printed line, uncut."""
    for row in cells:
        assert any(all(f" {c} " in line for c in row) for line in lines), row


def sweep_store(path) -> list[tuple[str, str]]:
    """A results file of 32 paper-like runs; returns (run id, name) pairs."""
    rng = np.random.default_rng(0)
    out = []
    with Store(path) as s:
        for k in range(32):
            ns = (2, 3, 4, 15)[k % 4]
            body, world = BODIES[k // 8 % 4], WORLDS[k // 4 % 2]
            rid = f"{rng.integers(2**63):016x}{k:04x}"
            name = f"paper/controller.ns={ns},world={world},body={body}/s{k % 8}"
            s.create_run(rid, name, "{}", k % 8, "opencl", "float32", "paper-3f2a")
            fitness = rng.normal(50, 20, 8)
            stats = GenerationStats.of(0, fitness, 0.002, 0.0001)
            genomes = np.zeros((8, 18, 3, 2))
            s.commit_generation(
                rid, stats, genomes, fitness, Checkpoint(1, genomes, {})
            )
            out.append((rid, name))
    return out


@pytest.mark.parametrize("width", WIDTHS)
def test_show_keeps_run_ids_and_names_whole(tmp_path, width):
    runs = sweep_store(tmp_path / "paper.db")
    lines = render(lambda c: show_run(tmp_path / "paper.db", console=c), width)
    short = short_ids(r for r, _ in runs)
    cells = [[short[r], n.split("/", 1)[1].replace("controller.", "")] for r, n in runs]
    assert_whole(lines, cells)
    assert all(len(v) == 8 for v in short.values())


@pytest.mark.parametrize("width", WIDTHS)
def test_bench_keeps_engine_and_batch_whole(width):
    engines = ("opencl-f32", "opencl-f32-fast", "opencl-f64", "numpy", "numba-f32")
    results = [
        {
            "engine": e,
            "batch": b,
            "frames_timed": 900,
            "load_before_max": 0.1,
            "msfps": {"median": 10.63, "min": 2.61, "max": 10.71},
            "kernel_msfps": {"median": 11.2},
            "cpu_msfps": {"median": 5.31},
            "ratio_to_numpy": 96.8,
        }
        for b in (32, 4096, 16384)
        for e in engines
    ]
    report = {"machine": {"cores": 2}, "results": results}
    lines = render(benchmark.bench_table(report, width), width)
    assert_whole(lines, [[e, str(b)] for b in (32, 4096, 16384) for e in engines])
    assert any("10.6" in line for line in lines)
    if width == 120:
        assert any("2.61-10.7" in line for line in lines)  # the spread fits here


@pytest.mark.parametrize("width", WIDTHS)
def test_verify_keeps_the_case_and_its_verdict_whole(width):
    reports = [
        CaseReport(
            b,
            w,
            ns,
            84,
            84,
            max_fitness_difference=0.0,
            step_checks=8,
            step_identical=8,
        )
        for b in BODIES
        for w in WORLDS
        for ns in (2, 3, 15)
    ]
    lines = render(verify_table(reports, width), width)
    assert_whole(lines, [[r.body, r.world, str(r.ns), "100.0%"] for r in reports])


@pytest.mark.parametrize("width", WIDTHS)
def test_a_sweep_report_table_with_intervals(width):
    """The table shape of a sweep report: three axes, seeds, an interval."""
    columns = (
        Column("controller.ns", key=True, short="ns"),
        Column("world", "left", key=True),
        Column("body", "left", key=True),
        Column("seeds", drop=1),
        Column("final best (95%)", short="final best"),
        Column("half at gen", short="half", drop=2),
    )
    rows = [
        [str(ns), w, b, "8/8", fmt_interval(_interval(74.61 + ns, 13.71)), "7"]
        for ns in (2, 3, 4, 15)
        for w in WORLDS
        for b in BODIES
    ]
    lines = render(terminal_table(Grid(columns, rows), width), width)
    assert_whole(lines, [[r[0], r[1], r[2], r[4]] for r in rows])
    assert len(lines) < 32 + 8  # one line a cell


def test_columns_go_in_the_order_of_their_value():
    columns = (
        Column("id", key=True),
        Column("a", drop=1),
        Column("b", drop=2),
        Column("c"),
    )
    grid = Grid(columns, [["x" * 30, "a" * 20, "b" * 20, "c" * 5]])
    widths = {
        w: [c.header for c in terminal_table(grid, w).columns] for w in (100, 70, 50)
    }
    assert widths == {100: ["id", "a", "b", "c"], 70: ["id", "a", "c"], 50: ["id", "c"]}


def test_short_headers_come_before_any_column_is_dropped():
    columns = (
        Column("id", key=True),
        Column("a long header", short="a", drop=1),
        Column("b"),
    )
    grid = Grid(columns, [["x" * 30, "1", "2"]])
    headers = {
        w: [c.header for c in terminal_table(grid, w).columns] for w in (60, 45, 38)
    }
    assert headers == {
        60: ["id", "a long header", "b"],
        45: ["id", "a", "b"],
        38: ["id", "b"],
    }


def test_a_dropped_column_of_one_value_is_named_in_the_caption():
    grid = Grid(
        text_columns(["cell", "seeds", "best", "worst"]),
        [["a" * 30, "8/8", "1.5", "0.5"], ["b" * 30, "8/8", "2.5", "0.7"]],
        "t",
        note="a note",
        marked=frozenset({(1, 2)}),
    ).dropping_fixed()
    assert [c.drop for c in grid.columns] == [0, 1, 0, 0]
    wide, narrow = (
        terminal_table(grid, 80, rules=False),
        terminal_table(grid, 45, rules=False),
    )
    assert [c.header for c in wide.columns] == ["cell", "seeds", "best", "worst"]
    assert wide.caption == "a note"
    assert [c.header for c in narrow.columns] == ["cell", "best", "worst"]
    assert narrow.caption == "a note; seeds: 8/8 in every row"
    lines = render(narrow, 45)
    assert any("2.5*" in line for line in lines)
    assert not any("1.5*" in line for line in lines)


def test_a_grid_as_markdown():
    grid = Grid(
        (Column("engine", "left", key=True), Column("batch"), Column("x")),
        [["numpy", "32", ""], ["opencl", "4096", "1.5"]],
        "Speed:",
        note="x: against numpy",
        marked=frozenset({(1, 2)}),
    )
    assert markdown(grid) == (
        "Speed:\n\n"
        "| engine | batch | x |\n"
        "| --- | ---: | ---: |\n"
        "| numpy | 32 |  |\n"
        "| opencl | 4096 | 1.5* |\n\n"
        "x: against numpy"
    )
    assert markdown(Grid(grid.columns, [])).splitlines() == [
        "| engine | batch | x |",
        "| --- | ---: | ---: |",
    ]


def _interval(mean: float, half: float) -> Interval:
    return Interval(8, mean, mean - half, mean + half)


def test_intervals_are_rounded_to_their_precision():
    assert fmt_interval(_interval(74.6123, 13.71)) == "74.6 ± 13.7"
    assert fmt_interval(_interval(3.14159, 0.01234)) == "3.1416 ± 0.0123"
    assert fmt_interval(_interval(1234.5, 151.0)) == "1234 ± 151"
    assert fmt_interval(_interval(2.5, 1e-7)) == "2.5000 ± 0.0000"  # at most 4
    assert fmt_interval(_interval(0.74612, 0.1371), 100.0) == "74.6 ± 13.7"
    assert fmt_interval(_interval(74.6123, 0.0)) == "74.6 ± 0"
    assert fmt_interval(Interval(1, 74.6123, None, None)) == "74.6"
    assert fmt_interval(Interval(0, float("nan"), None, None)) == ""


def test_short_ids_are_the_shortest_unique_prefixes():
    ids = ["abcdef0123456", "abcdef0129999", "ffff", "abc"]
    assert short_ids(ids) == {
        "abcdef0123456": "abcdef0123",
        "abcdef0129999": "abcdef0129",
        "ffff": "ffff",
        "abc": "abc",
    }
    assert short_ids(["1234567890ab", "1234567890ab"]) == {"1234567890ab": "12345678"}


@pytest.mark.parametrize("remaining", [False, True])
def test_the_progress_bar_shows_done_of_total_and_goes_when_done(remaining):
    out = io.StringIO()
    console = Console(file=out, width=100, force_terminal=True, highlight=False)
    with progress(console, remaining=remaining) as bar:
        task = bar.add_task("runs", total=7)
        bar.advance(task, 3)
        bar.refresh()
        line = bar.make_tasks_table(bar.tasks)
        shown = render(line, 100)[0]
    assert shown.startswith("runs") and "3/7" in shown and "0:00:00" in shown
    times = re.findall(r"-:--:--|\d:\d\d:\d\d", shown)
    assert len(times) == (2 if remaining else 1)


def test_a_quiet_progress_bar_prints_nothing():
    out = io.StringIO()
    console = Console(file=out, width=100, force_terminal=True)
    with progress(console, quiet=True) as bar:
        bar.advance(bar.add_task("runs", total=2), 2)
    assert out.getvalue() == ""
