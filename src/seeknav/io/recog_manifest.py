"""Recognition-trial manifests: which objects to train, which scenes to look in, and the truth.

The manifest (YAML) of ``seeknav recog-trial`` (:func:`seeknav.vision.trial.run_trials` runs it)::

    name: shared-data                   # a label (optional)
    data_root: ${SEEKNAV_DATA}          # optional: where relative image paths start
    objects:
      - name: box
        train: [images/opencv_samples/box.png]       # one or several images of the object
        outline: [[0, 0], [323, 0], [323, 222], [0, 222]]  # optional: the object in train[0]
    scenes:
      - name: box_in_scene                           # optional: default the image's stem
        image: images/opencv_samples/box_in_scene.png
        objects:                                     # per object: its true outline, or absent
          box: [[118, 161], [284, 175], [267, 297], [88, 273]]
          graf: absent

A true outline is four ``[x, y]`` scene pixels forming a convex quadrilateral, in the order of
the object's outline corners (for the default outline, the reference image's corners clockwise
from its top-left); ``present`` marks an object that is there with no known outline (counted,
not graded); an object a scene does not list is absent from it, so recognizing it is a false
positive. Relative paths start from ``data_root`` when given (itself relative to the manifest's
folder), else from the manifest's folder. ``${NAME}`` in a path is the environment variable
NAME; ``${SEEKNAV_DATA}`` defaults to the shared data folder (:func:`seeknav.data.data_root`).
Names are letters, digits, ``.``, ``_`` and ``-``. A malformed manifest, or an unreadable image
in it, raises :class:`~seeknav.errors.ConfigError` naming the file, line and field.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

import numpy as np

from seeknav.data import data_root
from seeknav.errors import BadInput, ConfigError
from seeknav.io.images import read_color, read_gray
from seeknav.io.text import read_text
from seeknav.io.yaml_lines import Fields, YamlDoc, describe_value, read_vector
from seeknav.vision.homography import is_convex_quad
from seeknav.vision.trial import ABSENT, PRESENT, Manifest, TrialObject, TrialScene

__all__ = ["parse_manifest", "load_manifest"]

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")
_VAR = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)\}")


def _expand(doc: YamlDoc, text: str, path: str) -> str:
    """``${NAME}`` -> the environment variable; ``${SEEKNAV_DATA}`` defaults to the shared data folder."""
    def one(m: re.Match) -> str:
        var = m.group(1)
        value = os.environ.get(var)
        if not value and var == "SEEKNAV_DATA":
            root = data_root()
            if root is None:
                raise doc.error(path, "${SEEKNAV_DATA} is not set and the shared data folder was not found")
            value = str(root)
        if not value:
            raise doc.error(path, f"the environment variable {var} is not set")
        return value

    return _VAR.sub(one, text)


def _name(doc: YamlDoc, value: Any, path: str) -> str:
    if not isinstance(value, str) or not _NAME.match(value):
        raise doc.error(path, f"expected a name of letters, digits, '.', '_', '-', got {describe_value(value)}")
    return value


def _quad(doc: YamlDoc, value: Any, path: str) -> np.ndarray:
    """Four ``[x, y]`` corners forming a convex quadrilateral."""
    if not isinstance(value, list) or len(value) != 4:
        raise doc.error(path, f"expected 4 [x, y] corners, got {describe_value(value)}")
    quad = np.array([read_vector(doc, c, f"{path}[{i}]", 2) for i, c in enumerate(value)])
    if not is_convex_quad(quad):
        raise doc.error(path, "the 4 corners must form a convex quadrilateral, in order around it")
    return quad


def parse_manifest(text: str, *, source: str = "<string>", base: Path | None = None,
                   color: bool = False) -> Manifest:
    """Parse a manifest and read its images.

    Parameters
    ----------
    text
        The YAML text.
    source
        The file name for error messages.
    base
        The folder relative paths (and ``data_root``) start from (default: the current folder).
    color
        Read images as BGR (the colour-contour baseline) instead of grey.

    Returns
    -------
    Manifest

    Raises
    ------
    ConfigError
        A malformed, missing or unknown field, a duplicate name, an unknown object in a scene,
        or an image that cannot be read: one line naming the file, line and field.
    """
    doc = YamlDoc(text, source)
    top = Fields(doc, doc.data, "")
    base = Path.cwd() if base is None else Path(base)
    name = top.string("name", "")
    if top.has("data_root"):
        root = Path(_expand(doc, top.string("data_root"), "data_root")).expanduser()
        base = root if root.is_absolute() else base / root
        if not base.is_dir():
            raise doc.error("data_root", f"{base} is not a folder")

    def image(value: Any, path: str) -> tuple[np.ndarray, Path]:
        if not isinstance(value, str) or not value:
            raise doc.error(path, f"expected an image path, got {describe_value(value)}")
        p = Path(_expand(doc, value, path)).expanduser()
        p = p if p.is_absolute() else base / p
        try:
            return (read_color(p) if color else read_gray(p)), p
        except BadInput as exc:
            raise doc.error(path, f"{p}: {exc.message}") from None

    objects: list[TrialObject] = []
    for path, item in top.items("objects"):
        f = Fields(doc, item, path)
        obj_name = _name(doc, f.raw("name"), f"{path}.name")
        if any(o.name == obj_name for o in objects):
            raise doc.error(f"{path}.name", f"{obj_name!r} is used twice")
        train = f.raw("train")
        train_list = [train] if isinstance(train, str) else train
        if not isinstance(train_list, list) or not train_list:
            raise doc.error(f"{path}.train", f"expected one or more image paths, got {describe_value(train)}")
        paths = [f"{path}.train" if isinstance(train, str) else f"{path}.train[{i}]" for i in range(len(train_list))]
        loaded = [image(v, p) for v, p in zip(train_list, paths)]
        outline = _quad(doc, f.raw("outline"), f"{path}.outline") if f.has("outline") else None
        f.finish()
        objects.append(TrialObject(obj_name, tuple(im for im, _ in loaded), tuple(p for _, p in loaded), outline))
    if not objects:
        raise doc.error("objects", "needs at least one object")
    known = {o.name for o in objects}

    scenes: list[TrialScene] = []
    for path, item in top.items("scenes"):
        f = Fields(doc, item, path)
        img, img_path = image(f.raw("image"), f"{path}.image")
        if f.has("name"):
            scene_name = _name(doc, f.raw("name"), f"{path}.name")
        else:
            scene_name = img_path.stem
            if not _NAME.match(scene_name):
                raise doc.error(f"{path}.name", f"missing, and the image's stem {scene_name!r} is not a usable name")
        if any(s.name == scene_name for s in scenes):
            raise doc.error(f"{path}.name" if f.has("name") else path,
                            f"scene name {scene_name!r} is used twice (give the scenes distinct names)")
        truth: dict[str, np.ndarray | None] = {}
        listed = f.mapping("objects")
        for key, value in listed.data.items():
            fp = f"{path}.objects.{key}"
            listed.used.add(key)
            if key not in known:
                raise doc.error(fp, f"unknown object (objects: {', '.join(sorted(known))})")
            if value == ABSENT:
                continue
            if value == PRESENT:
                truth[key] = None
            elif isinstance(value, list):
                truth[key] = _quad(doc, value, fp)
            else:
                raise doc.error(fp, f"expected 4 [x, y] corners, {ABSENT!r} or {PRESENT!r}, "
                                    f"got {describe_value(value)}")
        f.finish()
        scenes.append(TrialScene(scene_name, img, img_path, truth))
    if not scenes:
        raise doc.error("scenes", "needs at least one scene")
    top.finish()
    return Manifest(name, source, tuple(objects), tuple(scenes))


def load_manifest(path: str | Path, *, color: bool = False) -> Manifest:
    """Read a manifest file (relative paths start from its folder) and its images.

    Raises
    ------
    ConfigError
        See :func:`parse_manifest`; also a missing or unreadable manifest file.
    """
    p = Path(path)
    return parse_manifest(read_text(p, error=ConfigError), source=str(p), base=p.parent, color=color)
