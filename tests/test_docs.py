"""The README and the docs pages: every runnable block runs (tests/docblocks.py
says how a block is marked, shrunk or skipped), and the facts they state are
the code's."""

import ast
import csv
import importlib.util
import json
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from docblocks import ROOT, blocks, pages

from stickles.config import load_experiment
from stickles.resources import configs_dir
from stickles.sweep.spec import load_sweep

# made absolute now: the blocks run in another folder
PYTHONPATH = os.pathsep.join(
    str(Path(p).resolve())
    for p in os.environ.get("PYTHONPATH", "").split(os.pathsep)
    if p
)


def _run_sh(block, cwd: Path) -> None:
    env = {
        **os.environ,
        "PATH": f"{Path(sys.executable).parent}{os.pathsep}"
        f"{os.environ.get('PATH', '')}",
        "COLUMNS": "100",
        "PYTHONPATH": PYTHONPATH,
    }
    done = subprocess.run(
        ["bash", "-euo", "pipefail", "-c", block.code()],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, f"{block.where}\n{block.code()}\n{done.stderr}"


@pytest.mark.parametrize("page", pages(), ids=lambda p: p.name)
def test_every_runnable_block_runs(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "__doc__"}
    for block in blocks(page):
        if block.lang == "toml":
            table = tomllib.loads(block.code())  # every TOML shown parses
            if block.file is not None:
                (tmp_path / block.file).write_text(block.code())
            assert table is not None
        elif block.lang in ("sh", "python") and block.skip is None:
            if block.file is not None:
                (tmp_path / block.file).write_text(block.code())
            if block.lang == "sh":
                _run_sh(block, tmp_path)
            else:
                exec(compile(block.code(), block.where, "exec"), namespace)


def _bench_table_module():
    spec = importlib.util.spec_from_file_location(
        "bench_table", ROOT / "bench" / "bench_table.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_bench_tables_are_made_from_their_reports():
    """A table marked `<!-- bench-table: bench/X.json [VIEW] -->` is what
    bench/bench_table.py makes of docs/bench/X.json (in that view), to the
    last digit."""
    made = _bench_table_module().table
    marked = 0
    for page in pages():
        lines = page.read_text().splitlines()
        for i, line in enumerate(lines):
            found = re.fullmatch(
                r"<!--\s*bench-table:\s*(\S+)(?:\s+(\S+))?\s*-->", line.strip()
            )
            if not found:
                continue
            marked += 1
            rows = [x for x in lines[i + 1 :] if x.strip()]
            end = next(
                (k for k, x in enumerate(rows) if not x.startswith("|")), len(rows)
            )
            report = json.loads((page.parent / found[1]).read_text())
            view = found[2] or "engines"
            assert "\n".join(rows[:end]) == made(report, view), f"{page.name}:{i + 1}"
    assert marked, "no page marks a bench table"


def test_the_benchmarks_headline_is_the_newest_report():
    """docs/benchmarks.md's figures are those of the reports that
    docs/performance.md's tables are made from."""
    bench = ROOT / "docs" / "bench"
    report = json.loads((bench / "zen3-quiet-all-engines.json").read_text())
    row = next(
        r
        for r in report["results"]
        if r["engine"] == "opencl-f32" and r["batch"] == 4096
    )
    peak = report["limit"]["engines"]["opencl-f32"]["by_batch"]
    of_peak = next(b["of_peak"] for b in peak if b["batch"] == 4096)
    sweeps = json.loads((bench / "zen3-quiet-sweep-ab.json").read_text())
    walls = [
        one["results"][0]["wall_seconds"]["median"]
        for one in sweeps["reports"]
        if one["side"] == "after"
    ]
    stated = (
        f"On a {report['machine']['cores']}-core AMD EPYC (Zen 3, AVX2) with PoCL "
        "and nothing else running, the exact float32 kernel evaluates "
        f"{row['msfps']['median']:.3g} M stickle-frames per second of wall time at "
        f"batch 4096, {row['ratio_to_fastest_peer']:.3g}x the fastest CPU peer "
        f"(`{row['fastest_peer']}`), its kernel time at {100 * of_peak:.1f}% of the "
        "CPU's nominal fp32 peak; the paper's grid takes "
        f"{min(walls):.1f} to {max(walls):.1f} s."
    )
    page = (ROOT / "docs" / "benchmarks.md").read_text()
    assert stated in " ".join(page.split())


def stored_claims(path: Path) -> dict[str, dict]:
    """A sweep report's claims.csv: the row of each claim (block "all")."""
    with open(path) as f:
        return {r["claim"]: r for r in csv.DictReader(f) if r["block"] == "all"}


def claim_cells(row: dict) -> list[str]:
    """A claim's verdict, effect and Holm p (for the claim where reproduced,
    against it where refuted, the smaller where inconclusive) as
    docs/results.md shows them."""
    p_for, p_against = float(row["p_holm"]), float(row["p_against_holm"])
    p = {"reproduced": p_for, "refuted": p_against}.get(
        row["verdict"], min(p_for, p_against)
    )
    return [
        row["verdict"],
        f"{row['effect_name']} = {float(row['effect']):.2f}",
        "< 0.0001" if p < 1e-4 else f"{p:.2g}",
    ]


def test_the_results_claims_table_is_the_stored_reports():
    """docs/results.md's table of every claim, marked `<!-- claims-table:
    SHIPPED.csv LITERAL.csv -->`, has each claim of the two stored claims
    reports (tests/test_paper_claims.py checks them against their runs), in
    their order, with their verdicts, effects and p-values, and a reason."""
    page = ROOT / "docs" / "results.md"
    lines = page.read_text().splitlines()
    marker = r"<!--\s*claims-table:\s*(\S+)\s+(\S+)\s*-->"
    at = [i for i, x in enumerate(lines) if re.fullmatch(marker, x.strip())]
    assert len(at) == 1
    found = re.fullmatch(marker, lines[at[0]].strip())
    shipped, literal = (stored_claims(page.parent / found[k]) for k in (1, 2))
    rows = [x for x in lines[at[0] + 1 :] if x.strip()]
    end = next(k for k, x in enumerate(rows) if not x.startswith("|"))
    table = [[c.strip() for c in x.strip().strip("|").split("|")] for x in rows[2:end]]
    assert [c[0].strip("`") for c in table] == list(shipped) == list(literal)
    for cells in table:
        name = cells[0].strip("`")
        assert cells[1:4] == claim_cells(shipped[name]), name
        assert cells[4:7] == claim_cells(literal[name]), name
        assert len(cells) == 8 and cells[7], name


def test_skipped_blocks_say_why():
    for page in pages():
        for block in blocks(page):
            if block.skip is not None:
                assert len(block.skip.split()) >= 3, block.where


def _text() -> str:
    return "\n".join(p.read_text() for p in pages())


def test_the_paper_sweep_is_stated_as_it_is():
    sweep = load_sweep("paper")
    n = len(sweep.runs)
    assert n == 400 and sweep.spec.generations == 30
    text = _text() + (ROOT / "bench" / "README.md").read_text()
    stated = re.findall(
        r"paper's grid \((\d+) runs|sweep run paper`: (\d+) runs",
        " ".join(text.split()),
    )
    assert stated and all(int(a or b) == n for a, b in stated), stated
    assert f"`stickles sweep run paper` now makes {n} runs" in " ".join(text.split())
    assert f"Run the paper's grid ({n} runs)" in (ROOT / "README.md").read_text()
    assert f"{len(sweep.spec.seeds)} seeds, {n} runs" in _text()


def test_the_shipped_bodies_and_worlds_are_the_ones_named():
    page = (ROOT / "docs" / "evolve-and-watch.md").read_text()
    flat = " ".join(page.split())
    for kind in ("bodies", "worlds"):
        names = sorted(p.stem for p in (configs_dir() / kind).glob("*.toml"))
        for name in names:
            assert f"`{name}`" in flat, (kind, name)
    listed = re.search(r"worlds are named \((.*?)\) or given", flat)[1]
    shipped = {
        p.stem for k in ("bodies", "worlds") for p in (configs_dir() / k).glob("*.toml")
    }
    assert set(re.findall(r"`([\w-]+)`", listed)) == shipped


def test_the_paper_experiment_is_stated_as_it_is():
    setup = load_experiment(None)  # what `stickles evolve` runs
    exp, world = setup.experiment, setup.world
    assert exp == load_experiment("paper").experiment
    readme = " ".join((ROOT / "README.md").read_text().split())
    ga = exp.ga
    stated = (
        f"NS = {exp.controller.ns}, {ga.initial_population} random stickles, "
        f"the top {ga.top_k} breed {ga.children} children each generation, "
        f"mutation and diversity {ga.mutation}, {world.duration:g} s at "
        f"{world.fps:g} fps, {exp.generations} generations, "
        f"seed {exp.seed}"
    )
    assert ga.mutation == ga.diversity
    assert stated in readme
    assert stated in " ".join(
        (ROOT / "docs" / "getting-started.md").read_text().split()
    )


def test_the_cli_page_is_markdown_without_boxes():
    """The command-line page is made from the command tree as Markdown: every
    command has its section and every option its item, and no rich box
    character (U+2500-U+257F) is left to clip in the page's column."""
    spec = importlib.util.spec_from_file_location(
        "cli_reference", ROOT / "docs" / "hooks" / "cli_reference.py"
    )
    hook = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hook)
    page = hook.on_page_markdown((ROOT / "docs" / "cli.md").read_text())
    assert hook.MARKER not in page
    assert not re.search("[\u2500-\u257f]", page)
    for words, command in hook.command_paths():
        assert f"## `{' '.join(['stickles', *words])}`" in page, words
        for param in command.params:
            for name in param.opts:
                if name.startswith("-"):
                    assert f"`{name}" in page or f", {name}" in page, (words, name)


def test_every_package_docstring_names_its_modules():
    """A newcomer reads a folder's `__init__` first: it names every module
    the folder holds (the top-level modules are named by architecture.md)."""
    import stickles

    top = Path(stickles.__file__).parent
    architecture = (ROOT / "docs" / "architecture.md").read_text()
    unnamed = []
    for init in sorted(top.glob("*/__init__.py")):
        doc = ast.get_docstring(ast.parse(init.read_text())) or ""
        for module in sorted(init.parent.glob("*.py")):
            if module.stem != "__init__" and not re.search(rf"\b{module.stem}\b", doc):
                unnamed.append(f"{init.parent.name}/{module.name}")
    for module in sorted(top.glob("*.py")):
        if module.stem.strip("_") and module.stem not in architecture:
            unnamed.append(module.name)
    assert unnamed == []
