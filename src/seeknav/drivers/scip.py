"""The SCIP 2.0 protocol of Hokuyo's URG laser scanners, as pure functions (no I/O).

Everything here turns bytes into values and values into bytes; the serial port lives in
:mod:`seeknav.drivers.urg` and the pseudo-terminal emulator in :mod:`seeknav.drivers.emulator`.
Both use the same functions, so the emulator and the driver cannot drift apart.

The wire format (Hokuyo, *URG Series Communication Protocol Specification, SCIP 2.0*):

* **Command**: a two-letter symbol, its parameters, an optional tag of at most 16 characters
  after a ``;``, and a line feed: ``GD0044072501\\n``, ``MD0044072501000;scan\\n``.
* **Response**: the echo of the command (symbol, parameters and tag), then a status line of
  two characters and their check character, then (for some commands) a time-stamp line and
  data lines, then an empty line::

      MD0044072501000\\n       echo (the MD/MS echo counts the remaining scans down)
      99b\\n                   status "99" + check character
      0Dh2Y\\n                 time-stamp: 4-character encoding (24-bit ms) + check character
      <64 bytes>C\\n           data block: at most 64 bytes + check character
      ...
      <last bytes>Z\\n
      \\n                      the empty line that ends every response

  ``VV``, ``PP`` and ``II`` answer with ``KEY:VALUE;S`` lines instead of data blocks, where the
  check character ``S`` covers ``KEY:VALUE`` (not the ``;``).
* **Check character**: the sum of the bytes of the line's payload, its low 6 bits, plus 0x30.
* **Character encoding**: a value is written as 2, 3 or 4 characters of 6 bits each, the most
  significant first, each plus 0x30 (so every data byte lies in ``0x30..0x6F`` and a line
  feed can never occur inside data). Distances use 3 characters (``GD``/``MD``, up to
  262143 mm) or 2 characters (``GS``/``MS``, up to 4095 mm); time-stamps use 4.

Distances below 20 mm are error codes, not distances (:data:`MIN_DISTANCE_MM`).

Examples
--------
>>> encode_value(1234, 2), encode_value(5432, 3)
(b'CB', b'1Dh')
>>> checksum(b"00") == ord("P")
True
>>> multi_distance_command(start=44, end=725).encode()
b'MD0044072501000\\n'
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from seeknav.drivers.errors import ChecksumError, MalformedResponse

__all__ = [
    "LF",
    "BLOCK_SIZE",
    "MIN_DISTANCE_MM",
    "TIMESTAMP_MODULUS",
    "INFO_COMMANDS",
    "checksum",
    "encode_value",
    "decode_value",
    "encode_values",
    "decode_values",
    "Command",
    "scip2_command",
    "version_command",
    "parameters_command",
    "status_command",
    "laser_on_command",
    "laser_off_command",
    "reset_command",
    "distance_command",
    "multi_distance_command",
    "multi_echo",
    "echo_pattern",
    "Response",
    "FrameBuffer",
    "find_response",
    "parse_response",
    "encode_response",
    "data_lines",
    "parse_info",
    "info_lines",
    "DistanceData",
    "expected_readings",
    "decode_distance",
    "encode_distance",
    "status_meaning",
    "is_ok",
    "TimestampUnwrapper",
    "parse_command_lines",
]

LF = b"\n"
BLOCK_SIZE = 64
"""Bytes of encoded data per data line, before its check character."""
MIN_DISTANCE_MM = 20
"""Readings below this (0..19) are error codes of the URG-04LX, not distances."""
TIMESTAMP_MODULUS = 1 << 24
"""The sensor's millisecond time-stamp is 24 bits wide: it wraps after about 4.66 hours."""
INFO_COMMANDS = frozenset({"VV", "PP", "II"})
"""The commands that answer with ``KEY:VALUE;S`` lines."""
MAX_TAG = 16

_OFFSET = 0x30
_MAX_TAG_RE = re.compile(rb"^[\x21-\x3a\x3c-\x7e]{0,16}$")  # printable, no ';' and no space


# --------------------------------------------------------------------------- check character
def checksum(data: bytes) -> int:
    """The SCIP 2.0 check character of ``data``: ``(sum(data) & 0x3F) + 0x30``.

    Parameters
    ----------
    data
        The payload of one status, time-stamp, data or ``KEY:VALUE`` line (without the check
        character, the ``;`` of an information line and the line feed).

    Returns
    -------
    int
        The check character as a byte value in ``0x30..0x6F``.

    Examples
    --------
    >>> chr(checksum(b"00")), chr(checksum(b"99")), chr(checksum(b"DMIN:20"))
    ('P', 'b', '4')
    """
    return (sum(data) & 0x3F) + _OFFSET


# --------------------------------------------------------------------------- character encoding
def encode_value(value: int, width: int) -> bytes:
    """Encode one non-negative integer in ``width`` characters of 6 bits (most significant first).

    Raises
    ------
    ValueError
        ``value`` is negative or needs more than ``6 * width`` bits.
    """
    return encode_values([value], width)


def decode_value(chars: bytes) -> int:
    """Decode one value written in ``len(chars)`` characters of 6 bits.

    Raises
    ------
    MalformedResponse
        A character outside ``0x30..0x6F``.
    """
    return int(decode_values(chars, len(chars))[0])


def encode_values(values: ArrayLike, width: int) -> bytes:
    """Encode ``(N,)`` non-negative integers as ``N * width`` characters.

    Parameters
    ----------
    values
        The integers (millimetres, milliseconds...).
    width
        Characters per value: 2, 3 or 4.

    Raises
    ------
    ValueError
        A value that is negative or does not fit ``6 * width`` bits.
    """
    if width not in (1, 2, 3, 4):
        raise ValueError(f"SCIP encodes values in 1 to 4 characters, not {width}")
    v = np.asarray(values, dtype=np.int64).reshape(-1)
    if v.size and (v.min() < 0 or v.max() >= 1 << (6 * width)):
        raise ValueError(f"values must lie in [0, {1 << (6 * width)}) for {width}-character encoding")
    shifts = 6 * np.arange(width - 1, -1, -1, dtype=np.int64)
    chars = ((v[:, None] >> shifts[None, :]) & 0x3F) + _OFFSET
    return chars.astype(np.uint8).tobytes()


def decode_values(data: bytes, width: int) -> NDArray[np.int64]:
    """Decode ``len(data) // width`` values written in ``width`` characters each.

    Returns
    -------
    ndarray of int64, shape (len(data) // width,)

    Raises
    ------
    MalformedResponse
        ``len(data)`` is not a multiple of ``width``, or a character lies outside ``0x30..0x6F``.
    """
    if width not in (1, 2, 3, 4):
        raise ValueError(f"SCIP encodes values in 1 to 4 characters, not {width}")
    if len(data) % width:
        raise MalformedResponse(f"{len(data)} data bytes are not a whole number of {width}-character values")
    raw = np.frombuffer(data, dtype=np.uint8).astype(np.int64) - _OFFSET
    if raw.size and (raw.min() < 0 or raw.max() > 0x3F):
        raise MalformedResponse("a data byte lies outside the SCIP character range 0x30..0x6F")
    raw = raw.reshape(-1, width)
    out = np.zeros(raw.shape[0], dtype=np.int64)
    for k in range(width):
        out = (out << 6) | raw[:, k]
    return out


# --------------------------------------------------------------------------- commands
@dataclass(frozen=True, slots=True)
class Command:
    """One SCIP 2.0 command: its symbol, its parameters and an optional tag.

    Parameters
    ----------
    name
        The symbol: two letters (``GD``), or ``SCIP2.0`` for the mode switch.
    params
        The parameters as the ASCII digits they are sent as.
    tag
        An optional string (at most 16 printable characters, no ``;``) that the sensor echoes.
    """

    name: str
    params: str = ""
    tag: str | None = None

    def __post_init__(self) -> None:
        if self.tag is not None and not _MAX_TAG_RE.match(self.tag.encode("ascii", "replace")):
            raise ValueError(f"a SCIP tag is at most {MAX_TAG} printable characters without ';', got {self.tag!r}")

    @property
    def echo(self) -> bytes:
        """What the sensor sends back as the first line of its response (without the line feed)."""
        text = self.name + self.params + ("" if self.tag is None else ";" + self.tag)
        return text.encode("ascii")

    def encode(self) -> bytes:
        """The bytes to send: the echo text and a line feed."""
        return self.echo + LF

    @classmethod
    def parse(cls, line: bytes) -> "Command":
        """Split a received command line (without its line end) into symbol, parameters and tag.

        Raises
        ------
        MalformedResponse
            A line that is not ASCII or is shorter than a symbol.
        """
        try:
            text = line.decode("ascii")
        except UnicodeDecodeError as err:
            raise MalformedResponse(f"a command line must be ASCII, got {line!r}") from err
        body, sep, tag = text.partition(";")
        if body.startswith("SCIP"):
            return cls(body, "", tag if sep else None)
        if len(body) < 2:
            raise MalformedResponse(f"a command needs a two-letter symbol, got {line!r}")
        return cls(body[:2], body[2:], tag if sep else None)


def scip2_command() -> Command:
    """``SCIP2.0``: switch a sensor from SCIP 1.1 to SCIP 2.0 (harmless when it is in 2.0)."""
    return Command("SCIP2.0")


def version_command(*, tag: str | None = None) -> Command:
    """``VV``: vendor, product, firmware, protocol and serial number."""
    return Command("VV", tag=tag)


def parameters_command(*, tag: str | None = None) -> Command:
    """``PP``: the model, distance limits (``DMIN``, ``DMAX``), steps (``ARES``, ``AMIN``, ``AMAX``, ``AFRT``) and rpm (``SCAN``)."""
    return Command("PP", tag=tag)


def status_command(*, tag: str | None = None) -> Command:
    """``II``: laser state, motor speed, measuring mode, bit rate, time and sensor status."""
    return Command("II", tag=tag)


def laser_on_command(*, tag: str | None = None) -> Command:
    """``BM``: switch the laser on."""
    return Command("BM", tag=tag)


def laser_off_command(*, tag: str | None = None) -> Command:
    """``QT``: switch the laser off and stop a running ``MD``/``MS``."""
    return Command("QT", tag=tag)


def reset_command(*, tag: str | None = None) -> Command:
    """``RS``: laser off, streaming stopped, motor speed and bit rate back to their defaults."""
    return Command("RS", tag=tag)


def _check_steps(start: int, end: int, cluster: int) -> None:
    if not (0 <= start <= 9999 and 0 <= end <= 9999):
        raise ValueError(f"steps must fit 4 digits, got start={start}, end={end}")
    if end < start:
        raise ValueError(f"the end step ({end}) must not be before the start step ({start})")
    if not 0 <= cluster <= 99:
        raise ValueError(f"the cluster count must fit 2 digits, got {cluster}")


def distance_command(*, start: int, end: int, cluster: int = 1, encoding: int = 3, tag: str | None = None) -> Command:
    """``GD`` (3-character encoding) or ``GS`` (2-character): one scan of steps ``start..end``.

    Parameters
    ----------
    start, end
        First and last step (URG-04LX: 44..725 measure; 0..768 are accepted).
    cluster
        Adjacent steps grouped into one reading (the smallest distance of the group); 0 and 1
        both mean no grouping.
    encoding
        3 (``GD``, up to 262143 mm) or 2 (``GS``, up to 4095 mm).
    """
    _check_steps(start, end, cluster)
    name = {3: "GD", 2: "GS"}.get(encoding)
    if name is None:
        raise ValueError(f"distances are sent in 2 or 3 characters, not {encoding}")
    return Command(name, f"{start:04d}{end:04d}{cluster:02d}", tag)


def multi_distance_command(
    *,
    start: int,
    end: int,
    cluster: int = 1,
    interval: int = 0,
    count: int = 0,
    encoding: int = 3,
    tag: str | None = None,
) -> Command:
    """``MD`` (3-character) or ``MS`` (2-character): a stream of scans.

    Parameters
    ----------
    start, end, cluster, encoding
        As for :func:`distance_command`.
    interval
        Scans skipped between two that are sent (0..9).
    count
        Scans to send (1..99); 0 streams until ``QT``.
    """
    _check_steps(start, end, cluster)
    if not 0 <= interval <= 9:
        raise ValueError(f"the scan interval must be one digit, got {interval}")
    if not 0 <= count <= 99:
        raise ValueError(f"the number of scans must fit 2 digits, got {count}")
    name = {3: "MD", 2: "MS"}.get(encoding)
    if name is None:
        raise ValueError(f"distances are sent in 2 or 3 characters, not {encoding}")
    return Command(name, f"{start:04d}{end:04d}{cluster:02d}{interval:01d}{count:02d}", tag)


def multi_echo(command: Command, remaining: int) -> bytes:
    """The echo of one ``MD``/``MS`` data response: the command with the scans still to come.

    A stream of ``count`` scans echoes ``count - 1``, ..., ``0``; an endless stream (``count``
    0) echoes ``00`` each time.
    """
    if command.name not in ("MD", "MS") or len(command.params) != 13:
        raise ValueError(f"not an MD/MS command: {command!r}")
    return Command(command.name, f"{command.params[:11]}{remaining:02d}", command.tag).echo


def echo_pattern(command: Command) -> re.Pattern[bytes]:
    """A pattern that finds the echo of ``command`` at the start of its response.

    ``MD``/``MS`` data responses are matched with any remaining-scan count.
    """
    if command.name in ("MD", "MS") and len(command.params) == 13:
        head = re.escape((command.name + command.params[:11]).encode("ascii"))
        tail = b"" if command.tag is None else re.escape(b";" + command.tag.encode("ascii"))
        return re.compile(head + rb"\d\d" + tail + b"\n")
    return re.compile(re.escape(command.echo + LF))


# --------------------------------------------------------------------------- responses
@dataclass(frozen=True, slots=True)
class Response:
    """One decoded SCIP 2.0 response.

    Attributes
    ----------
    echo : bytes
        The first line: the command as the sensor understood it.
    status : str
        The status: two characters (one for a SCIP 1.1 answer to ``SCIP2.0``).
    lines : tuple of bytes
        The payload of each further line with its check character (and, for ``VV``/``PP``/``II``,
        its ``;``) verified and removed.
    """

    echo: bytes
    status: str
    lines: tuple[bytes, ...] = ()

    @property
    def command(self) -> str:
        """The command's symbol, taken from the echo (an unprintable byte shows as ``?``, so an
        error message naming a garbage echo stays one line)."""
        text = self.echo.decode("ascii", "replace")
        return "SCIP2.0" if text.startswith("SCIP") else "".join(c if c.isprintable() else "?" for c in text[:2])


def _split_check(line: bytes, *, what: str, info: bool) -> bytes:
    """The payload of a line ending with its check character (``;S`` for information lines)."""
    if info:
        if len(line) < 3 or line[-2:-1] != b";":
            raise MalformedResponse(f"{what} {line[:40]!r} does not end with ';' and a check character")
        payload = line[:-2]
    else:
        if len(line) < 2:
            raise MalformedResponse(f"{what} {line!r} is too short to carry a check character")
        payload = line[:-1]
    if checksum(payload) != line[-1]:
        raise ChecksumError(
            f"{what} {line[:40]!r}: check character {chr(line[-1])!r}, expected {chr(checksum(payload))!r}"
        )
    return payload


def parse_response(frame: bytes) -> Response:
    """Decode one response (its lines without the final empty line), verifying every check character.

    Parameters
    ----------
    frame
        The bytes of the response up to (not including) the empty line that ends it, as
        :class:`FrameBuffer` yields them: ``b"BM\\n00P"`` or ``b"BM\\n00P\\n"``.

    Returns
    -------
    Response

    Raises
    ------
    MalformedResponse
        No status line, or a line too short for its check character.
    ChecksumError
        A status, time-stamp, data or information line whose check character is wrong.

    Examples
    --------
    >>> parse_response(b"BM\\n02R")
    Response(echo=b'BM', status='02', lines=())
    """
    lines = frame.rstrip(LF).split(LF)
    if len(lines) < 2:
        raise MalformedResponse(f"a response needs an echo and a status line, got {frame[:40]!r}")
    echo, status_line, rest = lines[0], lines[1], lines[2:]
    if echo.startswith(b"SCIP") and len(status_line) == 1:
        # SCIP 1.1 answers the mode switch with a bare status and no check character.
        return Response(echo, status_line.decode("ascii", "replace"))
    if len(status_line) != 3:
        raise MalformedResponse(f"a status line is 2 characters and a check character, got {status_line!r}")
    status = _split_check(status_line, what="status", info=False).decode("ascii", "replace")
    info = echo[:2].decode("ascii", "replace") in INFO_COMMANDS
    payloads = tuple(_split_check(line, what="line", info=info) for line in rest)
    return Response(echo, status, payloads)


def data_lines(payload: bytes) -> list[bytes]:
    """Split encoded data into the 64-byte blocks that become data lines (the last may be shorter)."""
    return [payload[i : i + BLOCK_SIZE] for i in range(0, len(payload), BLOCK_SIZE)]


def encode_response(echo: bytes, status: str, lines: Iterable[bytes] = (), *, info: bool = False) -> bytes:
    """The bytes of a response: echo, status, each line with its check character, the empty line.

    Parameters
    ----------
    echo
        The echo line (the command as received, without its line end).
    status
        Two characters.
    lines
        The payload of each further line (a time-stamp, data blocks, ``KEY:VALUE`` items).
    info
        ``KEY:VALUE`` lines: write ``;`` before each check character.

    Examples
    --------
    >>> encode_response(b"BM", "00")
    b'BM\\n00P\\n\\n'
    """
    st = status.encode("ascii")
    if len(st) != 2:
        raise ValueError(f"a SCIP 2.0 status is two characters, got {status!r}")
    sep = b";" if info else b""
    parts = [echo, LF, st, bytes((checksum(st),)), LF]
    for line in lines:
        parts += [line, sep, bytes((checksum(line),)), LF]
    parts.append(LF)
    return b"".join(parts)


def parse_info(response: Response) -> dict[str, str]:
    """The ``KEY: VALUE`` items of a ``VV``, ``PP`` or ``II`` response, in order.

    Raises
    ------
    MalformedResponse
        A line without ``:``.
    """
    items: dict[str, str] = {}
    for line in response.lines:
        key, sep, value = line.decode("ascii", "replace").partition(":")
        if not sep:
            raise MalformedResponse(f"an information line needs KEY:VALUE, got {line!r}")
        items[key] = value
    return items


def info_lines(items: Mapping[str, str]) -> list[bytes]:
    """The payloads of ``KEY:VALUE`` lines for :func:`encode_response` with ``info=True``."""
    return [f"{key}:{value}".encode("ascii") for key, value in items.items()]


@dataclass(frozen=True, slots=True, eq=False)
class DistanceData:
    """The time-stamp and readings of one ``GD``/``GS``/``MD``/``MS`` data response.

    Attributes
    ----------
    timestamp_ms : int
        The sensor's time-stamp, milliseconds modulo :data:`TIMESTAMP_MODULUS`.
    values : ndarray of int64, shape (N,)
        The readings in millimetres; values below :data:`MIN_DISTANCE_MM` are error codes.
    remaining : int or None
        For ``MD``/``MS``: the scans still to come as echoed (0 also for endless streams).
    """

    timestamp_ms: int
    values: NDArray[np.int64]
    remaining: int | None = None


def expected_readings(start: int, end: int, cluster: int) -> int:
    """How many readings a scan of steps ``start..end`` grouped by ``cluster`` has."""
    c = max(1, cluster)
    return -(-(end - start + 1) // c)


def decode_distance(response: Response, *, encoding: int, expected: int | None = None) -> DistanceData:
    """The time-stamp and distances of a data response (checksums already verified).

    Parameters
    ----------
    response
        A ``GD``/``GS`` response with status ``00``, or an ``MD``/``MS`` one with status ``99``.
    encoding
        Characters per reading: 3 (``GD``/``MD``) or 2 (``GS``/``MS``).
    expected
        The number of readings the request asked for; a different count raises.

    Raises
    ------
    MalformedResponse
        No time-stamp, a data line longer than 64 bytes or a short one before the last, data
        that is not whole readings, or not ``expected`` readings.
    """
    if not response.lines:
        raise MalformedResponse(f"{response.command} data response without a time-stamp")
    stamp_line, blocks = response.lines[0], response.lines[1:]
    if len(stamp_line) != 4:
        raise MalformedResponse(f"a time-stamp is 4 characters, got {stamp_line!r}")
    for i, block in enumerate(blocks):
        if len(block) > BLOCK_SIZE or (len(block) < BLOCK_SIZE and i != len(blocks) - 1):
            raise MalformedResponse(f"data line {i} holds {len(block)} bytes (64 each, the last fewer)")
    values = decode_values(b"".join(blocks), encoding)
    if expected is not None and values.size != expected:
        raise MalformedResponse(f"{response.command} sent {values.size} readings, expected {expected}")
    remaining = None
    if response.command in ("MD", "MS"):
        digits = response.echo[13:15]
        remaining = int(digits) if digits.isdigit() else None
    return DistanceData(decode_value(stamp_line), values, remaining)


def encode_distance(echo: bytes, status: str, timestamp_ms: int, values: ArrayLike, *, encoding: int) -> bytes:
    """The bytes of a data response: echo, status, time-stamp, the readings in 64-byte lines."""
    payload = encode_values(values, encoding)
    stamp = encode_value(int(timestamp_ms) % TIMESTAMP_MODULUS, 4)
    return encode_response(echo, status, [stamp, *data_lines(payload)])


# --------------------------------------------------------------------------- framing
class FrameBuffer:
    """Cuts a byte stream into responses at the empty lines that end them (sans-I/O).

    Feed it whatever the port delivered; take complete frames out with :meth:`next_frame`.
    Empty lines between frames are skipped. Nothing is parsed here, so a garbage burst
    (which may hold line feeds of its own) comes out as frames that fail to parse or that
    carry garbage before the echo: :func:`find_response` resynchronises on the echo.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self._start = 0

    def feed(self, data: bytes) -> None:
        """Append received bytes."""
        if self._start > 1 << 16:
            del self._buf[: self._start]
            self._start = 0
        self._buf += data

    def next_frame(self) -> bytes | None:
        """The next complete frame (without its ending empty line), or ``None``."""
        buf = self._buf
        while self._start < len(buf) and buf[self._start] == 0x0A:
            self._start += 1
        end = buf.find(b"\n\n", self._start)
        if end < 0:
            return None
        frame = bytes(buf[self._start : end + 1])
        self._start = end + 2
        return frame

    def pending(self) -> int:
        """Bytes received that are not yet part of a returned frame."""
        return len(self._buf) - self._start

    def clear(self) -> int:
        """Drop everything buffered; returns how many bytes were dropped."""
        dropped = self.pending()
        self._buf.clear()
        self._start = 0
        return dropped


def find_response(frame: bytes, command: Command) -> tuple[Response | None, int]:
    """Find the response to ``command`` in a frame, skipping garbage before its echo.

    Returns
    -------
    response : Response or None
        The first well-formed response whose echo matches; ``None`` when the frame holds none.
    skipped : int
        Bytes of the frame before the echo (garbage).

    Raises
    ------
    ChecksumError, MalformedResponse
        The echo was found but the response after it is damaged (from the first such echo).
    """
    pattern = echo_pattern(command)
    first_error: Exception | None = None
    for match in pattern.finditer(frame):
        try:
            return parse_response(frame[match.start() :]), match.start()
        except (ChecksumError, MalformedResponse) as err:
            first_error = first_error or err
    if first_error is not None:
        raise first_error
    return None, len(frame)


# --------------------------------------------------------------------------- status codes
_COMMON = {
    "0A": "unable to create transmission data or reply command internally",
    "0B": "buffer shortage, or a command repeated that is already processed",
    "0C": "command with insufficient parameters",
    "0D": "undefined command",
    "0E": "undefined command (also the answer to SCIP2.0 in SCIP 2.0 mode)",
    "0F": "command with insufficient parameters",
    "0G": "the string in the command exceeds 16 letters",
    "0H": "the string has invalid letters",
    "0I": "the sensor is in firmware update mode",
}
_STEPS = {
    "01": "the starting step has a non-numeric value",
    "02": "the end step has a non-numeric value",
    "03": "the cluster count has a non-numeric value",
    "04": "the end step is out of range",
    "05": "the end step is smaller than the starting step",
}
_BY_COMMAND = {
    "GD": {**_STEPS, "10": "the laser is off"},
    "MD": {
        **_STEPS,
        "06": "the scan interval has a non-numeric value",
        "07": "the number of scans has a non-numeric value",
        "98": "resumption of process after confirming normal laser operation",
        "99": "scan data follows",
    },
    "BM": {"01": "unable to control due to laser malfunction", "02": "the laser is already switched on"},
}
_BY_COMMAND["GS"] = _BY_COMMAND["GD"]
_BY_COMMAND["MS"] = _BY_COMMAND["MD"]


def status_meaning(command: str, status: str) -> str:
    """What a status means in answer to ``command`` (SCIP 2.0 specification).

    Examples
    --------
    >>> status_meaning("GD", "10")
    'the laser is off'
    >>> status_meaning("MD", "55")
    'hardware trouble (such as laser or motor malfunction)'
    """
    if status == "00":
        return "command received without any error"
    specific = _BY_COMMAND.get(command, {})
    if status in specific:
        return specific[status]
    if status in _COMMON:
        return _COMMON[status]
    if command in ("GD", "GS", "MD", "MS") and status.isdigit():
        code = int(status)
        if 21 <= code <= 49:
            return "processing stopped to verify the error"
        if 50 <= code <= 97:
            return "hardware trouble (such as laser or motor malfunction)"
    return "unknown status"


def is_ok(command: str, status: str) -> bool:
    """True for a status that is not an error: ``00``; for ``MD``/``MS`` also ``99`` and ``98``;
    for ``BM`` also ``02`` (already on); for ``SCIP2.0`` any answer (``0`` from SCIP 1.1, ``0E`` from 2.0)."""
    if status == "00" or command == "SCIP2.0":
        return True
    if command in ("MD", "MS"):
        return status in ("99", "98")
    return command == "BM" and status == "02"


# --------------------------------------------------------------------------- time-stamps
class TimestampUnwrapper:
    """Unwraps the sensor's 24-bit millisecond time-stamp into a growing count.

    A jump backwards of more than half the 24-bit range is taken as a wrap; a smaller step
    backwards (a repeated or reordered stamp) is returned as it is.

    Examples
    --------
    >>> u = TimestampUnwrapper()
    >>> [u.update(t) for t in (16777200, 16777215, 10, 110)]
    [16777200, 16777215, 16777226, 16777326]
    """

    def __init__(self) -> None:
        self._last: int | None = None
        self._offset = 0

    def update(self, raw_ms: int) -> int:
        """The unwrapped time-stamp (milliseconds since the first one's epoch) of ``raw_ms``."""
        raw = int(raw_ms) % TIMESTAMP_MODULUS
        if self._last is not None and raw < self._last - TIMESTAMP_MODULUS // 2:
            self._offset += TIMESTAMP_MODULUS
        self._last = raw
        return raw + self._offset

    def reset(self) -> None:
        """Forget the history (after the sensor restarted)."""
        self._last = None
        self._offset = 0


def parse_command_lines(data: bytes) -> tuple[list[bytes], bytes]:
    """Split received command bytes at CR, LF or CR LF; returns the complete lines and the rest.

    Empty lines are dropped. For the emulator's side of the link.
    """
    parts = re.split(rb"\r\n|\r|\n", data)
    rest = parts.pop()
    return [p for p in parts if p], rest

