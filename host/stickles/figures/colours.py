"""One colour per value of a figure's line axis (matplotlib's tab10, then
tab20's lighter shades), the same in every panel and figure of a report."""

from matplotlib import colormaps

_COLOURS = list(colormaps["tab10"].colors) + list(colormaps["tab20"].colors[1::2])


def colour(i: int) -> tuple[float, float, float]:
    """The colour of the i-th value (repeats after 20)."""
    return _COLOURS[i % len(_COLOURS)]
