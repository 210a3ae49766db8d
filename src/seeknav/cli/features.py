"""``seeknav features``: detect and describe the keypoints of an image, write them as text.

One keypoint per line: x, y, scale, orientation (radians), then the descriptor values, under a
documented header (see :mod:`seeknav.io.keypoints`). ``--json`` prints
``{"image", "method", "count", "dimension", "time_ms", "out"}``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from seeknav.cli.common import about, add_json, add_seed, ensure_out_file, print_json


def add_method(p: argparse.ArgumentParser, default: str = "harris-sift", *, baseline: bool = False) -> None:
    from seeknav.vision.features import method_names

    choices = method_names() + (["color-contour"] if baseline else [])
    p.add_argument("--method", default=default, choices=choices, help=f"feature method (default: {default})")
    p.add_argument("--prefilter", choices=("on", "off", "default"), default="default",
                   help="bilateral filter and contrast stretch first (default: the method's own default)")


def method_options(args: argparse.Namespace) -> dict:
    return {} if args.prefilter == "default" else {"prefilter": args.prefilter == "on"}


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("features", help="write an image's keypoints and descriptors to a text file",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("image", type=Path, help="image file (colour is converted to grey)")
    add_method(p)
    p.add_argument("--out", type=Path, required=True, metavar="FILE", help="keypoint text file to write")
    add_seed(p, 0)
    add_json(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from seeknav.io.images import read_gray
    from seeknav.io.keypoints import write_keypoints
    from seeknav.vision.features import create_method

    ensure_out_file(args.out, "--out")
    img = read_gray(args.image)
    method = create_method(args.method, **method_options(args))
    t0 = time.perf_counter()
    with about(args.image):
        feats = method(img)
    ms = (time.perf_counter() - t0) * 1000.0
    write_keypoints(args.out, feats)
    result = {"image": str(args.image), "method": args.method, "count": len(feats), "dimension": feats.dimension,
              "time_ms": round(ms, 3), "out": str(args.out)}
    if args.json:
        print_json(result)
    else:
        print(f"{args.image}: {len(feats)} {args.method} keypoints in {ms:.1f} ms -> {args.out}")
    return 0
