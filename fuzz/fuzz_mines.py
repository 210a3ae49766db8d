"""atheris harness: Mines URG ``.dat`` logs (``read_mines``), raising and skipping bad lines."""

from __future__ import annotations

import _common

with _common.instrumented(__name__):
    from seeknav.io.mines import read_mines


PARSER = 'Mines URG `.dat` (`read_mines`, raising and skipping)'
"""What this harness fuzzes (for the results table)."""

def TestOneInput(data: bytes) -> None:
    path = _common.put("fuzz.dat", data)
    _common.expect(lambda: _common.read_all(read_mines(path)), source=path)
    _common.expect(lambda: _common.read_all(read_mines(path, on_error="skip")), source=path)


def mines_text() -> str:
    import numpy as np

    from seeknav.io.mines import format_mines_line
    from seeknav.sensors.laser import HOKUYO_URG04LX

    rng = np.random.default_rng(1)
    lines = []
    for k in range(2):
        r = rng.uniform(0.1, 4.0, HOKUYO_URG04LX.n_beams)
        r[::50] = np.inf
        lines.append(format_mines_line(0.1 * k, 10 * k, 12 * k, r))
    return "\n".join(lines) + "\n"


def seeds() -> dict[str, bytes]:
    text = mines_text()
    out = {"writer": text.encode(), "writer-one-line": text.splitlines()[0].encode() + b"\n", "empty": b""}
    root = _common.data_dir()
    if root is not None and (root / "laser" / "urg04lx_mines" / "exp2.dat").is_file():
        out["exp2-head"] = _common.head_lines(root / "laser" / "urg04lx_mines" / "exp2.dat", 2)
    return out


if __name__ == "__main__":
    _common.main(TestOneInput)
