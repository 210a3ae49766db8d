"""``seeknav recognize``: train on images of an object, then look for it in scenes.

Usage: ``seeknav recognize --train OBJ1.png [--train OBJ2.png ...] SCENE... [options]``, options
and scenes in any order. ``--train`` names one image of the object, and is given once per
training image (the first is the reference view), or once with an object model file (``.npz``,
see ``--save-model``). Each scene gives one JSON object (with
``--json``, one per line): ``scene``, ``found``, ``score`` (two-way matches; recognized at
``score >= --min-score``), ``inliers``, ``outline`` (four [x, y] corners in the scene, or
null), ``homography`` (model to scene, or null) and ``time_ms`` (scene features, matching,
homography). ``--draw DIR`` writes ``DIR/<scene>-matches.png`` and ``DIR/<scene>-outline.png``.
``--method color-contour`` runs the colour-contour baseline instead. ``--views`` also trains on
simulated oblique views of the reference image (affine view synthesis at tilts sqrt(2) and 2),
for objects seen at 45-60 degrees off their normal.

Each result also says how sure it is: ``confident`` (the recommended gate) and ``confidence``
(``inlier_ratio``, ``anisotropy`` of the homography, apparent ``scale``, ``log10_nfa``; null
without a homography), see :func:`seeknav.vision.recognition.detection_confidence`.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from seeknav.cli.common import about, add_json, add_seed, count_in, ensure_out_dir, ensure_out_file, number_in
from seeknav.cli.features import add_method, method_options


def add_parser(sub: argparse._SubParsersAction) -> None:
    from seeknav.vision.matching import DEFAULT_MIN_SCORE, DEFAULT_RATIO

    p = sub.add_parser("recognize", help="recognize a trained object in scene images", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--train", type=Path, action="append", required=True, metavar="IMG",
                   help="a training image of the object (give --train once per image; the first is the "
                        "reference view), or one .npz object model")
    p.add_argument("scenes", type=Path, nargs="*", metavar="SCENE")
    _scenes_anywhere(p)
    add_method(p, baseline=True)
    p.add_argument("--ratio", type=number_in(0.0, 1.0, lo_open=True), default=DEFAULT_RATIO, help=f"Lowe's ratio (default {DEFAULT_RATIO})")
    p.add_argument("--min-score", type=count_in(1, 100_000), default=DEFAULT_MIN_SCORE,
                   help=f"recognized at this many two-way matches (default {DEFAULT_MIN_SCORE})")
    p.add_argument("--views", action="store_true",
                   help="also train on simulated oblique views of the reference image (affine view synthesis)")
    p.add_argument("--save-model", type=Path, default=None, metavar="FILE", help="write the trained model (.npz)")
    p.add_argument("--draw", type=Path, default=None, metavar="DIR", help="write match and outline pictures here")
    add_seed(p, 0)
    add_json(p)
    p.set_defaults(run=run)


def _scenes_anywhere(p: argparse.ArgumentParser) -> None:
    """Let the scene paths stand anywhere among the options.

    argparse fills a ``nargs="*"`` positional once, at its first chance (often empty, when an
    option comes first), and leaves later positionals unrecognized; here those are scenes, in
    their order on the command line. Anything that looks like an option is still an error.
    """
    parse = type(p).parse_known_args

    def parse_known_args(args=None, namespace=None):  # noqa: ANN001, ANN202 (argparse's signature)
        ns, extra = parse(p, args, namespace)
        if getattr(ns, "scenes", None) is not None:
            ns.scenes = list(ns.scenes) + [Path(a) for a in extra if not a.startswith("-")]
        return ns, [a for a in extra if a.startswith("-")]

    p.parse_known_args = parse_known_args  # type: ignore[method-assign]


def run(args: argparse.Namespace) -> int:
    from seeknav.errors import BadInput
    from seeknav.io.images import read_color, read_gray, write_image
    from seeknav.vision.affine_views import DEFAULT_TILTS
    from seeknav.vision.recognition import FeatureRecognizer, make_recognizer

    if not args.scenes:
        raise BadInput("no scene images: give them as arguments (--train A.png --train B.png SCENE.png)",
                       field="SCENE")
    if args.min_score < 1:
        raise BadInput(f"must be at least 1, got {args.min_score}", field="--min-score")
    if args.save_model is not None:
        ensure_out_file(args.save_model, "--save-model")
    rng = np.random.default_rng(args.seed)
    color = args.method == "color-contour"
    if len(args.train) > 1 and any(p.suffix == ".npz" for p in args.train):
        raise BadInput("an object model file (.npz) is the only --train, not one of several", field="--train")
    if args.train[0].suffix == ".npz":
        if color:
            raise BadInput("the colour-contour baseline trains from images, not a model file", field="--train")
        from seeknav.io.object_model import load_object_model

        model = load_object_model(args.train[0])
        recognizer = FeatureRecognizer(model, ratio=args.ratio, min_score=args.min_score)
    else:
        images = [read_color(p) if color else read_gray(p) for p in args.train]
        with about(", ".join(map(str, args.train))):
            recognizer = make_recognizer(args.method, images, rng=rng, options=method_options(args),
                                         ratio=args.ratio, min_score=args.min_score,
                                         tilts=DEFAULT_TILTS if args.views and not color else ())
    if args.save_model is not None:
        if color:
            raise BadInput("the colour-contour baseline has no model file", field="--save-model")
        from seeknav.io.object_model import save_object_model

        save_object_model(args.save_model, recognizer.model)
    if args.draw is not None:
        ensure_out_dir(args.draw, "--draw")
    for scene_path in args.scenes:
        scene = read_color(scene_path) if color else read_gray(scene_path)
        t0 = time.perf_counter()
        with about(scene_path):
            if color:
                det, scene_feats = recognizer.detect(scene, rng=rng), None
            else:
                scene_feats = recognizer.extractor(scene)
                det = recognizer.detect_features(scene_feats, rng=rng, scene_size=(scene.shape[1], scene.shape[0]))
        ms = (time.perf_counter() - t0) * 1000.0
        result = {"scene": str(scene_path), **det.to_json(), "time_ms": round(ms, 3)}
        if args.draw is not None:
            from seeknav.viz.matches import draw_matches, draw_outline

            stem = scene_path.stem
            label = f"found, score {det.score}" if det.found else f"not found, score {det.score}"
            write_image(args.draw / f"{stem}-outline.png", draw_outline(scene, det.outline, label=label))
            if scene_feats is not None and args.train[0].suffix != ".npz":
                ref = read_gray(args.train[0])
                pa, pb = det.matches.points(recognizer.model.features, scene_feats)
                write_image(args.draw / f"{stem}-matches.png", draw_matches(ref, scene, pa, pb, outline_b=det.outline))
        if args.json:
            sys.stdout.write(json.dumps(result) + "\n")
        else:
            where = "" if det.outline is None else f", outline {np.round(det.outline).astype(int).tolist()}"
            print(f"{scene_path}: {'found' if det.found else 'not found'} (score {det.score}, "
                  f"{det.inliers} inliers{where}, {ms:.1f} ms)")
    return 0
