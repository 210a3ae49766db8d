"""A URG-04LX emulator that speaks SCIP 2.0 on a pseudo-terminal.

:class:`UrgEmulator` opens a pty (``os.openpty``) and answers on its master side what a
Hokuyo URG-04LX answers on its USB serial port: ``SCIP2.0``, ``VV``, ``PP``, ``II``, ``BM``,
``QT``, ``RS``, ``GD``/``GS`` and ``MD``/``MS`` (with tags, scan intervals and cluster counts).
Any program that opens the pty's path as a serial port (pyserial, ``urg_node``) sees a laser.
Its scans come from a *scan source*: a callable returning the ranges of the next scan,
``(682,)`` metres for steps 44..725 (:func:`simulation_source`, :func:`sequence_source`).

Ranges become millimetres; a reading with no echo (NaN, 0, below 20 mm) is sent as error
code :data:`NO_ECHO_CODE` and one out of range (``inf``, beyond ``DMAX``) as
:data:`OUT_OF_RANGE_CODE`, as the sensor sends error codes below 20 mm.

Time: the emulator keeps *emulated* time. At ``speed=1`` it runs at real time (a scan every
100 ms); ``speed=50`` runs fifty times faster; ``speed=None`` sends each scan as soon as the
reader has taken the previous one (back-pressure, nothing is ever dropped), with emulated time
advancing one scan period per scan. The sensor's time-stamp is emulated milliseconds since
power-on (24 bits, wrapping).

Faults for tests, each taking effect at the next scan sent (or at once): :meth:`UrgEmulator.inject_garbage`,
:meth:`UrgEmulator.corrupt_next_checksum`, :meth:`UrgEmulator.corrupt_checksums`, :meth:`UrgEmulator.stop_responding`,
:meth:`UrgEmulator.unplug` (close the pty; with ``link`` the emulator comes back on a new pty
behind the same symbolic link, as a re-plugged USB device comes back behind its udev name).

The emulator runs in one background thread; :meth:`UrgEmulator.stop` (or leaving the ``with``
block) ends and joins it and closes every descriptor.

Examples
--------
>>> import numpy as np
>>> with UrgEmulator(sequence_source([np.full(682, 1.5)])) as emu:
...     emu.port.startswith("/dev/")
True
"""

from __future__ import annotations

import errno
import math
import os
import select
import threading
import time
import tty
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from seeknav.drivers import scip
from seeknav.errors import BadInput
from seeknav.robot import Robot
from seeknav.sensors.laser import LaserScan

__all__ = [
    "ScanSource",
    "UrgModel",
    "URG_04LX",
    "UrgEmulator",
    "SentScan",
    "simulation_source",
    "sequence_source",
    "ranges_to_readings",
    "NO_ECHO_CODE",
    "OUT_OF_RANGE_CODE",
]

ScanSource = Callable[[], ArrayLike]
"""A callable returning the next scan's ranges in metres, one per step from ``AMIN`` to ``AMAX``."""

NO_ECHO_CODE = 1
"""Error code sent for a beam without a usable echo (URG-04LX: "reflected light has low intensity")."""
OUT_OF_RANGE_CODE = 0
"""Error code sent for a beam with nothing in range (URG-04LX: "object possibly at 22 m")."""

_BACKLOG = 16384  # bytes queued for the reader before the emulator waits to make the next scan


@dataclass(frozen=True, slots=True)
class UrgModel:
    """What a scanner reports about itself (``VV``, ``PP``) and the steps it accepts.

    The defaults are those of the URG-04LX; see :data:`URG_04LX`.
    """

    vendor: str = "Hokuyo Automatic Co.,Ltd."
    product: str = "SOKUIKI Sensor URG-04LX"
    firmware: str = "3.4.03(17/Dec./2007)"
    protocol: str = "SCIP 2.0"
    serial: str = "H0000000 (seeknav emulator)"
    model: str = "URG-04LX(Hokuyo Automatic Co.,Ltd.)"
    dmin: int = 20
    dmax: int = 5600
    ares: int = 1024
    amin: int = 44
    amax: int = 725
    afrt: int = 384
    scan_rpm: int = 600
    max_step: int = 768

    @property
    def n_steps(self) -> int:
        """Measured steps per scan (``AMAX - AMIN + 1``)."""
        return self.amax - self.amin + 1

    @property
    def scan_period(self) -> float:
        """Seconds per revolution."""
        return 60.0 / self.scan_rpm

    def version_items(self) -> dict[str, str]:
        """The ``VV`` answer."""
        return {"VEND": self.vendor, "PROD": self.product, "FIRM": self.firmware,
                "PROT": self.protocol, "SERI": self.serial}

    def parameter_items(self) -> dict[str, str]:
        """The ``PP`` answer."""
        return {"MODL": self.model, "DMIN": str(self.dmin), "DMAX": str(self.dmax), "ARES": str(self.ares),
                "AMIN": str(self.amin), "AMAX": str(self.amax), "AFRT": str(self.afrt), "SCAN": str(self.scan_rpm)}


URG_04LX = UrgModel()
"""The Hokuyo URG-04LX: 20..5600 mm, 1024 steps a turn, steps 44..725 measured, front 384, 600 rpm."""


@dataclass(frozen=True, slots=True, eq=False)
class SentScan:
    """A scan the emulator sent: its index, the time-stamp and readings on the wire, and its fate.

    ``intact`` is false when a fault damaged it on purpose (garbage inside it, a bad check
    character); the driver is expected to drop those and only those.
    """

    index: int
    timestamp_ms: int
    values: NDArray[np.int64]
    intact: bool


def ranges_to_readings(ranges: ArrayLike, *, model: UrgModel = URG_04LX) -> NDArray[np.int64]:
    """Metres to what the sensor sends: whole millimetres, or an error code below 20.

    Parameters
    ----------
    ranges
        ``(N,)`` ranges in metres; NaN, 0 and values below ``DMIN`` carry no echo, ``inf`` and
        values beyond ``DMAX`` nothing in range.

    Returns
    -------
    ndarray of int64, shape (N,)
    """
    r = np.asarray(ranges, dtype=np.float64).reshape(-1)
    with np.errstate(invalid="ignore"):
        mm = np.where(np.isfinite(r), np.round(r * 1000.0), 0.0)
        far = (r * 1000.0 > model.dmax) | np.isposinf(r)
        valid = (mm >= model.dmin) & ~far
    return np.where(valid, mm, np.where(far, OUT_OF_RANGE_CODE, NO_ECHO_CODE)).astype(np.int64)


def simulation_source(robot: Robot, *, max_steps: int = 100) -> ScanSource:
    """Scans of a simulated (or any) :class:`~seeknav.robot.Robot`: each call steps it one scan period.

    Parameters
    ----------
    robot
        For example ``Simulation(load_scenario("lab-five-goals")).robot``; its laser must have
        682 beams (the URG-04LX).
    max_steps
        Scan periods to wait for a scan before giving up (a robot that drops scans).

    Raises
    ------
    BadInput
        The robot's laser is not a 682-beam URG-04LX.
    """
    spec = robot.laser_spec
    if spec.n_beams != URG_04LX.n_steps:
        raise BadInput(f"the emulator needs a 682-beam URG-04LX laser, the robot has {spec.n_beams} beams",
                       field="robot.laser")
    pending: list[LaserScan] = []
    first = robot.latest_scan()
    if first is not None:
        pending.append(first)

    def next_ranges() -> NDArray[np.float64]:
        if pending:
            return pending.pop().ranges
        for _ in range(max_steps):
            robot.step(spec.scan_time)
            scan = robot.latest_scan()
            if scan is not None:
                return scan.ranges
        raise RuntimeError(f"the robot gave no scan in {max_steps} scan periods")

    return next_ranges


def sequence_source(scans: Sequence[LaserScan | ArrayLike], *, loop: bool = True) -> ScanSource:
    """Scans from a list (a log's scans, test data): each call returns the next one.

    Parameters
    ----------
    scans
        :class:`~seeknav.sensors.laser.LaserScan` objects or ``(682,)`` range arrays, metres.
    loop
        Start over after the last scan; otherwise the source raises ``StopIteration`` then and
        the emulator stops streaming.
    """
    items = [np.asarray(s.ranges if isinstance(s, LaserScan) else s, dtype=np.float64).reshape(-1) for s in scans]
    if not items:
        raise BadInput("the scan list is empty", field="scans")
    for i, r in enumerate(items):
        if r.size != URG_04LX.n_steps:
            raise BadInput(f"scan {i} has {r.size} ranges, the URG-04LX has {URG_04LX.n_steps}", field="scans")
    position = [0]

    def next_ranges() -> NDArray[np.float64]:
        i = position[0]
        if i >= len(items):
            if not loop:
                raise StopIteration
            i = 0
        position[0] = i + 1
        return items[i]

    return next_ranges


@dataclass(slots=True)
class _Stream:
    command: scip.Command
    encoding: int
    start: int
    end: int
    cluster: int
    interval: int
    remaining: int | None  # None: endless
    next_due: float


class UrgEmulator:
    """An emulated URG-04LX on a pseudo-terminal, in a background thread.

    Parameters
    ----------
    source
        The scan source (see :data:`ScanSource`).
    model
        What the sensor reports and accepts.
    speed
        Emulated seconds per real second; ``None``: as fast as the reader reads.
    link
        A path for a symbolic link to the pty (kept pointing at the current pty across
        :meth:`unplug`); ``None``: no link, :attr:`port` is the pty itself.
    start_timestamp_ms
        The sensor's time-stamp at power-on (to test the 24-bit wrap).
    rng
        Random bytes of :meth:`inject_garbage`; seeded 0 when omitted.
    on_scan
        Called in the emulator thread with each :class:`SentScan`.
    """

    def __init__(
        self,
        source: ScanSource,
        *,
        model: UrgModel = URG_04LX,
        speed: float | None = 1.0,
        link: str | os.PathLike[str] | None = None,
        start_timestamp_ms: int = 0,
        rng: np.random.Generator | None = None,
        on_scan: Callable[[SentScan], None] | None = None,
    ) -> None:
        if speed is not None and not (math.isfinite(speed) and speed > 0):
            raise BadInput(f"speed must be a positive number or None, got {speed!r}", field="speed")
        self.source = source
        self.model = model
        self.speed = speed
        self.link = None if link is None else Path(link)
        if self.link is not None and not self.link.is_symlink() and os.path.lexists(self.link):
            # only a link (a previous run's) is ever replaced: never a user's file or folder
            raise BadInput("exists and is not a symbolic link; it is not replaced", source=self.link, field="link")
        self.start_timestamp_ms = int(start_timestamp_ms)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.on_scan = on_scan
        self._lock = threading.Lock()
        self._cond = threading.Condition(self._lock)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._master: int | None = None
        self._slave: int | None = None
        self._pty_path: str | None = None
        self._wake_r, self._wake_w = -1, -1
        self._out = bytearray()
        self._inbuf = b""
        self._faults: deque[tuple[str, int]] = deque()
        self._corrupt_all = False
        self._silent = False
        self._unplug_request: float | None = None
        self._replug_at: float | None = None
        self._laser_on = False
        self._stream: _Stream | None = None
        self._t0 = 0.0
        self._emu_clock = 0.0
        self._boot = 0.0
        self.scans_sent = 0
        self.unplugs = 0
        self.commands: list[str] = []
        self.plugged = threading.Event()
        """Set while the pty is open (a driver can connect)."""
        self.error: BaseException | None = None
        """An exception that ended the emulator thread, if one did."""

    # ----------------------------------------------------------------- lifecycle
    def __enter__(self) -> "UrgEmulator":
        self.start()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> Literal[False]:
        self.stop()
        return False

    @property
    def port(self) -> str:
        """The path to open as the serial port: the link when there is one, else the pty."""
        if self.link is not None:
            return str(self.link)
        if self._pty_path is None:
            raise RuntimeError("the emulator is not started")
        return self._pty_path

    @property
    def pty_path(self) -> str | None:
        """The current pty's path (``None`` while unplugged)."""
        return self._pty_path

    def start(self) -> "UrgEmulator":
        """Open the pty and start answering; returns ``self``."""
        if self._thread is not None:
            raise RuntimeError("the emulator is started already (an emulator runs once)")
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        self._t0 = time.monotonic()
        self._open_pty()
        self._thread = threading.Thread(target=self._run, name="urg-emulator", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the thread, join it, close the pty and remove the link."""
        self._stop.set()
        self._wake()
        if self._thread is not None:
            self._thread.join()
        self._close_pty()
        for fd in (self._wake_r, self._wake_w):
            if fd >= 0:
                os.close(fd)
        self._wake_r = self._wake_w = -1

    # ----------------------------------------------------------------- faults
    def inject_garbage(self, n_bytes: int = 200, *, inside: bool = False) -> None:
        """Send ``n_bytes`` random bytes (line feeds included) before the next scan, or inside it."""
        self._add_fault("garbage-inside" if inside else "garbage", n_bytes)

    def corrupt_next_checksum(self) -> None:
        """Give one data line of the next scan a wrong check character."""
        self._add_fault("checksum", 0)

    def corrupt_checksums(self, on: bool = True) -> None:
        """Give every scan from now on a wrong check character (a sensor whose every frame is
        bad), until called with ``False``."""
        with self._lock:
            self._corrupt_all = bool(on)

    def stop_responding(self) -> None:
        """Go silent: read and ignore commands, send nothing (queued bytes are dropped)."""
        with self._lock:
            self._silent = True
        self._wake()

    def resume_responding(self) -> None:
        """Answer again (a stream that was running goes on)."""
        with self._lock:
            self._silent = False
        self._wake()

    def unplug(self, *, downtime: float | None = 0.2) -> None:
        """Close the pty as an unplugged device does; come back after ``downtime`` seconds.

        Coming back needs ``link`` (a new pty has a new path). ``downtime=None``: stay gone.
        The device that comes back has just booted: laser off, no stream, time-stamp restarted.
        """
        with self._lock:
            self._unplug_request = -1.0 if downtime is None else float(downtime)
        self._wake()

    def wait_for_scans(self, n: int, *, timeout: float) -> bool:
        """Block until ``n`` scans in all were sent (True) or ``timeout`` seconds passed (False)."""
        with self._cond:
            return self._cond.wait_for(lambda: self.scans_sent >= n or self._stop.is_set(), timeout)

    def _add_fault(self, kind: str, n: int) -> None:
        with self._lock:
            self._faults.append((kind, int(n)))

    # ----------------------------------------------------------------- pty
    def _open_pty(self) -> None:
        master, slave = os.openpty()
        tty.setraw(slave)  # no echo, no CR/LF translation: bytes pass as they are
        os.set_blocking(master, False)
        self._master, self._slave = master, slave
        self._pty_path = os.ttyname(slave)
        if self.link is not None:
            if os.path.lexists(self.link) and not self.link.is_symlink():
                raise BadInput("exists and is not a symbolic link; it is not replaced", source=self.link, field="link")
            tmp = self.link.with_name(f".{self.link.name}.{os.getpid()}.tmp")
            tmp.unlink(missing_ok=True)
            os.symlink(self._pty_path, tmp)
            os.replace(tmp, self.link)
        self._laser_on = False
        self._stream = None
        self._inbuf = b""
        self._out.clear()
        self._boot = self._emu_time()
        self.plugged.set()

    def _close_pty(self) -> None:
        self.plugged.clear()
        if self.link is not None and self.link.is_symlink():
            self.link.unlink(missing_ok=True)
        for fd in (self._master, self._slave):
            if fd is not None:
                os.close(fd)
        self._master = self._slave = None
        self._pty_path = None

    def _wake(self) -> None:
        if self._wake_w >= 0:
            try:
                os.write(self._wake_w, b"x")
            except OSError:  # pragma: no cover - the pipe is full: the thread is awake anyway
                pass

    # ----------------------------------------------------------------- clock
    def _emu_time(self) -> float:
        if self.speed is None:
            return self._emu_clock
        return (time.monotonic() - self._t0) * self.speed

    def _sensor_ms(self, emu_time: float) -> int:
        return (self.start_timestamp_ms + int(round((emu_time - self._boot) * 1000.0))) % scip.TIMESTAMP_MODULUS

    # ----------------------------------------------------------------- the thread
    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                self._step()
        except BaseException as err:  # noqa: BLE001 - kept for the owner to see
            self.error = err
        finally:
            with self._cond:
                self._cond.notify_all()

    def _step(self) -> None:
        with self._lock:
            request, self._unplug_request = self._unplug_request, None
        if request is not None:
            self._close_pty()
            self.unplugs += 1
            gone_for_good = self.link is None or request < 0
            self._replug_at = None if gone_for_good else time.monotonic() + request
        if self._master is None:
            wait = 0.5 if self._replug_at is None else max(0.0, self._replug_at - time.monotonic())
            select.select([self._wake_r], [], [], wait)
            self._drain_wake()
            if self._replug_at is not None and time.monotonic() >= self._replug_at:
                self._replug_at = None
                self._open_pty()
            return
        master = self._master
        timeout = self._time_to_next_scan()
        want_write = bool(self._out)
        r, w, _ = select.select([master, self._wake_r], [master] if want_write else [], [],
                                0.5 if timeout is None else timeout)
        if self._wake_r in r:
            self._drain_wake()
        if master in r:
            try:
                data = os.read(master, 4096)
            except OSError as err:
                if err.errno not in (errno.EAGAIN, errno.EIO):
                    raise
                data = b""
            if data and not self._silent:
                self._handle_input(data)
        if self._silent:
            self._out.clear()
            return
        stream = self._stream
        if stream is not None and len(self._out) < _BACKLOG and (
            self.speed is None or self._emu_time() >= stream.next_due - 1e-9
        ):
            self._send_stream_scan(stream)
        if self._out:
            try:
                n = os.write(master, self._out[:65536])
                del self._out[:n]
            except BlockingIOError:
                pass

    def _drain_wake(self) -> None:
        try:
            while os.read(self._wake_r, 4096):
                pass
        except BlockingIOError:
            pass

    def _time_to_next_scan(self) -> float | None:
        stream = self._stream
        if stream is None or self._silent:
            return None
        if len(self._out) >= _BACKLOG:
            return None  # wait for the reader (the write side of select wakes us)
        if self.speed is None:
            return 0.0
        return max(0.0, (stream.next_due - self._emu_time()) / self.speed)

    # ----------------------------------------------------------------- commands
    def _handle_input(self, data: bytes) -> None:
        lines, self._inbuf = scip.parse_command_lines(self._inbuf + data)
        for line in lines:
            self._out += self._answer(line)

    def _answer(self, line: bytes) -> bytes:
        try:
            cmd = scip.Command.parse(line)
        except scip.MalformedResponse:
            return scip.encode_response(line, "0E")
        self.commands.append(cmd.name)
        echo = line  # the sensor echoes what it received
        name = cmd.name
        if name == "SCIP2.0":
            return scip.encode_response(echo, "0E")
        if name == "VV":
            return scip.encode_response(echo, "00", scip.info_lines(self.model.version_items()), info=True)
        if name == "PP":
            return scip.encode_response(echo, "00", scip.info_lines(self.model.parameter_items()), info=True)
        if name == "II":
            items = {
                "MODL": self.model.model,
                "LASR": "ON" if self._laser_on else "OFF",
                "SCSP": f"Initial({self.model.scan_rpm}[rpm])",
                "MESM": "Measuring by Sensitive Mode",
                "SBPS": "USB only",
                "TIME": scip.encode_value(self._sensor_ms(self._emu_time()), 4).decode("ascii"),
                "STAT": "Sensor works well.",
            }
            return scip.encode_response(echo, "00", scip.info_lines(items), info=True)
        if name == "BM":
            was_on, self._laser_on = self._laser_on, True
            return scip.encode_response(echo, "02" if was_on else "00")
        if name in ("QT", "RS"):
            self._laser_on = False
            self._stream = None
            return scip.encode_response(echo, "00")
        if name in ("GD", "GS", "MD", "MS"):
            return self._answer_distance(cmd, echo)
        return scip.encode_response(echo, "0E")

    def _check_distance_params(self, cmd: scip.Command) -> tuple[str, tuple[int, ...]]:
        multi = cmd.name in ("MD", "MS")
        p = cmd.params
        if len(p) != (13 if multi else 10):
            return "0C", ()
        fields = [(p[0:4], "01"), (p[4:8], "02"), (p[8:10], "03")]
        if multi:
            fields += [(p[10:11], "06"), (p[11:13], "07")]
        for text, status in fields:
            if not text.isdigit():
                return status, ()
        start, end, cluster = int(p[0:4]), int(p[4:8]), int(p[8:10])
        if end > self.model.max_step or start > self.model.max_step:
            return "04", ()
        if end < start:
            return "05", ()
        if multi:
            return "00", (start, end, max(1, cluster), int(p[10:11]), int(p[11:13]))
        return "00", (start, end, max(1, cluster))

    def _answer_distance(self, cmd: scip.Command, echo: bytes) -> bytes:
        status, values = self._check_distance_params(cmd)
        if status != "00":
            return scip.encode_response(echo, status)
        encoding = 3 if cmd.name in ("GD", "MD") else 2
        if cmd.name in ("GD", "GS"):
            if not self._laser_on:
                return scip.encode_response(echo, "10")
            start, end, cluster = values
            now = self._emu_time()
            if self.speed is None:
                self._emu_clock += self.model.scan_period
            readings = self._readings(start, end, cluster, encoding)
            if readings is None:
                return scip.encode_response(echo, "0A")
            frame = scip.encode_distance(echo, "00", self._sensor_ms(now), readings, encoding=encoding)
            return self._apply_faults(frame, readings, self._sensor_ms(now))
        start, end, cluster, interval, count = values
        self._laser_on = True
        due = self._emu_time() + self.model.scan_period
        self._stream = _Stream(cmd, encoding, start, end, cluster, interval, count or None, due)
        return scip.encode_response(echo, "00")

    def _readings(self, start: int, end: int, cluster: int, encoding: int) -> NDArray[np.int64] | None:
        try:
            ranges = self.source()
        except StopIteration:
            return None
        m = self.model
        measured = ranges_to_readings(ranges, model=m)
        if measured.size != m.n_steps:
            raise BadInput(f"the scan source gave {measured.size} ranges, expected {m.n_steps}", field="source")
        full = np.full(m.max_step + 1, NO_ECHO_CODE, dtype=np.int64)
        full[m.amin : m.amax + 1] = measured
        if encoding == 2:
            full[full > 4095] = OUT_OF_RANGE_CODE  # GS/MS cannot carry more than 4095 mm
        part = full[start : end + 1]
        if cluster > 1:
            pad = (-part.size) % cluster
            groups = np.concatenate([part, np.full(pad, NO_ECHO_CODE)]).reshape(-1, cluster)
            valid = groups >= scip.MIN_DISTANCE_MM
            nearest = np.where(valid, groups, np.iinfo(np.int64).max).min(axis=1)
            part = np.where(valid.any(axis=1), nearest, groups[:, 0])
        return part

    def _send_stream_scan(self, stream: _Stream) -> None:
        stamp_time = stream.next_due
        if self.speed is None:
            self._emu_clock = max(self._emu_clock, stamp_time)
        stream.next_due += self.model.scan_period * (stream.interval + 1)
        readings = self._readings(stream.start, stream.end, stream.cluster, stream.encoding)
        if readings is None:  # the source ran dry: the stream ends
            self._stream = None
            return
        remaining = 0
        if stream.remaining is not None:
            stream.remaining -= 1
            remaining = stream.remaining
        echo = scip.multi_echo(stream.command, remaining)
        stamp = self._sensor_ms(stamp_time)
        frame = scip.encode_distance(echo, "99", stamp, readings, encoding=stream.encoding)
        self._out += self._apply_faults(frame, readings, stamp)
        if stream.remaining == 0:
            self._stream = None
            self._laser_on = False

    def _apply_faults(self, frame: bytes, readings: NDArray[np.int64], stamp: int) -> bytes:
        with self._lock:
            faults = list(self._faults)
            self._faults.clear()
            if self._corrupt_all and ("checksum", 0) not in faults:
                faults.append(("checksum", 0))
        intact = True
        prefix = b""
        for kind, n in faults:
            junk = self.rng.integers(0, 256, n, dtype=np.uint8).tobytes()
            if kind == "garbage":
                prefix += junk
            elif kind == "garbage-inside":
                cut = len(frame) // 2
                frame = frame[:cut] + junk + frame[cut:]
                intact = False
            elif kind == "checksum":
                lines = frame.split(scip.LF)
                k = 3 if len(lines) > 4 else len(lines) - 3
                line = lines[k]
                bad = ((line[-1] - 0x30 + 1) % 64) + 0x30
                lines[k] = line[:-1] + bytes((bad,))
                frame = scip.LF.join(lines)
                intact = False
        sent = SentScan(self.scans_sent, stamp, readings, intact)
        with self._cond:
            self.scans_sent += 1
            self._cond.notify_all()
        if self.on_scan is not None:
            self.on_scan(sent)
        return prefix + frame
