"""One colour per value of a figure's line axis (matplotlib's tab10, then
tab20's lighter shades), the same in every panel and figure of a report."""

from matplotlib import colormaps

# matplotlib's stubs give the registry's maps as Colormap, which has no .colors;
# tab10 and tab20 are ListedColormaps, whose .colors are their RGB tuples
_TAB10: list = list(colormaps["tab10"].colors)  # type: ignore[attr-defined]
_TAB20: list = list(colormaps["tab20"].colors)  # type: ignore[attr-defined]
_COLOURS = _TAB10 + _TAB20[1::2]


def colour(i: int) -> tuple[float, float, float]:
    """The colour of the i-th value (repeats after 20)."""
    return _COLOURS[i % len(_COLOURS)]
