"""Where the data that seeknav does not ship lives: ``SEEKNAV_DATA``.

Tests and benchmarks read real logs and images from the shared data folder. Its location is
the ``SEEKNAV_DATA`` environment variable, defaulting to ``../shared/data`` next to the
checkout (found from the current directory or from this package's source tree).
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["data_root", "data_path"]


def data_root() -> Path | None:
    """The shared data folder, or ``None`` when it cannot be found."""
    env = os.environ.get("SEEKNAV_DATA")
    if env:
        path = Path(env).expanduser()
        return path if path.is_dir() else None
    here = Path(__file__).resolve()
    for base in (Path.cwd(), *Path.cwd().parents, *here.parents):
        candidate = base.parent / "shared" / "data"
        if candidate.is_dir():
            return candidate
        candidate = base / "shared" / "data"
        if candidate.is_dir():
            return candidate
    return None


def data_path(*parts: str) -> Path:
    """A path inside the shared data folder; raises ``FileNotFoundError`` when it is missing."""
    root = data_root()
    if root is None:
        raise FileNotFoundError(
            "the shared data folder was not found: set SEEKNAV_DATA to the folder holding PROVENANCE.md"
        )
    path = root.joinpath(*parts)
    if not path.exists():
        raise FileNotFoundError(f"{path}: not in the shared data folder")
    return path
