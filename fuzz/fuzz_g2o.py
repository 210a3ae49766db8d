"""atheris harness: g2o pose graphs (``read_g2o``)."""

from __future__ import annotations

import _common

with _common.instrumented(__name__):
    from seeknav.io.g2o import read_g2o

G2O = ("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nVERTEX_SE2 2 2 0 0.1\n"
       "EDGE_SE2 0 1 1 0 0 500 0 0 500 0 5000\nEDGE_SE2 1 2 1 0 0.1 500 0 0 500 0 5000\n"
       "EDGE_SE2 0 2 2 0 0.1 100 0 0 100 0 1000\n")


PARSER = 'g2o pose graph (`read_g2o`)'
"""What this harness fuzzes (for the results table)."""

def TestOneInput(data: bytes) -> None:
    path = _common.put("fuzz.g2o", data)
    _common.expect(lambda: read_g2o(path), source=path)


def seeds() -> dict[str, bytes]:
    import tempfile
    from pathlib import Path

    from seeknav.io.g2o import write_g2o

    out = {"literal": G2O.encode(), "empty": b""}
    with tempfile.TemporaryDirectory() as tmp:  # seeknav's writer, round trip of the literal graph
        src = Path(tmp) / "in.g2o"
        src.write_text(G2O)
        out["writer"] = write_g2o(read_g2o(src), Path(tmp) / "out.g2o").read_bytes()
    root = _common.data_dir()
    if root is not None and (root / "laser" / "posegraph_g2o" / "intel.g2o").is_file():
        lines = (root / "laser" / "posegraph_g2o" / "intel.g2o").read_text().splitlines()
        head = ([v for v in lines if v.startswith("VERTEX_SE2")][:4]
                + [e for e in lines if e.startswith("EDGE_SE2")][:3])
        out["intel-head"] = ("\n".join(head) + "\n").encode()
    return out


if __name__ == "__main__":
    _common.main(TestOneInput)
