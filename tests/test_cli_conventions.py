"""The command line's conventions: enum options, --set, config show, -q/-v,
sweep run --dry-run, and the order and length of the command summaries."""

import logging
import tomllib

import pytest
import typer
from helpers import one_error, run_cli

from stickles.cli import app, config_text
from stickles.config import Experiment, Setup, load_experiment
from stickles.engines import ENGINES
from stickles.engines.opencl import select_device
from stickles.labels import TABLES
from stickles.resources import shipped_names
from stickles.results.store import Store
from stickles.strategies.registry import STRATEGIES, describe
from stickles.sweep.calibrate import Pace, calibrate
from stickles.sweep.driver import run_sweep
from stickles.sweep.plan import plan_lines, plan_sweep
from stickles.sweep.spec import load_sweep
from stickles.tomlio import build, dumps, parse_assignments, to_table
from stickles.verbosity import console


def test_every_registered_name_is_a_choice_of_the_command_line(capsys):
    """Each strategy and engine of the registries is accepted by `--strategy`
    and `--engine` (the options parse: the error is --resume's), an unknown
    name is refused listing the registries' names, and `show` describes each
    strategy in a line of its own."""
    resumed = "--resume continues a run with its stored configuration"
    for option, names in (("--strategy", STRATEGIES), ("--engine", ENGINES)):
        for name in names:
            code, _, err = run_cli(capsys, "evolve", option, name, "--resume", "x")
            one_error(code, err, resumed)
        code, _, err = run_cli(capsys, "evolve", option, "nelder-mead")
        one_error(code, err, "'nelder-mead' is not one of", *map(repr, names))
    for precision in ("float32", "float64"):
        code, _, err = run_cli(capsys, "verify", "--precision", precision, "--n", "0")
        one_error(code, err, "--n must be at least 1")
    lines = {describe(Experiment(strategy=name)) for name in STRATEGIES}
    assert len(lines) == len(STRATEGIES) and not any("\n" in t for t in lines)
    assert describe(Experiment(strategy="cma-es")).startswith("CMA-ES: population 32")


def test_evolve_help_lists_the_allowed_values(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "160")  # the choices unwrapped
    code, out, _ = run_cli(capsys, "evolve", "--help")
    assert code == 0
    flat = " ".join(out.split())
    for values in ("opencl|numpy", "paper|cma-es|openai-es", "float32|float64"):
        assert values in flat
    assert "--set" in out


def test_commands_have_one_line_summaries_evolve_first_worker_late(capsys):
    group = typer.main.get_command(app)
    names = list(group.commands)
    assert names[0] == "evolve" and names.index("worker") > len(names) // 2
    for name, command in group.commands.items():
        summary = (command.help or "").split("\n\n")[0]
        assert "\n" not in summary and 0 < len(summary) <= 56, (name, summary)
    code, out, _ = run_cli(capsys, "--help")
    assert code == 0 and "--install-completion" in out and "--quiet" in out


@pytest.mark.parametrize(
    "items, want",
    [
        (["ga.mutation=0.2"], {"ga.mutation": 0.2}),
        (["world=torso-locked"], {"world": "torso-locked"}),
        (["controller.ns=4", "seed=7"], {"controller.ns": 4, "seed": 7}),
        (['precision="float32"'], {"precision": "float32"}),
    ],
)
def test_assignments_read_values_as_toml(items, want):
    assert parse_assignments(items, "--set") == want


def test_config_show_round_trips_through_a_file(tmp_path):
    text = config_text(
        "paper", ["ga.mutation=0.25", "cma_es.sigma0=0.3", "world=torso-locked"]
    )
    table = tomllib.loads(text)
    assert table["ga"]["mutation"] == 0.25 and table["world"] == "torso-locked"
    path = tmp_path / "shown.toml"
    path.write_text(text)
    again = load_experiment(str(path)).experiment
    assert again == build(Experiment, table, "shown")
    assert again.cma_es.sigma0 == 0.3 and again.precision == "float32"


def test_dumps_leaves_none_out_and_reads_back():
    exp = Experiment()
    table = tomllib.loads(dumps(to_table(exp)))
    assert "evaluations" not in table and "precision" not in table
    assert build(Experiment, table, "x") == exp


def test_config_show_prints_toml_and_errors_in_one_line(capsys):
    code, out, _ = run_cli(capsys, "config", "show", "--set", "controller.ns=15")
    assert code == 0 and tomllib.loads(out)["controller"]["ns"] == 15
    code, _, err = run_cli(capsys, "config", "show", "--set", "controller.ns=0")
    one_error(code, err, "command line", "key 'ns'", ">= 1")


def test_evolve_set_reaches_the_run(tmp_path, capsys, small):
    out = tmp_path / "run"
    code, _, err = run_cli(
        capsys,
        "evolve",
        "--config",
        small,
        "--out",
        out,
        "--generations",
        1,
        "--set",
        "ga.mutation=0.4",
        "--set",
        "controller.ns=2",
    )
    assert code == 0, err
    with Store(out / "run.db", create=False, readonly=True) as store:
        (run,) = store.runs()
    exp = Setup.from_json(run.config).experiment
    assert exp.ga.mutation == 0.4 and exp.controller.ns == 2


def test_quiet_prints_errors_only_and_verbose_logs(tmp_path, capsys, small):
    code, out, err = run_cli(
        capsys,
        "-q",
        "evolve",
        "--config",
        small,
        "--out",
        tmp_path / "a",
        "--generations",
        1,
    )
    assert code == 0 and out == "" and err == ""
    code, _, err = run_cli(
        capsys,
        "-v",
        "evolve",
        "--config",
        small,
        "--out",
        tmp_path / "b",
        "--generations",
        1,
    )
    assert code == 0 and "engine numpy (float64)" in err
    assert logging.getLogger("stickles").level == logging.INFO
    code, _, err = run_cli(capsys, "-q", "config", "show", "--set", "seed=-1")
    one_error(code, err, "key 'seed'")
    run_cli(capsys, "config", "show")
    assert not console().quiet


def test_quiet_and_verbose_after_the_command_name(tmp_path, capsys, small):
    """`stickles evolve -q` as `stickles -q evolve`, on every command; a
    command's own defaults keep what the group's -q set; "1 generation"."""
    args = ["--config", small, "--generations", 1]
    code, out, err = run_cli(capsys, "evolve", *args, "--out", tmp_path / "a", "-q")
    assert code == 0 and out == "" and err == ""
    code, out, _ = run_cli(capsys, "evolve", *args, "--out", tmp_path / "b")
    assert code == 0 and ", 1 generation on numpy" in out
    code, _, err = run_cli(capsys, "evolve", *args, "--out", tmp_path / "c", "-v")
    assert code == 0 and "engine numpy (float64)" in err
    code, _, err = run_cli(capsys, "config", "show", "-q", "-v")
    one_error(code, err, "--quiet and --verbose contradict each other")
    code, out, _ = run_cli(capsys, "-q", "config", "show")
    assert code == 0 and out == ""
    code, out, _ = run_cli(capsys, "config", "show")
    assert code == 0 and out
    for path, command in _commands(typer.main.get_command(app)):
        if not hasattr(command, "commands"):
            names = {o for p in command.params for o in p.opts}
            assert {"-q", "--quiet", "-v", "--verbose"} <= names, path


def _commands(group, words=()):
    for name, sub in group.commands.items():
        yield (*words, name), sub
        if hasattr(sub, "commands"):
            yield from _commands(sub, (*words, name))


def _completions(words: list[str], option: str, typed: str) -> list[str]:
    """What the shell is offered for `stickles WORDS option TYPED`."""
    command = typer.main.get_command(app)
    for word in words:
        command = command.commands[word]
    ctx = command.make_context(words[-1], [], resilient_parsing=True)
    param = next(p for p in command.params if option in (*p.opts, p.name))
    return [c.value for c in param.shell_complete(ctx, typed)]


def test_the_shipped_names_and_fixed_values_show_and_complete(capsys):
    """--table, --x and the shipped sweep, world, body, experiment and
    claims names: the help lists them and the shell completes them."""
    assert _completions(["export"], "--table", "ge") == ["generations"]
    assert _completions(["export"], "--table", "") == list(TABLES)
    assert _completions(["plot"], "--x", "ev") == ["evaluations"]
    assert _completions(["evolve"], "--world", "torso-locked-t") == [
        "torso-locked-torque"
    ]
    assert _completions(["evolve"], "--body", "") == shipped_names("bodies")
    assert "stickle" in shipped_names("bodies")
    assert _completions(["evolve"], "--config", "p") == ["paper"]
    assert _completions(["sweep", "run"], "file", "speed") == ["speed-ablation"]
    assert _completions(["sweep", "report"], "--claims", "") == ["paper"]
    for words, needles in (
        (["export"], ["runs, generations or cells"]),
        (["plot"], ["generation or evaluations"]),
        (["evolve"], shipped_names("worlds") + shipped_names("bodies")),
        (["sweep", "run"], shipped_names("sweeps")),
    ):
        code, out, _ = run_cli(capsys, *words, "--help")
        flat = "".join(out.split())  # wrapped lines may break at a hyphen
        assert code == 0, words
        assert all("".join(n.split()) in flat for n in needles), (words, needles)


def test_help_fits_80_columns_without_type_words_on_flags(capsys, monkeypatch):
    """Plain help, no boxes: `evolve --help` at 80 columns is under 50 lines,
    no flag shows a `<bool>`, and `--host` says that another address needs
    --allow-remote."""
    monkeypatch.setenv("COLUMNS", "80")
    code, out, _ = run_cli(capsys, "evolve", "--help")
    assert code == 0 and len(out.splitlines()) < 50
    assert "<bool>" not in out and "--set KEY=VALUE" in out
    assert max(map(len, out.splitlines())) <= 80
    assert not set(out) & {"\u2502", "\u256d", "\u2500"}
    code, out, _ = run_cli(capsys, "sweep", "serve", "--help")
    flat = " ".join(out.split())
    assert "any other address needs --allow-remote" in flat


def test_a_mistyped_set_key_is_answered_with_the_nearest(capsys):
    code, _, err = run_cli(capsys, "config", "show", "--set", "ga.mutaton=0.2")
    one_error(code, err, "unknown key 'ga.mutaton' (did you mean 'ga.mutation'?)")
    assert "ga.top_k" not in err
    code, _, err = run_cli(capsys, "config", "show", "--set", "zzz=1")
    one_error(code, err, "unknown key 'zzz' (known: body, world,", "ga.top_k")


def test_dry_run_lists_cells_and_writes_nothing(tmp_path, capsys):
    db = tmp_path / "smoke.db"
    code, out, _ = run_cli(capsys, "sweep", "run", "smoke", "--db", db, "--dry-run")
    assert code == 0 and not db.exists()
    sweep = load_sweep("smoke")
    cells = {
        c for p in sweep.runs for c in [",".join(f"{k}={v}" for k, v in p.cell.items())]
    }
    for cell in cells:
        assert f"  {cell}: 2 runs x 3 generations x 30 frames" in out
    assert "8 runs (0 done, 8 to run) in 1 shard" in out


def test_the_plan_counts_the_work_and_then_uses_the_measured_pace(tmp_path):
    sweep = load_sweep("smoke")
    db = tmp_path / "smoke.db"
    asked = []

    def measure(plan, batch, device):
        asked.append((plan.run_id, batch, device))
        return Pace(1e5, 2.0, batch, "a device")

    plan = plan_sweep(sweep, db, device="pocl", measure=measure)
    exp = sweep.runs[0].setup.experiment
    per_run = (exp.ga.initial_population + exp.ga.children * 2) * 30
    assert plan.stickle_frames == 8 * per_run
    # one launch of the shard's 8 runs of 18 children; two NS: one more build
    assert asked == [(sweep.runs[0].run_id, 8 * exp.ga.children, "pocl")]
    assert plan.seconds == pytest.approx(8 * per_run / 1e5 + 2.0)
    assert (
        "measured on a device: 0.1 M stickle-frames/s at batch 144"
        in (plan_lines(sweep, plan)[-1])
    )
    assert plan.shards == 1 and len(plan.cells) == 4
    run_sweep(sweep, db, shard_runs=4, console=console())
    after = plan_sweep(sweep, db, measure=measure)
    assert after.done == 8 and after.stickle_frames == 0 and after.seconds == 0
    assert len(asked) == 1  # a finished run's pace, not a calibration
    assert "from " + str(db) in plan_lines(sweep, after)[-1]


def test_every_command_that_runs_the_engine_takes_one_device_option():
    """`--device` means one thing wherever the engine runs: each such command
    takes it, with the one help text (cliopts.Device)."""
    from stickles.cliopts import Device

    wording = Device.__metadata__[0].help
    root = typer.main.get_command(app)
    runs_engine = [
        ("evolve",),
        ("replay",),
        ("record",),
        ("verify",),
        ("compare-strategies",),
        ("sweep", "run"),
        ("sweep", "report"),
        ("worker",),
    ]
    for path in runs_engine:
        command = root
        for name in path:
            command = command.commands[name]
        helps = {p.help for p in command.params if "--device" in p.opts}
        assert helps == {wording}, path


def test_a_calibration_times_one_launch_of_the_first_runs_genomes():
    run = load_sweep("smoke").runs[0]
    pace = calibrate(run, 64)
    assert pace.batch == 64 and pace.rate > 0 and pace.build_seconds >= 0
    assert pace.device == select_device(None).name.strip()
