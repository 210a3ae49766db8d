"""Occupancy maps as ROS ``map_server`` files: a PGM image plus a YAML description.

The YAML holds ``image``, ``mode: trinary``, ``resolution``, ``origin: [x, y, yaw]``,
``negate``, ``occupied_thresh`` and ``free_thresh``, as ``nav2_map_server`` reads them. The
image is written top row first (the PGM's first row is the map's largest y), occupied cells
black (0), free cells white (254) and unknown cells grey (205), as ``map_saver`` writes them.
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import yaml

from seeknav.errors import BadInput
from seeknav.io.atomic import atomic_path, write_text_atomic
from seeknav.io.images import read_image
from seeknav.io.text import read_text
from seeknav.io.yaml_lines import Loader
from seeknav.slam.grid import OccupancyGrid

__all__ = ["write_map", "read_map", "map_image"]

_OCCUPIED, _FREE, _UNKNOWN = 0, 254, 205


def map_image(grid: OccupancyGrid) -> np.ndarray:
    """The ``(rows, cols)`` uint8 trinary picture of a grid, top row = largest y."""
    img = np.full(grid.shape, _UNKNOWN, dtype=np.uint8)
    img[grid.free_mask()] = _FREE
    img[grid.occupied_mask()] = _OCCUPIED
    return img[::-1].copy()


def write_map(grid: OccupancyGrid, yaml_path: str | Path, *, png: bool = False) -> Path:
    """Write ``NAME.pgm`` and ``NAME.yaml`` (atomically); with ``png`` also ``NAME.png``."""
    yaml_path = Path(yaml_path)
    image_path = yaml_path.with_suffix(".pgm")
    img = map_image(grid)
    with atomic_path(image_path) as tmp:
        ok, buf = cv2.imencode(".pgm", img)
        if not ok:
            raise OSError(f"could not encode {image_path}")
        tmp.write_bytes(buf.tobytes())
    if png:
        with atomic_path(yaml_path.with_suffix(".png")) as tmp:
            tmp.write_bytes(cv2.imencode(".png", img)[1].tobytes())
    meta = {
        "image": image_path.name,
        "mode": "trinary",
        "resolution": float(grid.resolution),
        "origin": [float(grid.origin[0]), float(grid.origin[1]), 0.0],
        "negate": 0,
        # the thresholds describe the picture's grey levels, as ROS map_saver writes them:
        # unknown grey 205 reads as occupancy 0.196, which is not below free_thresh
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    write_text_atomic(yaml_path, yaml.safe_dump(meta, sort_keys=False))
    return yaml_path


def read_map(yaml_path: str | Path) -> OccupancyGrid:
    """Read a ``map_server`` YAML and its image into an :class:`OccupancyGrid`.

    Raises
    ------
    BadInput
        Naming the file and field for a missing or malformed field or an unreadable image.
    """
    yaml_path = Path(yaml_path)
    text = read_text(yaml_path)
    try:
        meta = yaml.load(text, Loader=Loader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        raise BadInput("not valid YAML", source=yaml_path, line=None if mark is None else mark.line + 1) from None
    except (ValueError, TypeError, OverflowError) as exc:  # a tagged value that does not convert (!!int x)
        raise BadInput(f"not valid YAML: {exc}", source=yaml_path) from None
    except RecursionError:
        raise BadInput("not valid YAML: nested too deeply", source=yaml_path) from None
    if not isinstance(meta, dict):
        raise BadInput("expected a mapping of map fields", source=yaml_path)
    for key in ("image", "resolution", "origin"):
        if key not in meta:
            raise BadInput("missing", source=yaml_path, field=key)

    def number(value: object) -> bool:
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            return False
        try:
            return math.isfinite(value)
        except OverflowError:  # an integer beyond any float
            return False

    if not isinstance(meta["image"], str) or not meta["image"]:
        raise BadInput(f"expected the image file name, got {meta['image']!r}", source=yaml_path, field="image")
    resolution = meta["resolution"]
    if not (number(resolution) and resolution > 0):
        raise BadInput(f"must be a positive number, got {resolution!r}", source=yaml_path, field="resolution")
    origin = meta["origin"]
    if not (isinstance(origin, list) and len(origin) == 3 and all(number(v) for v in origin)):
        raise BadInput(f"expected [x, y, yaw] (finite numbers), got {origin!r}", source=yaml_path, field="origin")
    negate = meta.get("negate", 0)
    if negate not in (0, 1):  # also False and True
        raise BadInput(f"must be 0 or 1, got {negate!r}", source=yaml_path, field="negate")
    thresholds = {}
    for key, default in (("occupied_thresh", 0.65), ("free_thresh", 0.196)):
        value = meta.get(key, default)
        if not (number(value) and 0.0 <= value <= 1.0):
            raise BadInput(f"must be a number in [0, 1], got {value!r}", source=yaml_path, field=key)
        thresholds[key] = float(value)
    occ_t, free_t = thresholds["occupied_thresh"], thresholds["free_thresh"]
    image_path = yaml_path.parent / meta["image"]
    try:
        img = read_image(image_path)
    except BadInput as exc:
        raise BadInput(f"cannot read the map image {image_path}: {exc.message}", source=yaml_path,
                       field="image") from None
    p = img.astype(np.float64) / 255.0
    occupancy_p = p if negate else 1.0 - p
    values = np.where(occupancy_p > occ_t, 100, np.where(occupancy_p < free_t, 0, -1)).astype(np.int8)
    return OccupancyGrid.from_occupancy(values[::-1], resolution=float(resolution),
                                        origin=(float(origin[0]), float(origin[1])))
