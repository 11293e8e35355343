"""The code blocks of the README and the docs pages, with their directives.

A fenced block may be preceded by HTML comments (invisible on the page):

    <!-- skip: WHY -->            not run (a cluster on other hosts, minutes of
                                  timing); WHY is required
    <!-- replace: OLD => NEW -->  run with OLD replaced by NEW (small sizes)
    <!-- file: NAME -->           a toml or python block written to NAME for
                                  the blocks after it (a python block runs too)

`sh` and `python` blocks run, in page order, in one folder per page; `toml`
blocks are parsed (and written where a `file` directive names them).
"""

import re
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RUN = ("sh", "python")
DIRECTIVE = re.compile(r"<!--\s*(skip|replace|file):\s*(.*?)\s*-->")


@dataclass
class Block:
    """One fenced block of a page."""

    page: Path
    line: int  # of the opening fence, 1-based
    lang: str
    text: str
    skip: str | None = None
    replace: list[tuple[str, str]] = field(default_factory=list)
    file: str | None = None

    def code(self) -> str:
        """The text to run, the replacements made."""
        text = self.text
        for old, new in self.replace:
            if old not in text:
                raise ValueError(f"{self.where}: replace {old!r}: not in the block")
            text = text.replace(old, new)
        return text

    @property
    def where(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"


def pages() -> list[Path]:
    """The README and every page of the docs site."""
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def blocks(page: Path) -> list[Block]:
    """The page's fenced blocks with the directives just above each."""
    out: list[Block] = []
    pending: list[tuple[str, str]] = []
    lines = page.read_text().splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        found = DIRECTIVE.fullmatch(line.strip())
        if found:
            pending.append((found[1], found[2]))
        elif line.startswith("```"):
            lang = line[3:].strip().split(" ")[0]
            end = next(
                j for j in range(i + 1, len(lines)) if lines[j].startswith("```")
            )
            block = Block(page, i + 1, lang, "\n".join(lines[i + 1 : end]) + "\n")
            for kind, value in pending:
                if kind == "skip":
                    block.skip = value or None
                elif kind == "file":
                    block.file = value
                else:
                    old, sep, new = value.partition("=>")
                    if not sep or not old.strip():
                        raise ValueError(f"{block.where}: replace needs OLD => NEW")
                    block.replace.append((old.strip(), new.strip()))
            out.append(block)
            pending = []
            i = end
        elif line.strip():
            pending = []
        i += 1
    return out
