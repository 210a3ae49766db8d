"""atheris harness: CARMEN laser logs (``read_carmen``), raising and skipping bad lines."""

from __future__ import annotations

import _common

with _common.instrumented(__name__):
    from seeknav.io.carmen import read_carmen


PARSER = 'CARMEN log (`read_carmen`, raising and `on_error="skip"`)'
"""What this harness fuzzes (for the results table)."""

def TestOneInput(data: bytes) -> None:
    path = _common.put("fuzz.log", data)
    _common.expect(lambda: _common.read_all(read_carmen(path)), source=path)
    # skipping: a bad line is counted, never raised; a file-level problem is still BadInput
    _common.expect(lambda: _common.read_all(read_carmen(path, on_error="skip")), source=path)


def carmen_text() -> str:
    """A small valid log from seeknav's writers: PARAMs, ODOM + FLASER, one ROBOTLASER1."""
    import numpy as np

    from seeknav.geometry import Pose2
    from seeknav.io.carmen import format_flaser, format_odom
    from seeknav.robot import Odometry
    from seeknav.sensors.laser import sick_lms_for_beams

    rng = np.random.default_rng(0)
    lines = ["PARAM robot_front_laser_max 50.0 0 h 0", "PARAM robot_frontlaser_offset 0.1 0 h 0"]
    spec = sick_lms_for_beams(180)
    for k in range(3):
        stamp = 1.0 + k
        odom = Pose2(0.1 * k, 0.0, 0.01 * k)
        lines.append(format_odom(Odometry(stamp=stamp, odom_T_base=odom, v=0.1, w=0.0)))
        lines.append(format_flaser(spec.scan(rng.uniform(0.5, 10.0, 180).round(2), stamp=stamp), odom, odom))
    lines.append("ROBOTLASER1 0 -1.5708 3.14159 0.0174533 50 0.01 0 5 1 2 3 4 5 0 0 0 0 0 0 0 0 0 0 0 0 3.5 h 3.5")
    return "\n".join(lines) + "\n"


def intel_head(log) -> bytes:
    """The first PARAM, ODOM and FLASER lines of the Intel log (a few of each)."""
    left = {"PARAM": 3, "ODOM": 2, "FLASER": 2}

    def keep(line: str) -> bool:
        kind = line.split(" ", 1)[0]
        if left.get(kind, 0) > 0:
            left[kind] -= 1
            return True
        return False

    return _common.head_lines(log, 7, keep=keep)


def seeds() -> dict[str, bytes]:
    text = carmen_text()
    out = {"writer": text.encode(), "writer-half": text[: len(text) // 2].encode(), "empty": b""}
    root = _common.data_dir()
    if root is not None:
        log = root / "laser" / "radish_corrected" / "intel-corrected.log.gz"
        if log.is_file():
            out["intel-head"] = intel_head(log)
    return out


if __name__ == "__main__":
    _common.main(TestOneInput)
