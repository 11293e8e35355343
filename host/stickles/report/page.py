"""The sweep report's index.html: one self-contained page (no network, no
script; the figures inlined as PNG data URIs) with the claims' verdicts, the
figures and the tables side by side, and links to the CSV files beside it.
"""

import base64
import html
from dataclasses import dataclass
from pathlib import Path

from ..grid import Grid
from ..outputs import atomic

CSS = """
body { font: 14px/1.45 system-ui, sans-serif; margin: 1.5em auto; max-width: 1400px;
       padding: 0 1em; color: #1b1b1b; background: #fff; }
h1 { font-size: 1.5em; margin-bottom: 0.2em; } h2 { margin-top: 1.6em; }
.lead { color: #444; } figure { margin: 1em 0; } figure img { max-width: 100%; }
figcaption { color: #555; font-size: 0.92em; }
table { border-collapse: collapse; margin: 0.6em 1.5em 0.6em 0; font-size: 0.92em; }
th, td { border-bottom: 1px solid #ddd; padding: 0.2em 0.6em; text-align: right;
         white-space: nowrap; }
th { background: #f2f2f2; } th.key { text-align: left; }
td:first-child, th:first-child { text-align: left; }
td.mark { font-weight: bold; background: #e3f0ff; }
caption { text-align: left; font-weight: 600; padding: 0.3em 0; }
.grids { display: flex; flex-wrap: wrap; align-items: flex-start; }
.note { color: #555; font-size: 0.88em; }
.v-reproduced { background: #d8f3dc; } .v-refuted { background: #ffd6d6; }
.v-inconclusive { background: #fff3c4; } .v-not { background: #eee; color: #666; }
td.key { text-align: left; }
td.text { text-align: left; white-space: normal; min-width: 7em; max-width: 24em; }
.grids > div { max-width: 100%; overflow-x: auto; }
"""


@dataclass(frozen=True)
class Section:
    """A heading, a paragraph, figures (PNG path, caption) and tables."""

    heading: str
    text: str = ""
    figures: tuple[tuple[Path, str], ...] = ()
    grids: tuple[Grid, ...] = ()


def _img(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<img src="data:image/png;base64,{data}" alt="{html.escape(path.name)}">'


def _verdict_class(text: str) -> str:
    word = text.split(" ")[0]
    return (
        f"v-{word}"
        if word in ("reproduced", "refuted", "inconclusive")
        else ("v-not" if text == "not in this sweep" else "")
    )


def grid_html(grid: Grid) -> str:
    """A Grid as an HTML table (the marked cells highlighted; a verdict cell
    coloured by its verdict)."""
    head = "".join(
        f'<th class="key">{html.escape(c.name)}</th>'
        if c.key
        else f"<th>{html.escape(c.name)}</th>"
        for c in grid.columns
    )
    body = []
    for i, row in enumerate(grid.rows):
        cells = []
        for j, (column, text) in enumerate(zip(grid.columns, row, strict=True)):
            classes = []
            if (i, j) in grid.marked:
                classes.append("mark")
            if column.name == "verdict":
                classes.append(_verdict_class(text))
            if column.wrap:
                classes.append("text")
            elif column.key:
                classes.append("key")
            attr = (
                f' class="{" ".join(c for c in classes if c)}"' if any(classes) else ""
            )
            cells.append(f"<td{attr}>{html.escape(text)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    note = f'<p class="note">{html.escape(grid.note)}</p>' if grid.note else ""
    return (
        f"<div><table><caption>{html.escape(grid.title)}</caption>"
        f"<thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"
        f"{note}</div>"
    )


def write_page(
    path: Path, title: str, lead: str, sections: list[Section], files: list[Path]
) -> Path:
    """Write index.html; `files` are linked by name (they lie beside it)."""
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(title)}</title><style>{CSS}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        f'<p class="lead">{html.escape(lead)}</p>',
    ]
    for s in sections:
        parts.append(f"<section><h2>{html.escape(s.heading)}</h2>")
        if s.text:
            parts.append(f"<p>{html.escape(s.text)}</p>")
        for fig, caption in s.figures:
            parts.append(
                f"<figure>{_img(fig)}<figcaption>{html.escape(caption)}"
                "</figcaption></figure>"
            )
        if s.grids:
            parts.append('<div class="grids">')
            parts.extend(grid_html(g) for g in s.grids)
            parts.append("</div>")
        parts.append("</section>")
    links = " · ".join(
        f'<a href="{html.escape(f.name)}">{html.escape(f.name)}</a>' for f in files
    )
    parts.append(f"<section><h2>Files</h2><p>{links}</p></section></body></html>")
    with atomic(path) as tmp:
        tmp.write_text("\n".join(parts), encoding="utf-8")
    return path
