"""Where the shipped configs and kernels live, in a wheel or in a checkout."""

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def _data_dir(name: str) -> Path:
    inside = _PACKAGE / name
    if inside.is_dir():
        return inside
    return _PACKAGE.parents[1] / name


def configs_dir() -> Path:
    """The folder with `bodies/`, `worlds/`, `experiments/` and `sweeps/`."""
    return _data_dir("configs")


def kernels_dir() -> Path:
    """The folder with the OpenCL sources (also the kernel include path)."""
    return _data_dir("kernels")


def shipped_names(kind: str) -> list[str]:
    """The names of the shipped configs of `kind` (a sub-folder of `configs/`:
    `"bodies"`, `"worlds"`, `"experiments"`, `"sweeps"`, `"claims"`), sorted."""
    return sorted(p.stem for p in (configs_dir() / kind).glob("*.toml"))


def resolve_named(kind: str, name_or_path: str | Path) -> Path:
    """A shipped config by name (`"stickle"`) or a file path (`"my.toml"`).

    kind: the sub-folder of `configs/` (`"bodies"`, `"worlds"`, ...).
    """
    from .errors import StickleError

    text = str(name_or_path)
    path = Path(text)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise StickleError(f"{text}: no such file")
        return path
    shipped = configs_dir() / kind / f"{text}.toml"
    if shipped.is_file():
        return shipped
    known = shipped_names(kind)
    label = {"bodies": "body"}.get(kind, kind.rstrip("s"))
    raise StickleError(
        f"unknown {label} {text!r}: give a .toml file or one of {', '.join(known)}"
    )
