"""The exception tree of seeknav.

Every error seeknav raises on purpose derives from :class:`SeeknavError`, so a caller can
catch the whole family in one place, and the CLI turns each into a one-line message with
exit code 2 (bad input) or 1 (a run that could not finish).
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["SeeknavError", "BadInput", "ConfigError"]


class SeeknavError(Exception):
    """Root of every error seeknav raises on purpose."""


class BadInput(SeeknavError, ValueError):
    """Input that cannot be used: a malformed file, a wrong-typed field, an empty image.

    Parameters
    ----------
    message
        What is wrong, in a few words.
    source
        The file (or stream) the input came from, when there is one.
    line
        1-based line number inside ``source``, when known.
    field
        The field (dotted path such as ``world.walls[3].start``) that is wrong, when known.
    """

    def __init__(
        self,
        message: str,
        *,
        source: str | Path | None = None,
        line: int | None = None,
        field: str | None = None,
    ) -> None:
        self.message = message
        self.source = None if source is None else str(source)
        self.line = line
        self.field = field
        super().__init__(self.one_line())

    def one_line(self) -> str:
        """The error as one line: ``file:line: field: message``."""
        where = ""
        if self.source is not None:
            where = self.source
            if self.line is not None:
                where += f":{self.line}"
            where += ": "
        what = f"{self.field}: " if self.field else ""
        return " ".join(f"{where}{what}{self.message}".splitlines())


class ConfigError(BadInput):
    """A configuration or scenario file that is malformed or names an unknown thing."""
