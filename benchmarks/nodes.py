"""Messages between two processes on loopback: rate and latency per topic, and the launched demo.

Part 1: a publisher process sends laser scans (682 beams) at 10 Hz, 640x480 mono8 images at
15 Hz and 400x400 occupancy grids at 1 Hz for ``--seconds`` seconds, through seeknav's
transport (CDR via the rosbags typestore, rmw_zenoh's keys and attachment); this process
receives them and measures the latency from the attachment's source time to the decoded
message (one machine, one clock). The peer is the same payload as raw bytes on a plain Zenoh
publisher (no CDR, no decoding), in the same run: the floor of the transport. A second pass
sends scans as fast as the publisher can, for the rate.

Part 2 (``--demo-seeds N``): ``seeknav launch demo`` (four processes) beside the in-process
``seeknav demo`` on seeds 0..N-1: successes, and whether both give the same result.

Writes benchmarks/results/nodes.json and nodes.md.

    python benchmarks/nodes.py [--seconds 10] [--demo-seeds 10]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

import common  # noqa: F401  (one thread)
import numpy as np

from seeknav.io.atomic import write_text_atomic

RESULTS = Path(__file__).resolve().parent / "results"
STREAMS = {  # name: (topic, rate Hz)
    "scan": ("/bench/scan", 10.0),
    "image": ("/bench/image", 15.0),
    "map": ("/bench/map", 1.0),
}


def _messages() -> dict[str, tuple[str, object]]:
    from seeknav.io import ros_msgs as R
    from seeknav.robot import CameraFrame
    from seeknav.sensors.camera import PinholeCamera
    from seeknav.sensors.laser import HOKUYO_URG04LX
    from seeknav.slam.grid import OccupancyGrid

    rng = np.random.default_rng(0)
    cam = PinholeCamera.from_fov(640, 480, hfov_deg=60.0)
    grid = OccupancyGrid(resolution=0.05, origin=(0.0, 0.0), shape=(400, 400))
    grid.logodds[:] = rng.uniform(-3, 3, grid.shape).astype(np.float32)
    return {
        "scan": ("sensor_msgs/msg/LaserScan", R.scan_msg(HOKUYO_URG04LX.scan(rng.uniform(0.1, 4.0, 682), stamp=1.0))),
        "image": ("sensor_msgs/msg/Image",
                  R.image_msg(CameraFrame(1.0, rng.integers(0, 256, (480, 640), dtype=np.uint8), cam))),
        "map": ("nav_msgs/msg/OccupancyGrid", R.occupancy_grid_msg(1.0, grid)),
    }


def publish(endpoint: str, seconds: float, mode: str) -> None:
    """The publisher process: ``mode`` is ``seeknav``, ``raw`` or ``flood`` (scans, no pause)."""
    from seeknav.io.ros_msgs import typestore
    from seeknav.nodes.transport import Context, ZenohSettings

    msgs = _messages()
    store = typestore()
    with Context(ZenohSettings(listen=(endpoint,), router=None)) as ctx:
        node = ctx.node("bench_publisher")
        time.sleep(1.5)  # let the subscriber connect
        if mode == "flood":
            pub = node.publisher(STREAMS["scan"][0], msgs["scan"][0])
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                pub.publish(msgs["scan"][1])
            return
        pubs, raws = {}, {}
        for name, (topic, _) in STREAMS.items():
            msgtype, msg = msgs[name]
            if mode == "seeknav":
                pubs[name] = node.publisher(topic, msgtype)
            else:
                pubs[name] = ctx.session.declare_publisher(f"raw{topic}")
                raws[name] = bytes(store.serialize_cdr(msg, msgtype))
        start = time.monotonic()
        due = {name: start for name in STREAMS}
        while time.monotonic() - start < seconds:
            now = time.monotonic()
            for name, (_, rate) in STREAMS.items():
                if now >= due[name]:
                    due[name] += 1.0 / rate
                    if mode == "seeknav":
                        pubs[name].publish(msgs[name][1])
                    else:
                        pubs[name].put(raws[name], attachment=time.time_ns().to_bytes(8, "little"))
            time.sleep(0.001)


def measure(seconds: float, mode: str) -> dict[str, dict[str, float]]:
    from seeknav.nodes.launch import free_port
    from seeknav.nodes.transport import Context, ZenohSettings

    endpoint = f"tcp/127.0.0.1:{free_port()}"
    msgs = _messages()
    lat: dict[str, list[float]] = {name: [] for name in STREAMS}
    peer = subprocess.Popen([sys.executable, __file__, "--publish", endpoint, "--seconds", str(seconds),
                             "--mode", mode])
    try:
        with Context(ZenohSettings(connect=(endpoint,), router=None)) as ctx:
            node = ctx.node("bench_subscriber")
            if mode == "seeknav" or mode == "flood":
                names = ["scan"] if mode == "flood" else list(STREAMS)
                for name in names:
                    def on(item, name=name):
                        lat[name].append((time.time_ns() - item.source_ns) / 1e6)
                    node.subscription(STREAMS[name][0], msgs[name][0], callback=on, drop_stale=False)
            else:
                for name, (topic, _) in STREAMS.items():
                    def on_raw(sample, name=name):
                        sent = int.from_bytes(bytes(sample.attachment.to_bytes()), "little")
                        bytes(sample.payload.to_bytes())
                        lat[name].append((time.time_ns() - sent) / 1e6)
                    ctx.session.declare_subscriber(f"raw{topic}", on_raw)
            peer.wait(timeout=seconds + 60)
            time.sleep(0.5)
    finally:
        if peer.poll() is None:
            peer.kill()
    out = {}
    for name, values in lat.items():
        if not values:
            continue
        out[name] = {"messages": len(values), "per_s": round(len(values) / seconds, 1),
                     "median_ms": round(statistics.median(values), 3),
                     "p95_ms": round(float(np.percentile(values, 95)), 3), "max_ms": round(max(values), 3)}
    return out


def demo_comparison(seeds: int) -> dict:
    import json
    import tempfile

    rows = []
    for seed in range(seeds):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "seeknav", "launch", "demo", "--out", f"{tmp}/l",
                                       "--seed", str(seed), "--json"], capture_output=True, text=True)
            t1 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "seeknav", "demo", "--out", f"{tmp}/d", "--seed", str(seed),
                                    "--json"], capture_output=True, text=True)
            t2 = time.perf_counter()
            a = json.loads((Path(tmp) / "l" / "report.json").read_text())
            b = json.loads((Path(tmp) / "d" / "report.json").read_text())
            same_trace = json.loads((Path(tmp) / "l" / "trace.json").read_text()) == \
                json.loads((Path(tmp) / "d" / "trace.json").read_text())
        rows.append({"seed": seed, "launch_success": a["success"], "demo_success": b["success"],
                     "same_visits": a["visited"] == b["visited"], "same_trace": same_trace,
                     "same_words": [u["text"] for u in a["spoken"]] == [u["text"] for u in b["spoken"]],
                     "launch_sim_s": a["simulated_s"], "demo_sim_s": b["simulated_s"],
                     "launch_wall_s": round(t1 - t0, 1), "demo_wall_s": round(t2 - t1, 1)})
        print(rows[-1], flush=True)
    return {"rows": rows, "launch_successes": sum(r["launch_success"] for r in rows),
            "demo_successes": sum(r["demo_success"] for r in rows),
            "same_result": sum(r["same_visits"] and r["launch_success"] == r["demo_success"] for r in rows),
            "same_trace": sum(r["same_trace"] for r in rows)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--demo-seeds", type=int, default=10)
    ap.add_argument("--publish", metavar="ENDPOINT", help=argparse.SUPPRESS)
    ap.add_argument("--mode", default="seeknav", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.publish:
        publish(args.publish, args.seconds, args.mode)
        return
    result = {"machine": common.machine(), "seconds": args.seconds,
              "seeknav": measure(args.seconds, "seeknav"), "raw_zenoh": measure(args.seconds, "raw"),
              "flood": measure(min(args.seconds, 5.0), "flood")}
    if args.demo_seeds:
        result["demo"] = demo_comparison(args.demo_seeds)
    common.write_result(RESULTS / "nodes.json", result)
    lines = ["| topic | rate sent | received/s | median latency | p95 | raw Zenoh median (peer) |",
             "|---|---|---|---|---|---|"]
    for name, (_, rate) in STREAMS.items():
        s, r = result["seeknav"].get(name), result["raw_zenoh"].get(name)
        if s and r:
            lines.append(f"| {name} | {rate:g} Hz | {s['per_s']} | {s['median_ms']} ms | {s['p95_ms']} ms | "
                         f"{r['median_ms']} ms |")
    f = result["flood"].get("scan")
    if f:
        lines.append(f"\nScans as fast as one publisher sends them: {f['per_s']} per second received "
                     f"(median latency {f['median_ms']} ms).")
    if "demo" in result:
        d = result["demo"]
        lines.append(f"\n`seeknav launch demo` succeeded on {d['launch_successes']}/{len(d['rows'])} seeds, "
                     f"`seeknav demo` on {d['demo_successes']}/{len(d['rows'])}; same result (success and "
                     f"landmarks visited) on {d['same_result']}/{len(d['rows'])}, the same tick-by-tick trace on "
                     f"{d['same_trace']}/{len(d['rows'])}.")
    write_text_atomic(RESULTS / "nodes.md", "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
