"""atheris harness: format detection and reading of any laser log file (``read_laser_log``):
CARMEN or Mines, plain or gzip. The first byte of the input picks the file name (its suffix
takes part in the detection), the rest is the file."""

from __future__ import annotations

import _common

with _common.instrumented(__name__):
    from seeknav.io.laserlog import read_laser_log

NAMES = ("fuzz.log", "fuzz.log.gz", "fuzz.dat", "fuzz.txt", "fuzz.clf", "metadata.yaml")


PARSER = 'any laser log file: format detection, CARMEN/Mines, plain or gzip (`read_laser_log`)'
"""What this harness fuzzes (for the results table)."""

def TestOneInput(data: bytes) -> None:
    if not data:
        return
    name = NAMES[data[0] % len(NAMES)]
    path = _common.put(name, data[1:])
    source = path.parent if name == "metadata.yaml" else path  # a bag is named by its folder
    try:
        _common.expect(lambda: _common.read_all(read_laser_log(path)), source=source)
    finally:
        path.unlink()  # a metadata.yaml left behind would make the next .log a "bag"


def seeds() -> dict[str, bytes]:
    import gzip

    import fuzz_carmen
    import fuzz_mines

    carmen = fuzz_carmen.carmen_text().encode()
    mines = fuzz_mines.mines_text().encode()
    out = {
        "carmen-log": bytes([0]) + carmen,
        "carmen-gz": bytes([1]) + gzip.compress(carmen, mtime=0),
        "carmen-gz-cut": bytes([1]) + gzip.compress(carmen, mtime=0)[:200],
        "mines-dat": bytes([2]) + mines,
        "mines-txt": bytes([3]) + mines,
        "carmen-txt": bytes([3]) + carmen,
        "comment-only": bytes([3]) + b"# nothing here\n",
    }
    for key, value in fuzz_carmen.seeds().items():
        if key.startswith("intel"):
            out[key + "-gz"] = bytes([1]) + gzip.compress(value, mtime=0)
    return out


if __name__ == "__main__":
    _common.main(TestOneInput)
