"""The Hokuyo URG-04LX driver: SCIP 2.0 over a serial port (pyserial, the ``hardware`` extra).

:class:`UrgDriver` opens the port with ``serial.serial_for_url`` (so a device path, a pty from
:class:`~seeknav.drivers.emulator.UrgEmulator` or a pyserial URL all work), shakes hands
(stops a stream another client left running, ``SCIP2.0``, ``VV``, ``PP``, ``II``) and then
takes single scans (``GD``/``GS``, :meth:`UrgDriver.scan`) or streams them (``MD``/``MS``,
:meth:`UrgDriver.stream`) as :class:`~seeknav.sensors.laser.LaserScan` objects with the
geometry the sensor reports (``AMIN``, ``AMAX``, ``AFRT``, ``ARES``; the URG-04LX gives exactly
:data:`~seeknav.sensors.laser.HOKUYO_URG04LX`).

Readings: millimetres become metres; readings below 20 mm are the sensor's error codes and
become 0.0, which :class:`~seeknav.sensors.laser.LaserScan` treats as invalid.

Stamps: the sensor's 24-bit millisecond time-stamp is unwrapped and mapped onto the host
clock (``clock``, ``time.time`` by default) by the smallest transmission delay seen so far
(a one-way minimum filter that lets the offset grow by at most 100 ppm of sensor time, for
clock drift). The stamps therefore follow the sensor's own, jitter-free clock, never run
ahead of the host clock, and never go backwards, also across a reconnection.

Failures: every check character is verified; a response with an error status raises
:class:`~seeknav.drivers.errors.ScipStatusError` with the specification's meaning; a damaged
one raises :class:`~seeknav.drivers.errors.ChecksumError` or
:class:`~seeknav.drivers.errors.MalformedResponse` (in a stream the damaged scan is counted
and skipped instead); no answer within ``timeout`` raises
:class:`~seeknav.drivers.errors.DeviceTimeout`; a port that vanished raises
:class:`~seeknav.drivers.errors.DeviceGone`. Bytes before the expected echo are skipped
(resynchronisation after garbage). With a :class:`ReconnectPolicy` a time-out or a vanished
port leads to reconnection attempts with a bounded exponential back-off, after which a stream
goes on where it was.

Examples
--------
>>> import numpy as np
>>> from seeknav.drivers.emulator import UrgEmulator, sequence_source
>>> with UrgEmulator(sequence_source([np.full(682, 1.5)]), speed=None) as emu:
...     with UrgDriver(emu.port) as laser:
...         scans = list(laser.stream(count=3))
>>> len(scans), len(scans[0]), float(scans[0].ranges[0])
(3, 682, 1.5)
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from types import TracebackType
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from seeknav.drivers import scip
from seeknav.drivers.errors import (
    ChecksumError,
    DeviceGone,
    DeviceTimeout,
    DriverError,
    MalformedResponse,
    ScipError,
    ScipStatusError,
)
from seeknav.limits import MAX_BEAMS, MAX_RANGE_M
from seeknav.sensors.laser import HOKUYO_URG04LX, LaserScan, LaserSpec

__all__ = ["UrgDriver", "ReconnectPolicy", "SensorInfo", "DriverStats", "readings_to_ranges", "ClockSync"]

_READ_SLICE = 0.05  # seconds one blocking read waits at most, so deadlines are kept


def readings_to_ranges(values: ArrayLike) -> NDArray[np.float64]:
    """Millimetres to metres; the error codes below 20 mm become 0.0 (an invalid reading)."""
    v = np.asarray(values, dtype=np.int64)
    return np.where(v >= scip.MIN_DISTANCE_MM, v / 1000.0, 0.0)


@dataclass(frozen=True, slots=True)
class ReconnectPolicy:
    """How hard to try to get a device back: a bounded exponential back-off.

    Parameters
    ----------
    attempts
        Reconnection attempts before giving up with :class:`~seeknav.drivers.errors.DeviceGone`.
    initial_delay
        Seconds before the first attempt.
    max_delay
        The longest wait between two attempts, seconds.
    factor
        Growth of the wait from one attempt to the next.
    """

    attempts: int = 8
    initial_delay: float = 0.05
    max_delay: float = 1.0
    factor: float = 2.0

    def __post_init__(self) -> None:
        if self.attempts < 1 or not (self.initial_delay >= 0 and self.max_delay >= self.initial_delay
                                     and self.factor >= 1):
            raise ValueError(f"invalid reconnection policy {self!r}")

    def delays(self) -> Iterator[float]:
        """The waits before each attempt, seconds."""
        delay = self.initial_delay
        for _ in range(self.attempts):
            yield delay
            delay = min(self.max_delay, delay * self.factor)


def implausible_parameters(info: "SensorInfo") -> str:
    """What is implausible in the geometry a sensor reports ("" when nothing): every key
    present and numeric, ``1 <= ARES <= 65536``, ``0 <= AMIN <= AFRT <= AMAX < ARES``, at most
    :data:`~seeknav.limits.MAX_BEAMS` steps, ``0 <= DMIN < DMAX <= MAX_RANGE_M``, ``SCAN`` in
    1..6000 rpm."""
    try:
        ares, amin, amax, afrt = info.ares, info.amin, info.amax, info.afrt
        dmin, dmax, rpm = info.dmin, info.dmax, info._int("SCAN")
    except MalformedResponse as err:
        return str(err)
    if not 1 <= ares <= 65536:
        return f"ARES {ares} (steps per revolution) is not in 1..65536"
    if not 0 <= amin <= afrt <= amax < ares:
        return f"AMIN {amin}, AFRT {afrt}, AMAX {amax} are not 0 <= AMIN <= AFRT <= AMAX < ARES ({ares})"
    if amax - amin + 1 > MAX_BEAMS:
        return f"AMIN..AMAX holds {amax - amin + 1} steps, more than {MAX_BEAMS}"
    if not 0 <= dmin < dmax <= MAX_RANGE_M * 1000:
        return f"DMIN {dmin} mm, DMAX {dmax} mm are not 0 <= DMIN < DMAX <= {MAX_RANGE_M * 1000:g}"
    if not 1 <= rpm <= 6000:
        return f"SCAN {rpm} rpm is not in 1..6000"
    return ""


@dataclass(frozen=True, slots=True)
class SensorInfo:
    """What the sensor said about itself at the handshake (``VV``, ``PP``, ``II``)."""

    version: dict[str, str]
    parameters: dict[str, str]
    status: dict[str, str]

    def _int(self, key: str) -> int:
        try:
            return int(self.parameters[key].strip())
        except (KeyError, ValueError) as err:
            raise MalformedResponse(f"PP has no usable {key}: {self.parameters.get(key)!r}") from err

    @property
    def amin(self) -> int:
        """First measured step."""
        return self._int("AMIN")

    @property
    def amax(self) -> int:
        """Last measured step."""
        return self._int("AMAX")

    @property
    def afrt(self) -> int:
        """The step straight ahead."""
        return self._int("AFRT")

    @property
    def ares(self) -> int:
        """Steps per revolution."""
        return self._int("ARES")

    @property
    def dmin(self) -> int:
        """Shortest distance, mm."""
        return self._int("DMIN")

    @property
    def dmax(self) -> int:
        """Longest distance, mm."""
        return self._int("DMAX")

    @property
    def scan_period(self) -> float:
        """Seconds per revolution (``60 / SCAN``)."""
        return 60.0 / self._int("SCAN")

    @property
    def serial_number(self) -> str:
        """``SERI`` of ``VV``."""
        return self.version.get("SERI", "")


@dataclass(slots=True)
class DriverStats:
    """Counters of what the driver saw since it was made."""

    scans: int = 0
    checksum_errors: int = 0
    malformed: int = 0
    garbage_bytes: int = 0
    stale_responses: int = 0
    timeouts: int = 0
    reconnects: int = 0
    status_errors: int = 0

    def as_dict(self) -> dict[str, int]:
        """The counters as a dict."""
        return {name: getattr(self, name) for name in self.__slots__}  # type: ignore[attr-defined]


class ClockSync:
    """Maps unwrapped sensor time onto host time by the smallest delay seen (see the module doc).

    Parameters
    ----------
    drift
        How fast the offset may grow, seconds per second of sensor time (100 ppm).
    """

    def __init__(self, *, drift: float = 1e-4) -> None:
        self.drift = drift
        self._offset: float | None = None
        self._last_sensor = 0.0
        self._floor = -math.inf

    def stamp(self, sensor_s: float, host_s: float) -> float:
        """The host-clock stamp of a scan the sensor stamped ``sensor_s`` and the host received at ``host_s``."""
        sample = host_s - sensor_s
        if self._offset is None:
            self._offset = sample
        else:
            grown = self._offset + self.drift * max(0.0, sensor_s - self._last_sensor)
            self._offset = min(grown, sample)
        self._last_sensor = sensor_s
        stamp = max(sensor_s + self._offset, self._floor)
        self._floor = stamp
        return stamp

    def restart(self) -> None:
        """The sensor's clock restarted (a reconnection): forget the offset, keep stamps monotonic."""
        self._offset = None
        self._last_sensor = 0.0


class UrgDriver:
    """A Hokuyo URG-04LX (or another SCIP 2.0 URG) on a serial port.

    Parameters
    ----------
    port
        The device (``/dev/ttyACM0``), a pty path, or a pyserial URL.
    baudrate
        Serial speed (ignored by the USB URG-04LX and by ptys).
    timeout
        Seconds to wait for an answer, and the longest silence a stream tolerates.
    spec
        The laser's range limits for the scans (``range_min``, ``range_max``); the angles come
        from the sensor's ``PP`` answer.
    reconnect
        The back-off for getting the device back after a time-out or an unplug; ``None``:
        fail at once.
    clock
        The host clock the stamps are mapped onto, seconds.
    frame_id
        The scans' frame.

    Raises
    ------
    DeviceGone
        (on :meth:`open`) The port cannot be opened.
    DeviceTimeout
        (on :meth:`open`) Nothing answers the handshake.
    """

    def __init__(
        self,
        port: str,
        *,
        baudrate: int = 115200,
        timeout: float = 1.0,
        spec: LaserSpec = HOKUYO_URG04LX,
        reconnect: ReconnectPolicy | None = ReconnectPolicy(),
        clock: Callable[[], float] = time.time,
        frame_id: str = "laser",
    ) -> None:
        if not (timeout > 0 and math.isfinite(timeout)):
            raise ValueError(f"timeout must be a positive number of seconds, got {timeout}")
        self.port = str(port)
        self.baudrate = int(baudrate)
        self.timeout = float(timeout)
        self.spec = spec
        self.reconnect = reconnect
        self.clock = clock
        self.frame_id = frame_id
        self.stats = DriverStats()
        self.info: SensorInfo | None = None
        self._serial: Any = None
        self._frames = scip.FrameBuffer()
        self._unwrap = scip.TimestampUnwrapper()
        self._sync = ClockSync()
        self._stashed: scip.Response | None = None

    # ----------------------------------------------------------------- lifecycle
    def __enter__(self) -> "UrgDriver":
        self.open()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> Literal[False]:
        self.close()
        return False

    @property
    def is_open(self) -> bool:
        """True while the port is open."""
        return self._serial is not None

    def open(self) -> SensorInfo:
        """Open the port and shake hands; returns what the sensor said about itself."""
        self._connect()
        assert self.info is not None
        return self.info

    def close(self) -> None:
        """Switch the laser off (best effort) and close the port."""
        if self._serial is None:
            return
        try:
            self._send(scip.laser_off_command())
        except DriverError:
            pass
        self._close_port()

    # ----------------------------------------------------------------- commands
    def version(self) -> dict[str, str]:
        """``VV``: vendor, product, firmware, protocol, serial number."""
        return scip.parse_info(self._command(scip.version_command()))

    def parameters(self) -> dict[str, str]:
        """``PP``: model, distance limits, steps, rpm."""
        return scip.parse_info(self._command(scip.parameters_command()))

    def sensor_status(self) -> dict[str, str]:
        """``II``: laser state, motor speed, mode, bit rate, time, status."""
        return scip.parse_info(self._command(scip.status_command()))

    def laser_on(self) -> None:
        """``BM``: switch the laser on (already on is fine)."""
        self._command(scip.laser_on_command())

    def laser_off(self) -> None:
        """``QT``: switch the laser off."""
        self._command(scip.laser_off_command())

    def reset(self) -> None:
        """``RS``: laser off, settings back to their defaults."""
        self._command(scip.reset_command())

    def scan(self, *, encoding: int = 3, cluster: int = 1, start: int | None = None,
             end: int | None = None) -> LaserScan:
        """One scan (``GD``, or ``GS`` with ``encoding=2``); switches the laser on first when needed.

        Parameters
        ----------
        encoding
            3 (``GD``, up to 262 m) or 2 (``GS``, up to 4.095 m).
        cluster
            Adjacent steps grouped into one reading.
        start, end
            Step range; the sensor's ``AMIN``/``AMAX`` by default.
        """
        info = self._require_info()
        first, last = self._steps(info, start, end)
        command = scip.distance_command(start=first, end=last, cluster=cluster, encoding=encoding)
        expected = scip.expected_readings(first, last, cluster)

        def once() -> LaserScan:
            try:
                response = self._command(command)
            except ScipStatusError as err:
                if err.status != "10":
                    raise
                self.laser_on()
                response = self._command(command)
            return self._to_scan(response, encoding=encoding, expected=expected, start=first, cluster=cluster)

        return self._with_recovery(once)

    def stream(self, *, count: int | None = None, encoding: int = 3, cluster: int = 1, interval: int = 0,
               start: int | None = None, end: int | None = None,
               until: float | None = None) -> Iterator[LaserScan]:
        """Stream scans (``MD``, or ``MS`` with ``encoding=2``) until ``count`` scans or the caller stops.

        Damaged scans (bad check character, wrong shape) are counted in :attr:`stats` and
        skipped; garbage between scans is skipped; with a :attr:`reconnect` policy a silent or
        vanished device is reconnected and the stream restarted. Leaving the loop sends ``QT``.

        Parameters
        ----------
        count
            Scans to yield; ``None``: endless.
        encoding, cluster, start, end
            As for :meth:`scan`.
        interval
            Scans the sensor skips between two it sends (0..9).
        until
            A ``time.monotonic()`` deadline: the stream ends there (within one ``timeout``)
            whatever the sensor sends, scans, acknowledgements only or bad frames.

        Yields
        ------
        LaserScan
        """
        info = self._require_info()
        first, last = self._steps(info, start, end)
        command = scip.multi_distance_command(start=first, end=last, cluster=cluster, interval=interval,
                                              count=0, encoding=encoding)
        expected = scip.expected_readings(first, last, cluster)
        yielded = 0
        fruitless = 0  # reconnections in a row that brought no scan
        self._start_stream(command)
        try:
            while (count is None or yielded < count) and (until is None or time.monotonic() < until):
                try:
                    response = self._next_stream_response(command)
                except (DeviceGone, DeviceTimeout):
                    if self.reconnect is None or fruitless >= self.reconnect.attempts:
                        raise
                    fruitless += 1
                    self._recover()  # raises DeviceGone when the device does not come back
                    try:
                        self._start_stream(command)
                    except (DeviceGone, DeviceTimeout):
                        pass  # the next read fails the same way and brings us back here
                    continue
                if response is None or response.status != "99":
                    continue
                try:
                    scan = self._to_scan(response, encoding=encoding, expected=expected, start=first,
                                         cluster=cluster)
                except MalformedResponse:
                    self.stats.malformed += 1
                    continue
                yielded += 1
                fruitless = 0
                yield scan
        finally:
            self._stop_stream()

    # ----------------------------------------------------------------- internals: scans
    def _require_info(self) -> SensorInfo:
        if self._serial is None or self.info is None:
            raise DeviceGone(f"{self.port}: the driver is not open")
        return self.info

    @staticmethod
    def _steps(info: SensorInfo, start: int | None, end: int | None) -> tuple[int, int]:
        first = info.amin if start is None else int(start)
        last = info.amax if end is None else int(end)
        if not first <= last:
            raise ValueError(f"the end step ({last}) must not be before the start step ({first})")
        return first, last

    def _to_scan(self, response: scip.Response, *, encoding: int, expected: int, start: int,
                 cluster: int) -> LaserScan:
        data = scip.decode_distance(response, encoding=encoding, expected=expected)
        host = self.clock()
        sensor_s = self._unwrap.update(data.timestamp_ms) / 1000.0
        info = self._require_info()
        step = 2.0 * math.pi / info.ares
        c = max(1, cluster)
        self.stats.scans += 1
        return LaserScan(
            ranges=readings_to_ranges(data.values),
            angle_min=(start + (c - 1) / 2.0 - info.afrt) * step,
            angle_increment=c * step,
            range_min=self.spec.range_min,
            range_max=self.spec.range_max,
            stamp=self._sync.stamp(sensor_s, host),
            frame_id=self.frame_id,
        )

    def _start_stream(self, command: scip.Command) -> None:
        response = self._exchange(command)
        if response.status == "99":  # the acknowledgement was lost: this is already a scan
            self._stashed = response
            return
        self._check_status(response)

    def _next_stream_response(self, command: scip.Command) -> scip.Response | None:
        if self._stashed is not None:
            response, self._stashed = self._stashed, None
            return response
        try:
            response = self._read_response(command, timeout=self.timeout)
        except ChecksumError:
            self.stats.checksum_errors += 1
            return None
        except MalformedResponse:
            self.stats.malformed += 1
            return None
        if response.status not in ("99", "98", "00"):
            self._check_status(response)
        return response

    def _stop_stream(self) -> None:
        if self._serial is None:
            return
        try:
            self._exchange(scip.laser_off_command(), timeout=min(self.timeout, 1.0))
        except DriverError:
            pass

    # ----------------------------------------------------------------- internals: I/O
    def _connect(self) -> None:
        import serial  # the hardware extra

        self._close_port()
        try:
            port = serial.serial_for_url(self.port, baudrate=self.baudrate, timeout=_READ_SLICE,
                                         write_timeout=self.timeout)
        except (serial.SerialException, OSError, ValueError) as err:
            raise DeviceGone(f"{self.port}: cannot open: {err}") from err
        self._serial = port
        self._frames.clear()
        self._stashed = None
        self._unwrap.reset()
        self._sync.restart()
        try:
            self._handshake()
        except BaseException:
            self._close_port()
            raise

    def _handshake(self) -> None:
        try:
            port = self._serial
            port.reset_input_buffer()
        except OSError as err:
            raise DeviceGone(f"{self.port}: {err}") from err
        # A stream left running by an earlier client is stopped; a SCIP 1.1 sensor may not
        # answer QT in a form we read, so its silence is not an error here.
        try:
            self._exchange(scip.laser_off_command(), timeout=min(self.timeout, 0.5))
        except (DeviceTimeout, ScipError):
            pass
        try:
            self._exchange(scip.scip2_command())
        except ScipError:
            pass
        self.info = SensorInfo(
            version=scip.parse_info(self._command(scip.version_command())),
            parameters=scip.parse_info(self._command(scip.parameters_command())),
            status=scip.parse_info(self._command(scip.status_command())),
        )
        problem = implausible_parameters(self.info)
        if problem:
            raise MalformedResponse(f"{self.port}: implausible sensor parameters: {problem}")

    def _close_port(self) -> None:
        port, self._serial = self._serial, None
        if port is not None:
            try:
                port.close()
            except Exception:  # noqa: BLE001 - a vanished device may fail to close; it is gone anyway
                pass

    def _recover(self) -> None:
        """Reconnect with the back-off of :attr:`reconnect`; raises :class:`DeviceGone` when it fails."""
        assert self.reconnect is not None
        self._close_port()
        last: BaseException | None = None
        for delay in self.reconnect.delays():
            time.sleep(delay)  # the back-off itself, not a synchronisation
            try:
                self._connect()
            except (DeviceGone, DeviceTimeout, ScipError) as err:
                last = err
                continue
            self.stats.reconnects += 1
            return
        raise DeviceGone(
            f"{self.port}: the device did not come back after {self.reconnect.attempts} attempts ({last})"
        ) from last

    def _with_recovery(self, operation: Callable[[], LaserScan]) -> LaserScan:
        try:
            return operation()
        except (DeviceGone, DeviceTimeout):
            if self.reconnect is None:
                raise
            self._recover()
            return operation()

    def _send(self, command: scip.Command) -> None:
        import serial

        if self._serial is None:
            raise DeviceGone(f"{self.port}: the driver is not open")
        try:
            self._serial.write(command.encode())
        except serial.SerialTimeoutException as err:
            raise DeviceTimeout(f"{self.port}: cannot send {command.name}: {err}") from err
        except (serial.SerialException, OSError) as err:
            self._close_port()
            raise DeviceGone(f"{self.port}: gone while sending {command.name}: {err}") from err

    def _fill(self, deadline: float, command: scip.Command) -> None:
        import serial

        if time.monotonic() >= deadline:
            self.stats.timeouts += 1
            raise DeviceTimeout(f"{self.port}: no answer to {command.name} within {self.timeout:g} s")
        port = self._serial
        if port is None:
            raise DeviceGone(f"{self.port}: the driver is not open")
        try:
            waiting = port.in_waiting
            data = port.read(waiting if waiting else 1)
        except (serial.SerialException, OSError) as err:
            self._close_port()
            raise DeviceGone(f"{self.port}: the device went away: {err}") from err
        if data:
            self._frames.feed(data)

    def _read_response(self, command: scip.Command, *, timeout: float) -> scip.Response:
        """The next response to ``command``; frames before it (garbage, stale answers) are skipped."""
        deadline = time.monotonic() + timeout
        while True:
            frame = self._frames.next_frame()
            if frame is None:
                self._fill(deadline, command)
                continue
            response, skipped = scip.find_response(frame, command)
            if response is not None:
                self.stats.garbage_bytes += skipped
                return response
            try:
                scip.parse_response(frame)
                self.stats.stale_responses += 1  # a whole answer to something else (a stream's tail)
            except ScipError:
                self.stats.garbage_bytes += skipped

    def _exchange(self, command: scip.Command, *, timeout: float | None = None) -> scip.Response:
        self._send(command)
        return self._read_response(command, timeout=self.timeout if timeout is None else timeout)

    def _check_status(self, response: scip.Response) -> None:
        if not scip.is_ok(response.command, response.status):
            self.stats.status_errors += 1
            raise ScipStatusError(response.command, response.status,
                                  scip.status_meaning(response.command, response.status))

    def _command(self, command: scip.Command) -> scip.Response:
        try:
            response = self._exchange(command)
        except ChecksumError:
            self.stats.checksum_errors += 1
            raise
        self._check_status(response)
        return response

