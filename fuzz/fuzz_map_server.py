"""atheris harness: map_server maps (``read_map``): a YAML file and the image it names. The
input is split in two (:func:`_common.split`): the YAML, then the image (written as both
``map.pgm`` and ``map.png``)."""

from __future__ import annotations

import _common

with _common.instrumented(__name__):
    from seeknav.io.map_server import read_map


PARSER = 'map_server YAML + PGM/PNG (`read_map`)'
"""What this harness fuzzes (for the results table)."""

def TestOneInput(data: bytes) -> None:
    meta, image = _common.split(data)
    _common.put("map/map.pgm", image)
    _common.put("map/map.png", image)
    path = _common.put("map/map.yaml", meta)
    _common.expect(lambda: read_map(path), source=path)


def seeds() -> dict[str, bytes]:
    import tempfile
    from pathlib import Path

    import numpy as np

    from seeknav.io.map_server import write_map
    from seeknav.slam.grid import OccupancyGrid

    values = np.full((6, 8), -1, np.int8)
    values[1:5, 1:7] = 0
    values[0] = 100
    grid = OccupancyGrid.from_occupancy(values, resolution=0.1, origin=(-0.4, -0.3))
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for png in (False, True):
            yaml_path = write_map(grid, Path(tmp) / f"{'png' if png else 'pgm'}" / "map.yaml", png=png)
            image = yaml_path.with_suffix(".png" if png else ".pgm")
            out["png" if png else "pgm"] = _common.join(yaml_path.read_bytes(), image.read_bytes())
    out["empty"] = b""
    return out


if __name__ == "__main__":
    _common.main(TestOneInput)
