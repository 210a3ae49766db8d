"""Class 2 of issue 20: every file a command reads goes through one bounded reading layer.

A named pipe, a device, a symbolic link loop, a decompression bomb without a newline, a scan
line claiming a million beams or a range of 1e12 m, an image header claiming 10^10 pixels:
each command ends at once with exit 2 and one line naming the file (and the field), without
blocking, decompressing or allocating what the input claims.
"""

from __future__ import annotations

import bz2
import gzip
import lzma
import math
import os
import struct
import zlib

import numpy as np
import pytest

from seeknav.geometry import Pose2
from seeknav.io.carmen import format_robotlaser1
from seeknav.io.images import image_size
from seeknav.limits import MAX_BEAMS, MAX_PIXELS
from seeknav.sensors.laser import LaserScan


def _robotlaser(n: int, range_max: float) -> str:
    scan = LaserScan(ranges=np.full(n, 2.0), angle_min=-math.pi / 2, angle_increment=math.pi / (n - 1),
                     range_min=0.0, range_max=range_max, stamp=1.0)
    return format_robotlaser1(scan, Pose2(), Pose2())


def _png_header(w: int, h: int) -> bytes:
    ihdr = struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)
    chunk = struct.pack(">I", len(ihdr)) + b"IHDR" + ihdr + struct.pack(">I", zlib.crc32(b"IHDR" + ihdr))
    idat = zlib.compress(b"\x00" * 1000)
    return (b"\x89PNG\r\n\x1a\n" + chunk + struct.pack(">I", len(idat)) + b"IDAT" + idat + b"\0\0\0\0"
            + b"\0\0\0\0IEND\xaeB`\x82")


BIG = 100_000  # 10^10 pixels: 10 GB decoded

IMAGES = {
    "pgm": f"P5\n# comment\n{BIG} {BIG}\n255\n".encode() + bytes(64),
    "ppm": f"P6 {BIG} {BIG} 255\n".encode() + bytes(64),
    "pbm": f"P4\n{BIG}\n{BIG}\n".encode() + bytes(64),
    "pam": f"P7\nWIDTH {BIG}\nHEIGHT {BIG}\nDEPTH 1\nMAXVAL 255\nTUPLTYPE GRAYSCALE\nENDHDR\n".encode() + bytes(64),
    "png": _png_header(16000, 16000),
    "bmp": b"BM" + bytes(12) + struct.pack("<Iii", 40, BIG, -BIG) + bytes(64),
    "tiff": b"II*\x00" + struct.pack("<I", 8) + struct.pack("<H", 2)
    + struct.pack("<HHII", 256, 4, 1, BIG) + struct.pack("<HHII", 257, 4, 1, BIG) + bytes(8),
    "jpeg": b"\xff\xd8\xff\xe0" + struct.pack(">H", 16) + b"JFIF\0" + bytes(9)
    + b"\xff\xc0" + struct.pack(">HBHHB", 11, 8, 60000, 60000, 1) + b"\x01\x11\x00" + bytes(64),
    "webp": b"RIFF" + struct.pack("<I", 30) + b"WEBPVP8X" + struct.pack("<I", 10) + bytes(4)
    + (15999).to_bytes(3, "little") + (15999).to_bytes(3, "little") + bytes(16),
    "gif": b"GIF89a" + struct.pack("<HH", 65535, 65535) + bytes(64),
}


@pytest.fixture(scope="module")
def bad(tmp_path_factory) -> dict[str, str]:
    d = tmp_path_factory.mktemp("bounded")
    out: dict[str, str] = {}

    def put(name: str, data: bytes) -> None:
        (d / name).write_bytes(data)
        out[name] = str(d / name)

    os.mkfifo(d / "fifo.log")
    out["fifo.log"] = str(d / "fifo.log")
    os.symlink(d / "loop-b.log", d / "loop.log")
    os.symlink(d / "loop.log", d / "loop-b.log")
    out["loop.log"] = str(d / "loop.log")
    out["zero"] = "/dev/zero"
    put("noline.log.gz", gzip.compress(b"A" * (4 << 20)))  # 4 MiB, no newline, in 4 KiB
    put("noline.log.bz2", bz2.compress(b"FLASER " * (1 << 20)))
    put("noline.log.xz", lzma.compress(b"0" * (4 << 20)))
    put("range.log", (_robotlaser(181, 1e12) + "\n").encode())
    put("beams.log", (_robotlaser(MAX_BEAMS + 1, 80.0) + "\n").encode())
    put("megabeams.log", (_robotlaser(10**6 // 8, 80.0).replace(" 125000 ", " 1000000 ", 1) + "\n").encode())
    for kind, data in IMAGES.items():
        put(f"huge.{kind}", data)
    put("map.yaml", b"image: huge.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    (d / "folder").mkdir()
    out["folder"] = str(d / "folder")
    return out



LOG_COMMANDS = [
    "info {f}",
    "odom {f} --out {folder}/o",
    "lines {f} --out {folder}/o",
    "slam {f} --out {folder}/o",
    "convert {f} {folder}/o.log --overwrite",
]
LOG_CASES = {
    "fifo.log": "named pipe",
    "loop.log": "symbolic link loop",
    "zero": "character device",
    "noline.log.gz": "longer than",
    "noline.log.bz2": "longer than",
    "noline.log.xz": "longer than",
    "range.log": "range_max: 1e+12 is out of range",
    "beams.log": f"num_readings: {MAX_BEAMS + 1} is out of range",
    "megabeams.log": "",
}


@pytest.mark.parametrize("command", LOG_COMMANDS, ids=lambda c: c.split()[0])
@pytest.mark.parametrize("name", sorted(LOG_CASES))
def test_log_readers_end_at_once_with_one_line(bad, cli, command, name):
    argv = command.format(f=bad[name], folder=bad["folder"]).split()
    code, _, err = cli(argv)
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and "Traceback" not in err, err
    assert bad[name] in lines[0] and LOG_CASES[name] in lines[0], lines[0]


@pytest.mark.parametrize("kind", sorted(IMAGES))
def test_every_image_header_is_checked_before_decoding(bad, cli, kind):
    size = image_size(IMAGES[kind])
    assert size is not None and size[1] * size[2] > MAX_PIXELS
    code, _, err = cli(["features", bad[f"huge.{kind}"], "--out", bad["folder"] + "/k.txt"])
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1, err
    assert bad[f"huge.{kind}"] in lines[0] and f"{size[1]}x{size[2]} pixels" in lines[0], lines[0]


@pytest.mark.parametrize("name", ["fifo.log", "zero", "loop.log"])
def test_image_commands_refuse_what_is_not_a_regular_file(bad, cli, name):
    code, _, err = cli(["match", bad[name], bad[name]])
    assert code == 2 and len(err.strip().splitlines()) == 1 and bad[name] in err, err


def test_a_map_whose_image_is_too_large_is_one_line(bad, cli):
    code, _, err = cli(["nav-trial", "--map", bad["map.yaml"], "--out", bad["folder"] + "/n"])
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert bad["map.yaml"] in err and "image:" in err and "100000x100000" in err


@pytest.mark.parametrize("name", ["fifo.log", "zero"])
def test_scenario_files_that_are_not_regular_files(bad, cli, name):
    code, _, err = cli(["sim", "--scenario", bad[name], "--out", bad["folder"] + "/s"])
    assert code == 2 and len(err.strip().splitlines()) == 1 and bad[name] in err, err


@pytest.mark.parametrize("compress", [None, gzip.compress, bz2.compress, lzma.compress])
def test_the_format_is_sniffed_on_one_open_of_the_file(tmp_path, monkeypatch, compress):
    import seeknav.io.text as text
    from seeknav.io.laserlog import detect_log_format, read_laser_log

    path = tmp_path / "log.clf"
    data = (_robotlaser(181, 80.0) + "\n").encode()
    path.write_bytes(compress(data) if compress else data)
    opened: list[str] = []
    real_open = os.open

    def counting_open(p, *args, **kwargs):
        opened.append(os.fspath(p))
        return real_open(p, *args, **kwargs)

    monkeypatch.setattr(text.os, "open", counting_open)
    assert detect_log_format(path) == "carmen"
    assert opened == [str(path)]  # magic bytes and first line from the same open
    opened.clear()
    assert len(list(read_laser_log(path))) == 1
    assert opened == [str(path), str(path)]  # one to sniff, one to read
