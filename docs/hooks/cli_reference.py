"""The site's command-line reference, generated from the command line itself.

A page holding `<!-- cli-reference -->` gets, in its place, every `stickles`
command (a group's commands too), in the order `stickles --help` lists them,
as Markdown: a heading, the usage line, the help's paragraphs, and a list of
the arguments and options with their help, choices and defaults (the words
`stickles COMMAND --help` prints, laid out for the page, not its terminal).
"""

import typer

from stickles.cli import app

try:  # typer >= 0.22 carries its own copy of click
    from typer._click import Context
except ImportError:
    from click import Context  # type: ignore[assignment]

MARKER = "<!-- cli-reference -->"


def command_paths(command=None, words: tuple[str, ...] = ()) -> list[tuple]:
    """Every command with its words (`()` for `stickles` itself, `("sweep",
    "run")`), depth first in the order the help lists them."""
    command = command or typer.main.get_command(app)
    paths = [(words, command)]
    for name, sub in getattr(command, "commands", {}).items():
        paths += command_paths(sub, (*words, name))
    return paths


def _item(names: str, text: str) -> str:
    """One list item: the option's names in code, its help after a dash."""
    return f"- `{names}`" + (f": {' '.join(text.split())}" if text else "")


def command_markdown(words: tuple[str, ...], command) -> list[str]:
    """One command's section, as Markdown lines."""
    path = " ".join(["stickles", *words])
    ctx = Context(command, info_name=path)
    usage = " ".join([path, *command.collect_usage_pieces(ctx)])
    lines = [f"## `{path}`", "", "```text", usage, "```", ""]
    for paragraph in (command.help or "").split("\n\n"):
        lines += [" ".join(paragraph.split()), ""]
    records = {"argument": [], "option": []}
    for param in command.get_params(ctx):
        record = param.get_help_record(ctx)
        if record is not None:
            records[param.param_type_name].append(_item(*record))
    for kind, title in (("argument", "Arguments"), ("option", "Options")):
        if records[kind]:
            lines += [f"**{title}**", "", *records[kind], ""]
    subcommands = getattr(command, "commands", {})
    if subcommands:
        lines += ["**Commands**", ""]
        lines += [
            f"- [`{name}`](#{'-'.join(['stickles', *words, name])}): "
            f"{sub.get_short_help_str(limit=200)}"
            for name, sub in subcommands.items()
        ]
        lines.append("")
    return lines


def cli_markdown() -> str:
    """The reference of every `stickles` command, as Markdown."""
    return "\n".join(
        line
        for words, command in command_paths()
        for line in command_markdown(words, command)
    )


def on_page_markdown(markdown: str, **_) -> str:
    """The mkdocs hook: the marker replaced by the reference."""
    return markdown.replace(MARKER, cli_markdown()) if MARKER in markdown else markdown
