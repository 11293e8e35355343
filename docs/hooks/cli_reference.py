"""The site's command-line reference, generated from the command line itself.

A page holding `<!-- cli-reference -->` gets, in its place, the `--help` of
every `stickles` command (a group's commands too), in the order `stickles
--help` lists them, as the command line prints it at 88 columns.
"""

import contextlib
import io
import os

import typer

from stickles.cli import app, main

MARKER = "<!-- cli-reference -->"
WIDTH = "88"


def help_text(words: list[str]) -> str:
    """What `stickles WORDS --help` prints."""
    out = io.StringIO()
    os.environ["COLUMNS"] = WIDTH
    with contextlib.redirect_stdout(out), contextlib.suppress(SystemExit):
        main([*words, "--help"])
    return "\n".join(line.rstrip() for line in out.getvalue().strip("\n").splitlines())


def command_paths(command=None, words: tuple[str, ...] = ()) -> list[list[str]]:
    """Every command's words (`[]` for `stickles` itself, `["sweep", "run"]`)."""
    command = command or typer.main.get_command(app)
    paths = [list(words)]
    for name, sub in getattr(command, "commands", {}).items():
        paths += command_paths(sub, (*words, name))
    return paths


def cli_markdown() -> str:
    """The reference of every `stickles` command, as Markdown."""
    parts = []
    for words in command_paths():
        parts += [f"## `{' '.join(['stickles', *words])}`", "", "```text",
                  help_text(words), "```", ""]  # fmt: skip
    return "\n".join(parts)


def on_page_markdown(markdown: str, **_) -> str:
    """The mkdocs hook: the marker replaced by the reference."""
    return markdown.replace(MARKER, cli_markdown()) if MARKER in markdown else markdown
