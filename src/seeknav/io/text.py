"""Reading a text input file with the one-line error a user can act on."""

from __future__ import annotations

from pathlib import Path

from seeknav.errors import BadInput

__all__ = ["read_text"]


def read_text(path: str | Path, *, error: type[BadInput] = BadInput) -> str:
    """The whole UTF-8 text of ``path``; ``error`` (a :class:`~seeknav.errors.BadInput`) naming the
    file and saying why when it cannot be read.

    Examples
    --------
    >>> read_text("no/such/file.yaml")
    Traceback (most recent call last):
    ...
    seeknav.errors.BadInput: no/such/file.yaml: no such file
    """
    try:
        return Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        why = "no such file"
    except IsADirectoryError:
        why = "a folder, not a file"
    except PermissionError:
        why = "permission denied"
    except UnicodeDecodeError:
        why = "not a text file (bytes that are not UTF-8)"
    except OSError as exc:
        why = f"cannot read: {exc.strerror or exc.__class__.__name__}"
    raise error(why, source=path) from None
