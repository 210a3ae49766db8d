"""atheris harness: SCIP 2.0 frames from a Hokuyo URG (``parse_response``, ``parse_info``,
``decode_distance``, ``find_response``, ``FrameBuffer``), in memory. Errors: ``ScipError``."""

from __future__ import annotations

import _common

with _common.instrumented(__name__):
    from seeknav.drivers import scip
    from seeknav.drivers.errors import ScipError

_GD = None


def decode(frame: bytes) -> None:
    """Parse one frame as the driver does (also used by tests/robustness/test_fuzz_parsers.py)."""
    response = scip.parse_response(frame)
    if response.command in scip.INFO_COMMANDS:
        scip.parse_info(response)
    else:
        scip.decode_distance(response, encoding=3 if response.command in ("GD", "MD") else 2)


PARSER = 'SCIP 2.0 frames (`parse_response`, `parse_info`, `decode_distance`, `FrameBuffer`, `find_response`)'
"""What this harness fuzzes (for the results table)."""

def TestOneInput(data: bytes) -> None:
    global _GD
    if _GD is None:
        _GD = scip.distance_command(start=44, end=725)
    _common.expect(lambda: decode(data), errors=(ScipError,))
    # the same bytes as a stream: cut into frames, each looked up as the answer to a GD
    buf = scip.FrameBuffer()
    buf.feed(data)
    while (frame := buf.next_frame()) is not None:
        _common.expect(lambda: scip.find_response(frame, _GD), errors=(ScipError,))


def seeds() -> dict[str, bytes]:
    import numpy as np

    gd = scip.encode_distance(b"GD0044072501", "00", 1234, np.arange(682) * 5 + 20, encoding=3)
    gs = scip.encode_distance(b"GS0044072501", "00", 99, np.arange(682) % 4000 + 20, encoding=2)
    md = scip.encode_distance(b"MD0044072501001", "99", 5, np.arange(682) * 3 + 20, encoding=3)
    vv = scip.encode_response(b"VV", "00", scip.info_lines({"VEND": "Hokuyo", "PROT": "SCIP 2.0"}), info=True)
    return {"gd": gd.rstrip(b"\n"), "gs": gs.rstrip(b"\n"), "md": md.rstrip(b"\n"), "vv": vv.rstrip(b"\n"),
            "stream": b"garbage\n\n" + gd + vv, "status-only": b"QT\n00P\n", "empty": b""}


if __name__ == "__main__":
    _common.main(TestOneInput)
