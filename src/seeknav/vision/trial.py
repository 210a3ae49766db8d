"""The wheeled-robot study's recognition test: objects x scenes x trials.

Each object of the manifest is trained once (``method``; the first training image is the
reference view), then looked for in every scene, ``trials`` times. In each trial an object is
*recognized* or not (the recognizer's rule: ``score >= min_score`` two-way matches, and, with
``min_inliers=K``, at least K homography inliers too), and where the scene's true outline is
known the estimated outline is graded as in the study (``grade_outline`` of
``seeknav.vision.homography``): *good* when it covers more than 75 % of the object, *okay* at
75 % or less, *bad* at 25 % or less (no outline counts as 0 %).

Trials differ by their random seeds: trial k (1-based) of object o in scene s (0-based places in
the manifest) seeds the RANSAC (USAC) homography with ``numpy.random.default_rng([seed, k, s,
o])``; training object o uses ``default_rng([seed, 0, 0, o])``. With ``perturb`` each
trial also sees its own slightly changed photograph of each scene, drawn from
``default_rng([seed, k, s])`` and shared by the objects: a brightness gain in [0.85, 1.15] and
offset in [-15, 15] grey levels, Gaussian noise of 2 grey levels, then a similarity warp about
the image centre (rotation in [-3, 3] degrees, scale in [0.95, 1.05], shift in [-5, 5] px per
axis; bilinear, border replicated); the true outlines move with the warp.

:func:`run_trials` returns a JSON-ready report: one record per object x scene x trial
(``found``, ``score``, ``inliers``, ``confident`` (see
:func:`~seeknav.vision.recognition.detection_confidence`), ``coverage``, ``grade``,
``time_ms`` = the scene's features
plus this object's matching and homography, and the estimated ``outline``), then per-cell and
overall summaries; :func:`markdown_table` makes the study's table of it (a row per object, a
column per scene, cells such as ``3/3 good``: recognized in 3 of 3 trials, every outline good).
Manifests are read by :mod:`seeknav.io.recog_manifest`; ``seeknav recog-trial`` runs them.
"""

from __future__ import annotations

import os
import platform
import statistics
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import cv2
import numpy as np

from seeknav.errors import BadInput
from seeknav.vision.homography import grade_outline, outline_coverage
from seeknav.vision.matching import DEFAULT_MIN_SCORE, DEFAULT_RATIO
from seeknav.vision.recognition import make_recognizer

__all__ = ["ABSENT", "PRESENT", "TrialObject", "TrialScene", "Manifest", "perturb_scene", "run_trials",
           "markdown_table"]

ABSENT, PRESENT = "absent", "present"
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
           seed: int, tilts: Sequence[float]) -> list[tuple[Any, float]]:
    out = []
    for o_idx, obj in enumerate(manifest.objects):
        t0 = time.perf_counter()
        rec = make_recognizer(method, list(obj.images), rng=np.random.default_rng([seed, 0, 0, o_idx]),
                              options=options, ratio=ratio, min_score=min_score, outline=obj.outline,
                              tilts=tilts)
        out.append((rec, (time.perf_counter() - t0) * 1000.0))
    return out


def run_trials(manifest: Manifest, *, method: str = "harris-sift", options: dict[str, Any] | None = None,
               trials: int = 3, seed: int = 0, ratio: float | None = None, min_score: int | None = None,
               min_inliers: int = 0, perturb: bool = False, tilts: Sequence[float] = (),
               on_progress: Callable[[int, int], None] | None = None, keep_first: bool = False) -> dict[str, Any]:
    """Run the protocol: every object in every scene, ``trials`` times.

    Parameters
    ----------
    manifest
        From :func:`seeknav.io.recog_manifest.load_manifest`.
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
    tilts
        Train each object on simulated oblique views too (see
        :func:`~seeknav.vision.recognition.make_recognizer`).
    on_progress
        Called as ``on_progress(done, total)`` after each scene of each trial.
    keep_first
        Also return, under ``"_first"``, trial 1's detections and scene images (for pictures).

    Returns
    -------
    dict
        JSON-ready report: ``results`` (one record per object x scene x trial), ``cells``
        (per object x scene) and ``summary``.
    """
    if trials < 1:
        raise BadInput(f"must be >= 1, got {trials}", field="--trials")
    if min_inliers < 0:
        raise BadInput(f"must be >= 0, got {min_inliers}", field="--min-inliers")
    ratio = DEFAULT_RATIO if ratio is None else float(ratio)
    min_score = DEFAULT_MIN_SCORE if min_score is None else int(min_score)
    trained = _train(manifest, method=method, options=options or {}, ratio=ratio, min_score=min_score, seed=seed,
                     tilts=() if method == "color-contour" else tilts)
    color = method == "color-contour"
    results: list[dict[str, Any]] = []
    first: dict[tuple[str, str], tuple[Any, np.ndarray, np.ndarray | None, dict]] = {}
    total = trials * len(manifest.scenes)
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
                det = (rec.detect(image, rng=rng) if color else
                       rec.detect_features(feats, rng=rng, scene_size=(image.shape[1], image.shape[0])))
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
                    "confident": bool(det.confident and det.inliers >= min_inliers),
                    "coverage": None if coverage is None else round(float(coverage), 4),
                    "grade": None if coverage is None else grade_outline(coverage),
                    "time_ms": round(ms, 3), "features_ms": round(feat_ms, 3),
                    "outline": None if det.outline is None else np.round(det.outline, 2).tolist(),
                    **({"perturbation": params} if params is not None else {}),
                })
                if keep_first and k == 1:
                    first[(obj.name, scene.name)] = (det, image, true, results[-1])
            if on_progress is not None:
                on_progress((k - 1) * len(manifest.scenes) + s_idx + 1, total)
    report = _report(manifest, results, method=method, options=options or {}, trials=trials, seed=seed,
                     ratio=ratio, min_score=min_score, min_inliers=min_inliers, perturb=perturb,
                     tilts=list(tilts), train_ms=[ms for _, ms in trained])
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
