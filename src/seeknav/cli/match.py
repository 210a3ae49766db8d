"""``seeknav match``: match two images and fit the homography from the first to the second.

Features of both images, two-way ratio-test matching by descriptor angle (Hamming for binary
descriptors), then a MAGSAC++ homography (:func:`seeknav.vision.pair.fit_pair`). By default
IMG1 is also described as seen from oblique viewpoints (affine view synthesis at tilts sqrt(2)
and 2, :mod:`seeknav.vision.affine_views`; the ratio test is then FGINN), which is what makes
strongly slanted views of a plane match, and shrunk half a pyramid step (a zoom that falls
between harris-sift's scales); ``--no-views`` turns that off (faster, frontal views
only; binary descriptors, ORB and AKAZE, never use the views). ``--json`` prints ``{"matches", "inliers", "homography", "time_ms"}``: ``homography``
(a 3x3 list, or null) maps pixels of IMG1 into IMG2, and ``time_ms`` covers both images'
features (with IMG1's views), the matching and the homography.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from seeknav.cli.common import about, add_json, add_seed, ensure_out_file, number_in, print_json
from seeknav.cli.features import add_method, capped_method, method_options


def add_parser(sub: argparse._SubParsersAction) -> None:
    from seeknav.vision.matching import DEFAULT_RATIO

    p = sub.add_parser("match", help="match two images and estimate the homography between them",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("image1", type=Path)
    p.add_argument("image2", type=Path)
    add_method(p)
    p.add_argument("--ratio", type=number_in(0.0, 1.0, lo_open=True), default=DEFAULT_RATIO,
                   help=f"Lowe's ratio (default {DEFAULT_RATIO})")
    p.add_argument("--views", action=argparse.BooleanOptionalAction, default=True,
                   help="also describe IMG1 seen obliquely (affine view synthesis) and half a pyramid step "
                        "smaller (default on)")
    p.add_argument("--draw", type=Path, default=None, metavar="FILE", help="write a picture of the matches (PNG)")
    add_seed(p, 0)
    add_json(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from seeknav.errors import BadInput
    from seeknav.io.images import read_gray
    from seeknav.vision.affine_views import DEFAULT_TILTS, HALF_STEP_ZOOMS, synthesized_features
    from seeknav.limits import MAX_MATCH_FEATURES
    from seeknav.vision.pair import SYNTHESIS_SEPARATION, MatchOptions, fit_pair

    if args.draw is not None:
        ensure_out_file(args.draw, "--draw")
    a, b = read_gray(args.image1), read_gray(args.image2)
    # no more features described per image (and per view) than matching compares
    method = capped_method(args.method, method_options(args), None, cap=MAX_MATCH_FEATURES)
    rng = np.random.default_rng(args.seed)
    if not 0 < args.ratio <= 1:
        raise BadInput(f"must be in (0, 1], got {args.ratio}", field="--ratio")
    t0 = time.perf_counter()
    views = args.views and not method.binary  # FGINN, which the views need, is for float descriptors
    with about(args.image1):
        fa = synthesized_features(method, a, tilts=DEFAULT_TILTS, zooms=HALF_STEP_ZOOMS) if views else method(a)
    with about(args.image2):
        fb = method(b)
    fit = fit_pair(fa, fb, rng=rng, options=MatchOptions(ratio=args.ratio,
                                                         separation=SYNTHESIS_SEPARATION if views else None))
    m, hom = fit.matches, fit.homography
    ms = (time.perf_counter() - t0) * 1000.0
    result = {"matches": len(m), "inliers": hom.n_inliers,
              "homography": None if hom.H is None else hom.H.tolist(), "time_ms": round(ms, 3)}
    if args.draw is not None:
        from seeknav.io.images import write_image
        from seeknav.viz.matches import draw_matches

        pa, pb = fit.used.points(fa, fb)
        write_image(args.draw, draw_matches(a, b, pa, pb, inliers=hom.inliers))
    if args.json:
        print_json(result)
    else:
        print(f"{len(m)} two-way matches, {hom.n_inliers} homography inliers, {ms:.1f} ms"
              + ("" if hom.found else " (no homography)"))
    return 0
