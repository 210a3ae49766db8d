"""atheris harness: TUM trajectories (``read_tum``)."""

from __future__ import annotations

import _common

with _common.instrumented(__name__):
    from seeknav.io.tum import read_tum


PARSER = 'TUM trajectory (`read_tum`)'
"""What this harness fuzzes (for the results table)."""

def TestOneInput(data: bytes) -> None:
    path = _common.put("fuzz.tum", data)
    _common.expect(lambda: read_tum(path), source=path)


def seeds() -> dict[str, bytes]:
    from seeknav.geometry import Pose2
    from seeknav.io.tum import format_tum

    text = format_tum([0.0, 0.1, 0.2], [Pose2(0, 0, 0), Pose2(1, 2, 0.5), Pose2(-1, 0.5, -3.0)])
    return {"writer": text.encode(), "one-pose": text.splitlines()[0].encode() + b"\n",
            "comment": b"# timestamp x y z qx qy qz qw\n" + text.encode(), "empty": b""}


if __name__ == "__main__":
    _common.main(TestOneInput)
