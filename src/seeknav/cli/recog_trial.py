"""``seeknav recog-trial``: the wheeled-robot study's recognition test, objects x scenes x trials.

Usage: ``seeknav recog-trial MANIFEST --out DIR [--method M] [--trials N] [--seed S] [--json]``.

Each object of the manifest is trained once (``--method``; the first training image is the
reference view), then looked for in every scene, ``--trials`` times. In each trial an object is
*recognized* or not (the recognizer's rule: ``score >= --min-score`` two-way matches, and, with
``--min-inliers K``, at least K homography inliers too), and where the scene's true outline is
known the estimated outline is graded as in the study (``grade_outline`` of
``seeknav.vision.homography``): *good* when it covers more than 75 % of the object, *okay* at
75 % or less, *bad* at 25 % or less (no outline counts as 0 %).

Trials differ by their random seeds: trial k (1-based) of object o in scene s (0-based places in
the manifest) seeds the RANSAC (USAC) homography with ``numpy.random.default_rng([SEED, k, s,
o])``; training object o uses ``default_rng([SEED, 0, 0, o])``. With ``--perturb`` each
trial also sees its own slightly changed photograph of each scene, drawn from
``default_rng([SEED, k, s])`` and shared by the objects: a brightness gain in [0.85, 1.15] and
offset in [-15, 15] grey levels, Gaussian noise of 2 grey levels, then a similarity warp about
the image centre (rotation in [-3, 3] degrees, scale in [0.95, 1.05], shift in [-5, 5] px per
axis; bilinear, border replicated); the true outlines move with the warp.

Writes ``DIR/recog_trial.json`` (one record per object x scene x trial: ``found``, ``score``,
``inliers``, ``coverage``, ``grade``, ``time_ms`` = the scene's features plus this object's
matching and homography, and the estimated ``outline``; then per-cell and overall summaries)
and ``DIR/recog_trial.md`` (the study's table: a row per object, a column per scene, cells such
as ``3/3 good``: recognized in 3 of 3 trials, every outline good). ``--draw`` also writes
``DIR/pictures/<scene>--<object>.png`` for the first trial (true outline blue, estimate green).

The manifest (YAML)::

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
Names are letters, digits, ``.``, ``_`` and ``-``. A malformed manifest (or an unreadable image
in it) exits with code 2 and one line naming the file, line and field, before anything is
written.
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import statistics
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from seeknav.cli.common import (
    add_json, add_out, add_seed, count_in, describe, ensure_out_dir, number_in, print_json, progress,
)
from seeknav.cli.features import add_method, method_options

__all__ = ["TrialObject", "TrialScene", "Manifest", "load_manifest", "parse_manifest", "perturb_scene",
           "run_trials", "markdown_table"]

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")
_VAR = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)\}")
ABSENT, PRESENT = "absent", "present"


# ------------------------------------------------------------------------------- the manifest
@dataclass(frozen=True, eq=False)
class TrialObject:
    """An object of the trial.

    Attributes
    ----------
    name : str
        Its label (a row of the table).
    images : tuple of ndarray
        Training images, grey ``(rows, cols)`` (BGR ``(rows, cols, 3)`` for the colour baseline)
        ``uint8``; the first is the reference view.
    paths : tuple of Path
        Where they were read from.
    outline : ndarray, shape (4, 2), or None
        The object in the reference image, pixels (``None``: the whole image).
    """

    name: str
    images: tuple[np.ndarray, ...]
    paths: tuple[Path, ...]
    outline: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class TrialScene:
    """A scene of the trial.

    Attributes
    ----------
    name : str
        Its label (a column of the table).
    image : ndarray
        Grey ``(rows, cols)`` (BGR for the colour baseline) ``uint8``.
    path : Path
        Where it was read from.
    truth : dict of str to ndarray or None
        The objects present: name -> true outline ``(4, 2)`` in scene pixels, or ``None`` when
        present with no known outline. Objects not in it are absent.
    """

    name: str
    image: np.ndarray
    path: Path
    truth: dict[str, np.ndarray | None] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class Manifest:
    """A parsed recognition-trial manifest (see the module docstring for the format)."""

    name: str
    source: str
    objects: tuple[TrialObject, ...]
    scenes: tuple[TrialScene, ...]


def _expand(doc: Any, text: str, path: str) -> str:
    """``${NAME}`` -> the environment variable; ``${SEEKNAV_DATA}`` defaults to the shared data folder."""
    from seeknav.data import data_root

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


def _name(doc: Any, value: Any, path: str) -> str:
    from seeknav.io.yaml_lines import describe_value

    if not isinstance(value, str) or not _NAME.match(value):
        raise doc.error(path, f"expected a name of letters, digits, '.', '_', '-', got {describe_value(value)}")
    return value


def _quad(doc: Any, value: Any, path: str) -> np.ndarray:
    """Four ``[x, y]`` corners forming a convex quadrilateral."""
    from seeknav.io.yaml_lines import describe_value, read_vector
    from seeknav.vision.homography import is_convex_quad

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
    from seeknav.errors import BadInput
    from seeknav.io.images import read_color, read_gray
    from seeknav.io.yaml_lines import Fields, YamlDoc, describe_value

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
    from seeknav.errors import ConfigError

    from seeknav.io.text import read_text

    p = Path(path)
    text = read_text(p, error=ConfigError)
    return parse_manifest(text, source=str(p), base=p.parent, color=color)


# ------------------------------------------------------------------------------- the trials
def perturb_scene(image: np.ndarray, *, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, dict[str, float]]:
    """A slightly different photograph of a scene: brightness, noise and a small similarity warp.

    Parameters
    ----------
    image
        ``(rows, cols)`` or ``(rows, cols, 3)`` ``uint8``; not changed.
    rng
        Draws the perturbation (see the module docstring for the ranges).

    Returns
    -------
    image : ndarray
        The perturbed image, same shape and dtype.
    A : ndarray, shape (2, 3)
        The affine map from original to perturbed pixels (apply it to the true outlines).
    params : dict
        ``gain, offset, noise, rotation_deg, scale, dx, dy``.
    """
    import cv2

    gain, offset = rng.uniform(0.85, 1.15), rng.uniform(-15.0, 15.0)
    rot, scale = rng.uniform(-3.0, 3.0), rng.uniform(0.95, 1.05)
    dx, dy = rng.uniform(-5.0, 5.0, size=2)
    noisy = image.astype(np.float32) * gain + offset + rng.normal(0.0, 2.0, size=image.shape).astype(np.float32)
    noisy = np.clip(np.rint(noisy), 0, 255).astype(np.uint8)
    h, w = image.shape[:2]
    A = cv2.getRotationMatrix2D(((w - 1) / 2.0, (h - 1) / 2.0), float(rot), float(scale))
    A[:, 2] += (dx, dy)
    out = cv2.warpAffine(noisy, A, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    params = {"gain": gain, "offset": offset, "noise": 2.0, "rotation_deg": rot, "scale": scale, "dx": dx, "dy": dy}
    return out, A, {k: round(float(v), 4) for k, v in params.items()}


def _train(manifest: Manifest, *, method: str, options: dict[str, Any], ratio: float, min_score: int,
           seed: int) -> list[tuple[Any, float]]:
    from seeknav.vision.recognition import make_recognizer

    out = []
    for o_idx, obj in enumerate(manifest.objects):
        t0 = time.perf_counter()
        rec = make_recognizer(method, list(obj.images), rng=np.random.default_rng([seed, 0, 0, o_idx]),
                              options=options, ratio=ratio, min_score=min_score, outline=obj.outline)
        out.append((rec, (time.perf_counter() - t0) * 1000.0))
    return out


def run_trials(manifest: Manifest, *, method: str = "harris-sift", options: dict[str, Any] | None = None,
               trials: int = 3, seed: int = 0, ratio: float | None = None, min_score: int | None = None,
               min_inliers: int = 0, perturb: bool = False, show_progress: bool | None = None,
               keep_first: bool = False) -> dict[str, Any]:
    """Run the protocol: every object in every scene, ``trials`` times.

    Parameters
    ----------
    manifest
        From :func:`load_manifest`.
    method, options
        Recognizer method (a feature method or ``color-contour``) and its options.
    trials
        Trials per object and scene (>= 1).
    seed
        Base seed; see the module docstring for how each trial's generators derive from it.
    ratio, min_score
        Lowe's ratio and the recognition threshold N (default: the library's).
    min_inliers
        Recognized only with at least this many homography inliers as well (0: the score alone).
    perturb
        Perturb each scene per trial (:func:`perturb_scene`).
    show_progress
        Progress bar on stderr (default: when it is a terminal).
    keep_first
        Also return, under ``"_first"``, trial 1's detections and scene images (for pictures).

    Returns
    -------
    dict
        JSON-ready report: ``results`` (one record per object x scene x trial), ``cells``
        (per object x scene) and ``summary``.
    """
    from seeknav.errors import BadInput
    from seeknav.vision.homography import grade_outline, outline_coverage
    from seeknav.vision.matching import DEFAULT_MIN_SCORE, DEFAULT_RATIO

    if trials < 1:
        raise BadInput(f"must be >= 1, got {trials}", field="--trials")
    if min_inliers < 0:
        raise BadInput(f"must be >= 0, got {min_inliers}", field="--min-inliers")
    ratio = DEFAULT_RATIO if ratio is None else float(ratio)
    min_score = DEFAULT_MIN_SCORE if min_score is None else int(min_score)
    trained = _train(manifest, method=method, options=options or {}, ratio=ratio, min_score=min_score, seed=seed)
    color = method == "color-contour"
    results: list[dict[str, Any]] = []
    first: dict[tuple[str, str], tuple[Any, np.ndarray, np.ndarray | None, dict]] = {}
    total = trials * len(manifest.scenes)
    with progress(total, "recognition trials", enabled=show_progress) as update:
        for k in range(1, trials + 1):
            for s_idx, scene in enumerate(manifest.scenes):
                image, A, params = scene.image, None, None
                if perturb:
                    image, A, params = perturb_scene(scene.image, rng=np.random.default_rng([seed, k, s_idx]))
                feats, feat_ms = None, 0.0
                if not color:
                    t0 = time.perf_counter()
                    feats = trained[0][0].extractor(image)
                    feat_ms = (time.perf_counter() - t0) * 1000.0
                for o_idx, (obj, (rec, _)) in enumerate(zip(manifest.objects, trained)):
                    rng = np.random.default_rng([seed, k, s_idx, o_idx])
                    t0 = time.perf_counter()
                    det = rec.detect(image, rng=rng) if color else rec.detect_features(feats, rng=rng)
                    ms = feat_ms + (time.perf_counter() - t0) * 1000.0
                    found = bool(det.found and det.inliers >= min_inliers)
                    present = obj.name in scene.truth
                    true = scene.truth.get(obj.name)
                    if true is not None and A is not None:
                        true = true @ A[:, :2].T + A[:, 2]
                    coverage = None if true is None else outline_coverage(det.outline, true)
                    results.append({
                        "object": obj.name, "scene": scene.name, "trial": k, "present": present,
                        "found": found, "score": int(det.score), "inliers": int(det.inliers),
                        "coverage": None if coverage is None else round(float(coverage), 4),
                        "grade": None if coverage is None else grade_outline(coverage),
                        "time_ms": round(ms, 3), "features_ms": round(feat_ms, 3),
                        "outline": None if det.outline is None else np.round(det.outline, 2).tolist(),
                        **({"perturbation": params} if params is not None else {}),
                    })
                    if keep_first and k == 1:
                        first[(obj.name, scene.name)] = (det, image, true, results[-1])
                update((k - 1) * len(manifest.scenes) + s_idx + 1)
    report = _report(manifest, results, method=method, options=options or {}, trials=trials, seed=seed,
                     ratio=ratio, min_score=min_score, min_inliers=min_inliers, perturb=perturb,
                     train_ms=[ms for _, ms in trained])
    if keep_first:
        report["_first"] = first
    return report


def _cell_text(records: Sequence[dict[str, Any]]) -> str:
    n, found = len(records), [r for r in records if r["found"]]
    if not records[0]["present"]:
        return f"absent, {len(found)}/{n}" + (" false" if found else "")
    text = f"{len(found)}/{n}"
    grades = [r["grade"] for r in found if r["grade"] is not None]
    if grades:
        counts = {g: grades.count(g) for g in ("good", "okay", "bad") if g in grades}
        text += f" {grades[0]}" if len(counts) == 1 else " (" + ", ".join(f"{c} {g}" for g, c in counts.items()) + ")"
    return text


def _report(manifest: Manifest, results: list[dict[str, Any]], *, train_ms: list[float], **settings: Any) -> dict:
    import cv2

    cells = []
    for obj in manifest.objects:
        for scene in manifest.scenes:
            recs = [r for r in results if r["object"] == obj.name and r["scene"] == scene.name]
            grades = [r["grade"] for r in recs if r["found"] and r["grade"] is not None]
            cells.append({"object": obj.name, "scene": scene.name, "present": recs[0]["present"],
                          "trials": len(recs), "found": sum(r["found"] for r in recs),
                          "grades": {g: grades.count(g) for g in ("good", "okay", "bad")},
                          "cell": _cell_text(recs)})
    present = [r for r in results if r["present"]]
    absent = [r for r in results if not r["present"]]
    recognized = [r for r in present if r["found"]]
    graded = [r["grade"] for r in recognized if r["grade"] is not None]
    summary = {
        "recognized": len(recognized), "present": len(present),
        "false_positives": sum(r["found"] for r in absent), "absent": len(absent),
        "grades": {g: graded.count(g) for g in ("good", "okay", "bad")},
        "median_time_ms": round(statistics.median(r["time_ms"] for r in results), 3) if results else None,
    }
    return {
        "manifest": manifest.source, "name": manifest.name, **settings,
        "objects": [{"name": o.name, "train": [str(p) for p in o.paths], "train_ms": round(ms, 3),
                     "outline": None if o.outline is None else o.outline.tolist()}
                    for o, ms in zip(manifest.objects, train_ms)],
        "scenes": [{"name": s.name, "image": str(s.path),
                    "truth": {k: (PRESENT if v is None else v.tolist()) for k, v in s.truth.items()}}
                   for s in manifest.scenes],
        "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                    "cpus": os.cpu_count(), "opencv": cv2.__version__},
        "results": results, "cells": cells, "summary": summary,
    }


def markdown_table(report: dict[str, Any]) -> str:
    """The study's table: a row per object, a column per scene, then a summary line."""
    scenes = [s["name"] for s in report["scenes"]]
    by = {(c["object"], c["scene"]): c["cell"] for c in report["cells"]}
    title = f"Recognition trial{' ' + report['name'] if report['name'] else ''}"
    lines = [f"{title}: {report['method']}, {report['trials']} trials per cell, seed {report['seed']}"
             + (", scenes perturbed per trial" if report["perturb"] else ""), "",
             "Cell: trials in which the object was recognized / trials, then the outline grades of those "
             "trials (good > 75 % of the object covered, bad <= 25 %); 'absent': the object is not in the "
             "scene, so a recognition there is a false positive.", "",
             "| object | " + " | ".join(scenes) + " |", "|---" * (len(scenes) + 1) + "|"]
    for obj in report["objects"]:
        lines.append(f"| {obj['name']} | " + " | ".join(by[(obj['name'], s)] for s in scenes) + " |")
    s = report["summary"]
    g = s["grades"]
    lines += ["", f"Recognized {s['recognized']}/{s['present']} where present "
                  f"(outlines: {g['good']} good, {g['okay']} okay, {g['bad']} bad); "
                  f"false positives {s['false_positives']}/{s['absent']} where absent; "
                  f"median time {s['median_time_ms']} ms per detection."]
    return "\n".join(lines) + "\n"


def _pictures(folder: Path, first: dict[tuple[str, str], tuple[Any, np.ndarray, np.ndarray | None, dict]]) -> list[Path]:
    from seeknav.io.images import write_image
    from seeknav.viz.matches import draw_outline

    written = []
    for (obj, scene), (det, image, true, rec) in first.items():
        pic = draw_outline(image, true, color=(255, 0, 0))
        label = f"{obj}: {'found' if rec['found'] else 'not found'}, score {det.score}, {det.inliers} inliers"
        if rec["grade"] is not None:
            label += f", {rec['grade']} ({100 * rec['coverage']:.1f} %)"
        written.append(write_image(folder / f"{scene}--{obj}.png", draw_outline(pic, det.outline, label=label)))
    return written


# ------------------------------------------------------------------------------- the command
def add_parser(sub: argparse._SubParsersAction) -> None:
    from seeknav.vision.matching import DEFAULT_MIN_SCORE, DEFAULT_RATIO

    p = sub.add_parser("recog-trial", help="recognition trial: objects x scenes x trials from a manifest",
                       description=describe(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("manifest", type=Path, metavar="MANIFEST", help="the trial's manifest (YAML)")
    add_out(p, required=True)
    add_method(p, baseline=True)
    p.add_argument("--trials", type=count_in(1, 1000), default=3, help="trials per object and scene (default 3)")
    p.add_argument("--ratio", type=number_in(0.0, 1.0, lo_open=True), default=DEFAULT_RATIO, help=f"Lowe's ratio (default {DEFAULT_RATIO})")
    p.add_argument("--min-score", type=count_in(1, 100_000), default=DEFAULT_MIN_SCORE,
                   help=f"recognized at this many two-way matches (default {DEFAULT_MIN_SCORE})")
    p.add_argument("--min-inliers", type=count_in(0, 100_000), default=0,
                   help="also require this many homography inliers to count as recognized (default 0: off)")
    p.add_argument("--perturb", action="store_true",
                   help="give each trial its own slightly changed photograph of each scene (see above)")
    p.add_argument("--draw", action="store_true", help="write DIR/pictures/<scene>--<object>.png for trial 1")
    add_seed(p, 0)
    add_json(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from seeknav.errors import BadInput
    from seeknav.io.atomic import write_json_atomic, write_text_atomic

    if args.trials < 1:
        raise BadInput(f"must be >= 1, got {args.trials}", field="--trials")
    manifest = load_manifest(args.manifest, color=args.method == "color-contour")
    options = {} if args.method == "color-contour" else method_options(args)
    report = run_trials(manifest, method=args.method, options=options, trials=args.trials, seed=args.seed,
                        ratio=args.ratio, min_score=args.min_score, min_inliers=args.min_inliers,
                        perturb=args.perturb, keep_first=args.draw)
    first = report.pop("_first", None)
    out = ensure_out_dir(args.out)
    write_json_atomic(out / "recog_trial.json", report)
    table = markdown_table(report)
    write_text_atomic(out / "recog_trial.md", table)
    written = ["recog_trial.json", "recog_trial.md"]
    if first:
        written += [str(p.relative_to(out)) for p in _pictures(out / "pictures", first)]
    if args.json:
        print_json(report)
    else:
        print(table, end="")
        print(f"wrote {out}/: " + " ".join(written[:2]) + (f" and {len(written) - 2} pictures" if first else ""))
    return 0
