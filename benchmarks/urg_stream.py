"""The URG-04LX driver on a long MD stream from the emulator, clean and with injected faults.

The target of issue 9: the driver decodes a full 682-beam MD stream at 10 Hz for 10 minutes
of *emulated* time (6000 scans) with no lost scan, and recovers within one scan period from
an injected garbage burst and from a checksum error.

The emulator (``seeknav.drivers.emulator.UrgEmulator``, ``speed=None``: each scan is sent as
soon as the reader took the previous one, emulated time advancing 100 ms a scan) runs on a
real pseudo-terminal in a thread of this process, fed by the simulator (``lab-five-goals``,
range noise and dropouts on, so every scan differs); the driver (``seeknav.drivers.urg``)
reads it through pyserial. Every scan the driver yields is compared, bit for bit, with the
readings the emulator put on the wire, in order:

1. **clean**: 6000 scans, no fault. Lost scans must be 0.
2. **faults**: a garbage burst between two scans (500 random bytes, line feeds included),
   garbage inside a scan (300 bytes) and a wrong check character, each injected ``--faults``
   times, one every 50 scans. A damaged scan is dropped by design; the recovery is the
   number of scan periods from the damaged scan (or the burst) to the next scan decoded,
   which must be at most 1, with no intact scan lost.
3. **decoding**: seeknav's frame decoding (check characters and vectorised 3-character
   decoding) beside a straightforward pure-Python decoder (per-character loop, as in
   Hokuyo's sample code), on the same frames, one thread.

Writes ``benchmarks/results/urg_stream.json`` and ``urg_stream.md``.

Usage::

    .venv/bin/python benchmarks/urg_stream.py [--minutes 10] [--faults 10] [--seed 0]
"""

from __future__ import annotations

import common  # noqa: F401  (one thread for numba, OpenMP and BLAS)

import argparse  # noqa: E402
import collections  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from common import RESULTS_DIR, machine, write_result  # noqa: E402
from seeknav.drivers import scip  # noqa: E402
from seeknav.drivers.emulator import UrgEmulator, simulation_source  # noqa: E402
from seeknav.drivers.urg import UrgDriver, readings_to_ranges  # noqa: E402
from seeknav.io.atomic import write_text_atomic  # noqa: E402
from seeknav.sim.scenario import load_scenario  # noqa: E402
from seeknav.sim.simulator import Simulation  # noqa: E402

RESULTS = RESULTS_DIR / "urg_stream.json"
TABLE = RESULTS_DIR / "urg_stream.md"
PERIOD = 0.1


class Ledger:
    """What the emulator sent, matched in order against what the driver yields."""

    def __init__(self) -> None:
        self.sent: collections.deque = collections.deque()
        self.lock = threading.Lock()
        self.damaged: list[int] = []
        self.lost_intact: list[int] = []
        self.recovery_periods: list[int] = []
        self.received = 0
        self.mismatched = 0
        self._last_index = -1

    def on_scan(self, sent) -> None:
        with self.lock:
            self.sent.append(sent)

    def match(self, ranges: np.ndarray) -> None:
        """Pop sent scans up to the one equal to ``ranges``; account for the skipped ones."""
        skipped = []
        while True:
            with self.lock:
                sent = self.sent.popleft() if self.sent else None
            if sent is None:
                self.mismatched += 1  # yielded something never sent
                return
            if np.array_equal(readings_to_ranges(sent.values), ranges):
                break
            skipped.append(sent)
        for s in skipped:
            (self.damaged if not s.intact else self.lost_intact).append(s.index)
        if skipped:
            self.recovery_periods.append(sent.index - skipped[0].index)
        self.received += 1
        self._last_index = sent.index


def run_stream(*, scans: int, faults: int, seed: int) -> dict:
    sim = Simulation(load_scenario("lab-five-goals"), seed=seed)
    ledger = Ledger()
    plan = []
    if faults:
        kinds = ["garbage", "garbage-inside", "checksum"]
        plan = [(50 * (k + 1), kinds[k % 3]) for k in range(3 * faults)]
    injected = collections.Counter()
    between_positions = []
    rng = np.random.default_rng(seed)
    with UrgEmulator(simulation_source(sim.robot), speed=None, on_scan=ledger.on_scan, rng=rng) as emu, \
            UrgDriver(emu.port, timeout=5.0) as laser:
        started = time.perf_counter()
        todo = list(plan)
        for k, scan in enumerate(laser.stream(count=scans)):
            ledger.match(scan.ranges)
            if todo and k + 1 == todo[0][0]:
                _, kind = todo.pop(0)
                injected[kind] += 1
                if kind == "garbage":
                    between_positions.append(emu.scans_sent)
                    emu.inject_garbage(500)
                elif kind == "garbage-inside":
                    emu.inject_garbage(300, inside=True)
                else:
                    emu.corrupt_next_checksum()
        wall = time.perf_counter() - started
        stats = laser.stats.as_dict()
        sent_total = emu.scans_sent
    received = ledger.received
    return {
        "scans_requested": scans,
        "scans_decoded": received,
        "emulated_s": round(ledger._last_index * PERIOD + PERIOD, 3),
        "wall_s": round(wall, 3),
        "speedup_vs_real_time": round((ledger._last_index + 1) * PERIOD / wall, 1),
        "scans_per_s": round(received / wall, 1),
        "sent_by_emulator": sent_total,
        "faults_injected": dict(injected),
        "scans_damaged_on_purpose": len(ledger.damaged),
        "intact_scans_lost": len(ledger.lost_intact),
        "recovery_periods_max": max(ledger.recovery_periods, default=0),
        "recovery_periods": dict(collections.Counter(ledger.recovery_periods)),
        "yielded_but_never_sent": ledger.mismatched,
        "driver": stats,
    }


def python_reference_decode(frame: bytes) -> tuple[int, list[int]]:
    """A straightforward decoder: split lines, check each sum, decode 3 characters at a time."""
    lines = frame.rstrip(b"\n").split(b"\n")
    status = lines[1]
    if (sum(status[:2]) & 0x3F) + 0x30 != status[2]:
        raise ValueError("status checksum")
    data = b""
    for line in lines[2:]:
        body, check = line[:-1], line[-1]
        if (sum(body) & 0x3F) + 0x30 != check:
            raise ValueError("checksum")
        data += body
    stamp_chars, payload = data[:4], data[4:]
    stamp = 0
    for c in stamp_chars:
        stamp = (stamp << 6) | (c - 0x30)
    values = []
    for i in range(0, len(payload), 3):
        v = 0
        for c in payload[i : i + 3]:
            v = (v << 6) | (c - 0x30)
        values.append(v)
    return stamp, values


def decoding(*, frames: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    values = [rng.integers(20, 5600, 682) for _ in range(frames)]
    wire = [scip.encode_distance(b"MD0044072501000", "99", 100 * k, v, encoding=3)[:-1] for k, v in enumerate(values)]
    t0 = time.perf_counter()
    ours = [scip.decode_distance(scip.parse_response(f), encoding=3, expected=682) for f in wire]
    t1 = time.perf_counter()
    ref = [python_reference_decode(f) for f in wire]
    t2 = time.perf_counter()
    assert all(o.values.tolist() == r[1] and o.timestamp_ms == r[0] for o, r in zip(ours, ref))
    seeknav_us = (t1 - t0) / frames * 1e6
    reference_us = (t2 - t1) / frames * 1e6
    return {"frames": frames, "seeknav_us_per_scan": round(seeknav_us, 1),
            "python_reference_us_per_scan": round(reference_us, 1),
            "speedup": round(reference_us / seeknav_us, 2)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--minutes", type=float, default=10.0, help="emulated minutes of the clean stream")
    parser.add_argument("--faults", type=int, default=10, help="faults of each kind in the fault run")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    scans = int(round(args.minutes * 60 / PERIOD))
    clean = run_stream(scans=scans, faults=0, seed=args.seed)
    faulty = run_stream(scans=50 * 3 * args.faults + 100, faults=args.faults, seed=args.seed + 1)
    dec = decoding(frames=500, seed=args.seed)
    ok = (clean["intact_scans_lost"] == 0 and clean["scans_decoded"] == scans and faulty["intact_scans_lost"] == 0
          and faulty["recovery_periods_max"] <= 1 and faulty["yielded_but_never_sent"] == 0
          and faulty["scans_damaged_on_purpose"] == 2 * args.faults)
    payload = {"benchmark": "urg_stream", "machine": machine(), "seed": args.seed, "clean": clean,
               "faults": faulty, "decoding": dec, "target_met": ok}
    write_result(RESULTS, payload)
    m = payload["machine"]
    table = [
        "# URG-04LX driver on an emulated MD stream",
        "",
        f"Machine: {m['platform']}, {m['cpu']}, {m['cpu_count']} CPUs; emulator and driver in one process "
        f"(a pty between them). Seed {args.seed}. Target met: **{ok}**.",
        "",
        "| run | scans decoded | emulated time | wall time | x real time | intact scans lost | damaged on purpose "
        "| recovery (scan periods, max) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, r in (("clean", clean), ("faults", faulty)):
        table.append(f"| {name} | {r['scans_decoded']} | {r['emulated_s']:.0f} s | {r['wall_s']:.1f} s | "
                     f"{r['speedup_vs_real_time']:.0f} | {r['intact_scans_lost']} | {r['scans_damaged_on_purpose']} | "
                     f"{r['recovery_periods_max']} |")
    table += [
        "",
        f"Faults: {faulty['faults_injected']}; driver counters: {faulty['driver']}.",
        "",
        "| decoder | us per 682-beam MD frame | ratio |",
        "|---|---|---|",
        f"| seeknav scip (checksums + numpy decode) | {dec['seeknav_us_per_scan']} | 1.00 |",
        f"| pure-Python reference loop | {dec['python_reference_us_per_scan']} | {dec['speedup']:.2f} |",
        "",
    ]
    write_text_atomic(TABLE, "\n".join(table))
    print("\n".join(table))


if __name__ == "__main__":
    main()
