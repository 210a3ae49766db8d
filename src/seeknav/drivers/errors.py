"""The failures of the laser drivers: protocol errors, time-outs and a device that went away.

All derive from :class:`DriverError`, itself a :class:`~seeknav.errors.SeeknavError`, so the
CLI reports each as one line with exit code 1.
"""

from __future__ import annotations

from seeknav.errors import SeeknavError

__all__ = [
    "DriverError",
    "ScipError",
    "ScipStatusError",
    "ChecksumError",
    "MalformedResponse",
    "DeviceTimeout",
    "DeviceGone",
]


class DriverError(SeeknavError):
    """Root of every error a device driver raises."""


class ScipError(DriverError):
    """A SCIP 2.0 exchange that failed at the protocol level (bad bytes, bad status)."""


class ScipStatusError(ScipError):
    """The sensor answered a command with an error status.

    Parameters
    ----------
    command
        The command's two-letter name (``GD``, ``MD``, ``BM``...).
    status
        The two-character status the sensor gave (``"10"``, ``"0E"``...).
    meaning
        What the status means for that command (from the SCIP 2.0 specification).
    """

    def __init__(self, command: str, status: str, meaning: str) -> None:
        self.command = command
        self.status = status
        self.meaning = meaning
        super().__init__(f"{command} failed with status {status!r}: {meaning}")


class ChecksumError(ScipError):
    """A status, time-stamp or data line whose check character does not match its bytes."""


class MalformedResponse(ScipError):
    """A response that does not have the SCIP 2.0 shape (missing lines, wrong lengths, bad characters)."""


class DeviceTimeout(DriverError, TimeoutError):
    """The device did not answer (or stopped streaming) within the time-out."""


class DeviceGone(DriverError, ConnectionError):
    """The device cannot be opened or disappeared (unplugged, its port closed)."""
