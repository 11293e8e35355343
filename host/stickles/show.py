"""`stickles show`: a stored run (or the runs of a results file) in the terminal."""

from pathlib import Path

from rich.console import Console
from rich.table import Table

from .config import Setup
from .store import RunInfo, Store, open_store


def _runs_table(store: Store, runs: list[RunInfo]) -> Table:
    table = Table(title=f"{store.path}: {len(runs)} runs")
    for col in ("run id", "sweep", "name", "status", "seed", "generations", "best"):
        table.add_column(col, justify="right" if col in ("seed", "best") else "left")
    for r in runs:
        gens = store.generations(r.run_id)
        best = max((g.best for g in gens), default=None)
        table.add_row(
            r.run_id,
            r.sweep_id or "",
            r.name,
            r.status,
            str(r.seed),
            str(len(gens)),
            "" if best is None else f"{best:.4f}",
        )
    return table


def _generations_table(store: Store, info: RunInfo) -> Table:
    table = Table(title="best by generation (m travelled in +x)")
    for col in (
        "gen",
        "best",
        "mean",
        "median",
        "worst",
        "best index",
        "eval s",
        "host s",
    ):
        table.add_column(col, justify="right")
    for g in store.generations(info.run_id):
        table.add_row(
            str(g.gen),
            f"{g.best:.4f}",
            f"{g.mean:.4f}",
            f"{g.median:.4f}",
            f"{g.worst:.4f}",
            str(g.best_index),
            f"{g.eval_seconds:.2f}",
            f"{g.host_seconds:.3f}",
        )
    return table


def _strategy(exp) -> str:
    """The run's strategy and its numbers, and its budget if it has one."""
    budget = "" if exp.evaluations is None else f", budget {exp.evaluations} stickles"
    if exp.strategy == "cma-es":
        o = exp.cma_es
        return f"CMA-ES: population {o.population}, sigma0 {o.sigma0:g}{budget}"
    if exp.strategy == "openai-es":
        o = exp.openai_es
        return (
            f"OpenAI-ES: population {o.population}, sigma {o.sigma:g}, "
            f"{o.optimizer} learning rate {o.learning_rate:g}{budget}"
        )
    ga = exp.ga
    return (
        f"population {ga.initial_population} then {ga.children}, top {ga.top_k}, "
        f"mutation {ga.mutation:g}, diversity {ga.diversity:g}, elite {ga.elite}"
        f"{budget}"
    )


def show_run(
    path: str | Path, run_id: str | None = None, console: Console | None = None
) -> None:
    """Print a run's configuration, status and generations; for a file with
    several runs and no run_id, a table of its runs."""
    console = console or Console()
    with open_store(path) as store:
        runs = store.runs()
        if run_id is None and len(runs) != 1:
            console.print(_runs_table(store, runs))
            return
        info = store.run(run_id)
        setup = Setup.from_json(info.config, f"{store.path}: run {info.run_id}")
        exp = setup.experiment
        n = len(store.generations(info.run_id))
        console.print(
            f"[bold]{info.name}[/bold]  run {info.run_id}  "
            f"status {info.status}  ({n} of {exp.total_generations} "
            f"generations)",
            soft_wrap=True,
        )
        console.print(
            f"body {setup.body.name}, world {setup.world.name} "
            f"({setup.world.frames} frames), NS={exp.controller.ns}, "
            f"seed {exp.seed}, {_strategy(exp)}",
            soft_wrap=True,
        )
        console.print(
            f"engine {info.engine} ({info.precision}) on {info.host}; "
            f"eval {info.kernel_seconds:.2f} s, host "
            f"{info.host_seconds:.2f} s; created {info.created}, "
            f"updated {info.updated}",
            soft_wrap=True,
        )
        if n:
            console.print(_generations_table(store, info))
            gen, index, best, _ = store.best(info.run_id)
            console.print(
                f"best {best:.4f} m: generation {gen}, stickle {index}", soft_wrap=True
            )
