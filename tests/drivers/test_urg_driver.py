"""The URG-04LX driver against the emulator on a real pseudo-terminal: real bytes, real faults."""

import math
import threading
import time

import numpy as np
import pytest

from seeknav.drivers.emulator import OUT_OF_RANGE_CODE, UrgEmulator, ranges_to_readings, sequence_source
from seeknav.drivers.errors import DeviceGone, DeviceTimeout, DriverError, ScipStatusError
from seeknav.drivers.scip import TIMESTAMP_MODULUS
from seeknav.drivers.urg import ClockSync, ReconnectPolicy, UrgDriver, readings_to_ranges
from seeknav.sensors.laser import HOKUYO_URG04LX

pytest.importorskip("serial")

N = HOKUYO_URG04LX.n_beams
WAIT = 20.0  # seconds: generous, for a loaded 2-core CI machine


def counting_source():
    """Each scan is different: beam 0 carries the scan's index (in mm above 20)."""
    rng = np.random.default_rng(3)
    base = rng.uniform(0.3, 3.5, N)
    k = [0]

    def source():
        r = base.copy()
        r[0] = (20 + k[0] % 3000) / 1000.0
        k[0] += 1
        return r

    return source


def index_of(scan):
    return int(round(scan.ranges[0] * 1000)) - 20


class Recorder:
    def __init__(self):
        self.sent = []
        self.lock = threading.Lock()

    def __call__(self, sent):
        with self.lock:
            self.sent.append(sent)

    def intact_indices(self):
        with self.lock:
            return [int(s.values[0]) - 20 for s in self.sent if s.intact]


def test_handshake_reports_the_urg04lx_and_scans_have_its_geometry():
    ranges = np.full(N, 2.0)
    ranges[:6] = [0.0, np.nan, 0.015, np.inf, 1.2344, 5.0]
    with UrgEmulator(sequence_source([ranges]), speed=None) as emu, UrgDriver(emu.port, timeout=WAIT) as laser:
        info = laser.info
        assert info.version["PROT"] == "SCIP 2.0" and info.parameters["MODL"].startswith("URG-04LX")
        assert (info.amin, info.amax, info.afrt, info.ares) == (44, 725, 384, 1024)
        scan = laser.scan()
        assert emu.commands[:5] == ["QT", "SCIP2.0", "VV", "PP", "II"]
        assert "BM" in emu.commands  # GD found the laser off and switched it on
    assert len(scan) == N and scan.frame_id == "laser"
    assert math.isclose(scan.angle_min, HOKUYO_URG04LX.angle_min) and math.isclose(
        scan.angle_increment, HOKUYO_URG04LX.angle_increment)
    assert scan.range_min == HOKUYO_URG04LX.range_min and scan.range_max == HOKUYO_URG04LX.range_max
    # error codes (no echo, too close, nothing in range) -> 0.0; 5.0 m is a real (no-return) reading
    np.testing.assert_array_equal(scan.ranges[:6], [0.0, 0.0, 0.0, 0.0, 1.234, 5.0])
    assert not scan.valid_mask()[:4].any() and scan.valid_mask()[4] and scan.no_return_mask()[5]


def test_two_character_encoding_and_clusters():
    ranges = np.linspace(0.5, 3.9, N)
    with UrgEmulator(sequence_source([ranges]), speed=None) as emu, UrgDriver(emu.port, timeout=WAIT) as laser:
        gs = laser.scan(encoding=2)
        clustered = laser.scan(cluster=2)
        part = next(laser.stream(count=1, start=384, end=393, encoding=2))
    np.testing.assert_allclose(gs.ranges, np.round(ranges * 1000) / 1000, atol=1e-12)
    assert len(clustered) == N // 2
    np.testing.assert_allclose(clustered.ranges, (np.round(ranges * 1000) / 1000)[0::2])  # the nearer of two
    assert math.isclose(clustered.angle_increment, 2 * HOKUYO_URG04LX.angle_increment)
    assert len(part) == 10 and math.isclose(part.angle_min, 0.0, abs_tol=1e-12)  # step 384 is straight ahead


def test_an_error_status_is_a_typed_exception_with_its_meaning():
    with UrgEmulator(sequence_source([np.ones(N)]), speed=None) as emu, UrgDriver(emu.port, timeout=WAIT) as laser:
        with pytest.raises(ScipStatusError) as info:
            laser.scan(start=0, end=800)
        laser.laser_on()
        laser.laser_on()  # "02": already on, not an error
    assert info.value.command == "GD" and info.value.status == "04"
    assert info.value.meaning == "the end step is out of range"


def test_stream_decodes_every_scan_in_order():
    rec = Recorder()
    with UrgEmulator(counting_source(), speed=None, on_scan=rec) as emu, \
            UrgDriver(emu.port, timeout=WAIT) as laser:
        scans = list(laser.stream(count=200))
        assert emu.commands[-1] == "QT"  # leaving the loop stopped the stream
    assert [index_of(s) for s in scans] == rec.intact_indices()[:200] == list(range(200))
    stamps = np.array([s.stamp for s in scans])
    assert np.all(np.diff(stamps) >= 0)
    assert laser.stats.scans == 200 and laser.stats.checksum_errors == 0 and laser.stats.garbage_bytes == 0


def _stream_with_fault(inject, *, scans=120, at=40):
    rec = Recorder()
    with UrgEmulator(counting_source(), speed=None, on_scan=rec, rng=np.random.default_rng(5)) as emu, \
            UrgDriver(emu.port, timeout=WAIT) as laser:
        got = []
        for scan in laser.stream(count=scans):
            got.append(index_of(scan))
            if len(got) == at:
                inject(emu)
    return got, rec, laser.stats


def test_a_garbage_burst_between_scans_loses_nothing():
    got, rec, stats = _stream_with_fault(lambda emu: emu.inject_garbage(500))
    assert got == list(range(len(got)))  # every scan, in order
    assert stats.garbage_bytes >= 100


def test_garbage_inside_a_scan_loses_that_scan_only():
    got, rec, stats = _stream_with_fault(lambda emu: emu.inject_garbage(300, inside=True))
    damaged = [int(s.values[0]) - 20 for s in rec.sent if not s.intact]
    assert len(damaged) == 1
    assert got == [k for k in range(len(got) + 1) if k != damaged[0]][: len(got)]
    assert stats.checksum_errors + stats.malformed >= 1


def test_a_bad_check_character_drops_that_scan_and_the_next_one_arrives():
    got, rec, stats = _stream_with_fault(lambda emu: emu.corrupt_next_checksum())
    damaged = [int(s.values[0]) - 20 for s in rec.sent if not s.intact]
    assert len(damaged) == 1 and damaged[0] not in got
    assert got == [k for k in range(len(got) + 1) if k != damaged[0]][: len(got)]
    assert stats.checksum_errors == 1


def test_a_silent_device_times_out():
    with UrgEmulator(sequence_source([np.ones(N)]), speed=None) as emu, \
            UrgDriver(emu.port, timeout=0.5, reconnect=None) as laser:
        emu.stop_responding()
        started = time.monotonic()
        with pytest.raises(DeviceTimeout):
            laser.scan()
        assert time.monotonic() - started < 10
        stream = laser.stream()
        emu.resume_responding()
        next(stream)
        emu.stop_responding()
        with pytest.raises(DeviceTimeout):
            for _ in stream:
                pass
    assert laser.stats.timeouts >= 2


def test_unplug_and_replug_the_stream_goes_on(tmp_path):
    link = tmp_path / "ttyURG"
    rec = Recorder()
    policy = ReconnectPolicy(attempts=20, initial_delay=0.05, max_delay=0.5)
    with UrgEmulator(counting_source(), speed=5.0, link=link, on_scan=rec) as emu, \
            UrgDriver(str(link), timeout=2.0, reconnect=policy) as laser:
        stamps = []
        for scan in laser.stream(count=40):
            stamps.append(scan.stamp)
            if len(stamps) == 10:
                emu.unplug(downtime=0.3)
        assert emu.unplugs == 1 and emu.plugged.is_set()
    assert laser.stats.reconnects == 1
    assert np.all(np.diff(stamps) >= 0)
    assert not link.exists()  # the emulator cleaned up


def test_a_device_that_never_comes_back_is_gone_after_a_bounded_back_off(tmp_path):
    link = tmp_path / "ttyURG"
    policy = ReconnectPolicy(attempts=3, initial_delay=0.05, max_delay=0.1)
    with UrgEmulator(counting_source(), speed=None, link=link) as emu, \
            UrgDriver(str(link), timeout=2.0, reconnect=policy) as laser:
        stream = laser.stream()
        next(stream)
        emu.unplug(downtime=None)
        started = time.monotonic()
        with pytest.raises(DeviceGone, match="did not come back after 3 attempts"):
            for _ in stream:
                pass
        assert time.monotonic() - started < WAIT


def test_a_missing_port_is_device_gone(tmp_path):
    with pytest.raises(DeviceGone):
        UrgDriver(str(tmp_path / "nothing"), timeout=0.5).open()
    assert issubclass(DeviceGone, DriverError) and issubclass(DeviceTimeout, TimeoutError)


def test_stamps_cross_the_24_bit_wrap_without_a_jump():
    host = iter(1000.0 + 0.1 * np.arange(1000))
    with UrgEmulator(counting_source(), speed=None, start_timestamp_ms=TIMESTAMP_MODULUS - 250) as emu, \
            UrgDriver(emu.port, timeout=WAIT, clock=lambda: next(host)) as laser:
        stamps = np.array([s.stamp for s in laser.stream(count=8)])
    np.testing.assert_allclose(np.diff(stamps), 0.1, atol=1e-6)


def test_clock_sync_follows_the_sensor_clock_not_the_jitter():
    rng = np.random.default_rng(0)
    sensor = 0.1 * np.arange(200)
    host = 50.0 + sensor + rng.uniform(0.0, 0.03, sensor.size)  # USB delay and jitter
    sync = ClockSync()
    stamps = np.array([sync.stamp(s, h) for s, h in zip(sensor, host)])
    assert np.all(stamps <= host + 1e-12)  # never ahead of the host clock
    assert np.all(np.diff(stamps) >= 0)
    # the sensor's spacing: the 30 ms of jitter shrink to the filter's small steps
    np.testing.assert_allclose(np.diff(stamps[100:]), 0.1, atol=1e-3)
    assert np.std(stamps[100:] - sensor[100:]) < 1e-3 < np.std(host - sensor)


def test_readings_conversion_and_emulator_encoding_agree():
    r = np.array([0.0, 0.019, 0.02, 1.5, 5.6, 5.601, np.inf, np.nan])
    mm = ranges_to_readings(r)
    assert mm.tolist() == [1, 1, 20, 1500, 5600, OUT_OF_RANGE_CODE, OUT_OF_RANGE_CODE, 1]
    np.testing.assert_array_equal(readings_to_ranges(mm), [0, 0, 0.02, 1.5, 5.6, 0, 0, 0])


def test_emulator_stop_joins_its_thread():
    emu = UrgEmulator(sequence_source([np.ones(N)]), speed=1.0).start()
    thread = emu._thread
    assert thread.is_alive()
    emu.stop()
    assert not thread.is_alive() and emu.error is None and emu.pty_path is None
