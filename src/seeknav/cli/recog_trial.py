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
matching and homography, ``confident`` (the detection's confidence gate, see ``seeknav
recognize``) and the estimated ``outline``; then per-cell and overall summaries)
and ``DIR/recog_trial.md`` (the study's table: a row per object, a column per scene, cells such
as ``3/3 good``: recognized in 3 of 3 trials, every outline good). ``--draw`` also writes
``DIR/pictures/<scene>--<object>.png`` for the first trial (true outline blue, estimate green).
``--views`` trains each object on simulated oblique views of its reference image as well
(affine view synthesis); such a recognizer counts only confident detections.

The manifest's format is in :mod:`seeknav.io.recog_manifest`, for example::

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

A true outline is four ``[x, y]`` scene pixels in the order of the object's outline corners;
``present`` marks an object that is there with no known outline; an object a scene does not
list is absent from it. A malformed manifest (or an unreadable image in it) exits with code 2
and one line naming the file, line and field, before anything is written.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from seeknav.cli.common import (
    add_json, add_out, add_seed, count_in, describe, ensure_out_dir, number_in, print_json, progress,
)
from seeknav.cli.features import add_method, method_options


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
    p.add_argument("--views", action="store_true",
                   help="also train on simulated oblique views of each reference image (affine view synthesis)")
    p.add_argument("--draw", action="store_true", help="write DIR/pictures/<scene>--<object>.png for trial 1")
    add_seed(p, 0)
    add_json(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from seeknav.errors import BadInput
    from seeknav.io.atomic import write_json_atomic, write_text_atomic
    from seeknav.io.recog_manifest import load_manifest
    from seeknav.vision.affine_views import DEFAULT_TILTS
    from seeknav.vision.trial import markdown_table, run_trials

    if args.trials < 1:
        raise BadInput(f"must be >= 1, got {args.trials}", field="--trials")
    manifest = load_manifest(args.manifest, color=args.method == "color-contour")
    options = {} if args.method == "color-contour" else method_options(args)
    with progress(args.trials * len(manifest.scenes), "recognition trials") as update:
        report = run_trials(manifest, method=args.method, options=options, trials=args.trials, seed=args.seed,
                            ratio=args.ratio, min_score=args.min_score, min_inliers=args.min_inliers,
                            perturb=args.perturb, tilts=DEFAULT_TILTS if args.views else (), on_progress=lambda done, _total: update(done),
                            keep_first=args.draw)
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
