"""Package data: the textures that the shipped scenarios use (see ``textures/ORIGIN.md``)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["texture_path", "texture_names"]


def texture_names() -> list[str]:
    """The file names of the shipped textures."""
    folder = resources.files(__package__).joinpath("textures")
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".png"))


def texture_path(name: str) -> Path:
    """The path of a shipped texture by file name (``box.png``)."""
    path = Path(str(resources.files(__package__).joinpath("textures", name)))
    if not path.is_file():
        raise FileNotFoundError(f"no shipped texture named {name!r}; shipped: {', '.join(texture_names())}")
    return path
