"""Homography accuracy and speed of every seeknav feature method beside plain OpenCV SIFT.

On the Oxford affine sequences in the shared data (``images/oxford_affine``: bikes, boat, graf,
leuven), each img1 is matched against img2..img6 and the estimated homography compared with the
ground truth ``H1toNp``: a pair is correct when the mean error of the four image corners is at
most 3 px (the HPatches measure). Each seeknav method runs its full pipeline (features of both
images, two-way ratio-test matching at 0.8, a MAGSAC++ homography refined on its inliers); the
peer is plain OpenCV SIFT (``cv2.SIFT_create`` defaults, one-way ratio test 0.8, ``cv2.RANSAC``
at 3 px). All run in the same process on one thread, interleaved pair by pair; the time per pair
covers both images' features, the matching and the homography. Also: box.png found in
box_in_scene.png (outline graded against a hand-checked reference outline), and the time of
harris-sift features on 640x480 frames beside OpenCV SIFT's detect-and-compute on the same frames.

Writes ``benchmarks/results/homography.json`` and ``benchmarks/results/homography.md``.

Usage::

    .venv/bin/python benchmarks/homography.py [--repeats 15] [--seed 0] [--methods harris-sift,sift,...]
"""

from __future__ import annotations

import common  # noqa: F401  (sets one thread for numba, OpenMP and BLAS before they load)

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from common import machine  # noqa: E402

from seeknav.data import data_path  # noqa: E402
from seeknav.io.atomic import write_json_atomic, write_text_atomic  # noqa: E402
from seeknav.io.images import read_gray  # noqa: E402
from seeknav.vision.features import create_method, method_names  # noqa: E402
from seeknav.vision.homography import (  # noqa: E402
    estimate_homography,
    grade_outline,
    mean_corner_error,
    outline_coverage,
)
from seeknav.vision.matching import match_features  # noqa: E402
from seeknav.vision.recognition import FeatureRecognizer, train_object_model  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
SEQUENCES = ("bikes", "boat", "graf", "leuven")
PEER = "opencv-sift (plain)"
CORRECT_PX = 3.0
# box.png in box_in_scene.png: corners (clockwise from the box's top-left) picked by hand on the
# scene and checked by drawing them over it; the OpenCV sample ships no ground truth.
BOX_TRUE_OUTLINE = np.array([[118.0, 161.0], [284.0, 175.0], [267.0, 297.0], [88.0, 273.0]])


def load_sequence(root: Path, seq: str) -> tuple[list[np.ndarray], list[np.ndarray]]:
    images = []
    for i in range(1, 7):
        path = next(p for p in (root / seq / f"img{i}.ppm", root / seq / f"img{i}.pgm") if p.exists())
        images.append(read_gray(path))
    return images, [np.loadtxt(root / seq / f"H1to{i}p") for i in range(2, 7)]


def plain_sift_pair(a: np.ndarray, b: np.ndarray, rng: np.random.Generator) -> np.ndarray | None:
    """The peer: OpenCV SIFT, one-way ratio test 0.8, RANSAC 3 px."""
    sift = cv2.SIFT_create()
    ka, da = sift.detectAndCompute(a, None)
    kb, db = sift.detectAndCompute(b, None)
    if da is None or db is None or len(ka) < 2 or len(kb) < 2:
        return None
    knn = cv2.BFMatcher(cv2.NORM_L2).knnMatch(da, db, k=2)
    good = [m[0] for m in knn if len(m) == 2 and m[0].distance < 0.8 * m[1].distance]
    if len(good) < 4:
        return None
    pa = np.float32([ka[m.queryIdx].pt for m in good])
    pb = np.float32([kb[m.trainIdx].pt for m in good])
    cv2.setRNGSeed(int(rng.integers(0, 2**31 - 1)))
    H, _ = cv2.findHomography(pa, pb, cv2.RANSAC, 3.0)
    return H


def seeknav_pair(method, a: np.ndarray, b: np.ndarray, rng: np.random.Generator) -> np.ndarray | None:
    fa, fb = method(a), method(b)
    m = match_features(fa, fb)
    pa, pb = m.points(fa, fb)
    return estimate_homography(pa, pb, rng=rng).H


def run_pairs(names: list[str], seed: int) -> dict:
    root = data_path("images", "oxford_affine")
    methods = {n: create_method(n) for n in names}
    runners = {n: (lambda a, b, rng, m=m: seeknav_pair(m, a, b, rng)) for n, m in methods.items()}
    runners[PEER] = plain_sift_pair
    warm = np.ascontiguousarray(load_sequence(root, "bikes")[0][0][:200, :200])
    for run in runners.values():  # compile numba kernels, load caches
        run(warm, warm, np.random.default_rng(0))
    per = {n: {"pairs": [], "times_s": []} for n in runners}
    for seq in SEQUENCES:
        images, Hs = load_sequence(root, seq)
        h, w = images[0].shape
        for j in range(5):
            for name, run in runners.items():
                rng = np.random.default_rng([seed, j])
                t0 = time.perf_counter()
                H = run(images[0], images[j + 1], rng)
                dt = time.perf_counter() - t0
                err = mean_corner_error(H, Hs[j], w, h) if H is not None else float("inf")
                per[name]["pairs"].append({"sequence": seq, "pair": f"1-{j + 2}",
                                           "error_px": None if not np.isfinite(err) else round(err, 3),
                                           "correct": bool(err <= CORRECT_PX)})
                per[name]["times_s"].append(dt)
    peer_t = statistics.median(per[PEER]["times_s"])
    out = {}
    for name, r in per.items():
        acc = {seq: float(np.mean([p["correct"] for p in r["pairs"] if p["sequence"] == seq])) for seq in SEQUENCES}
        med = statistics.median(r["times_s"])
        out[name] = {"accuracy": acc, "accuracy_overall": float(np.mean([p["correct"] for p in r["pairs"]])),
                     "median_time_ms": round(med * 1000, 2), "time_ratio_to_peer": round(med / peer_t, 3),
                     "pairs": r["pairs"]}
    return out


def run_box(names: list[str], seed: int) -> dict:
    folder = data_path("images", "opencv_samples")
    box, scene = read_gray(folder / "box.png"), read_gray(folder / "box_in_scene.png")
    out = {}
    for name in names:
        rng = np.random.default_rng(seed)
        t0 = time.perf_counter()
        model = train_object_model([box], method=name, rng=rng)
        det = FeatureRecognizer(model).detect(scene, rng=rng)
        dt = time.perf_counter() - t0
        cov = outline_coverage(det.outline, BOX_TRUE_OUTLINE)
        out[name] = {"found": det.found, "score": det.score, "inliers": det.inliers, "coverage": round(cov, 4),
                     "grade": grade_outline(cov), "time_ms": round(dt * 1000, 2),
                     "outline": None if det.outline is None else np.round(det.outline, 2).tolist()}
    return out


def run_frame_times(repeats: int) -> dict:
    """harris-sift features vs OpenCV SIFT detect-and-compute on 640x480 frames, interleaved."""
    root = data_path("images", "oxford_affine")
    frames = {seq: cv2.resize(load_sequence(root, seq)[0][0], (640, 480), interpolation=cv2.INTER_AREA)
              for seq in SEQUENCES}
    hs = create_method("harris-sift")
    sift = cv2.SIFT_create()
    rows = {}
    for seq, img in frames.items():
        hs(img)
        sift.detectAndCompute(img, None)
        th, ts, nh, ns = [], [], 0, 0
        for _ in range(repeats):
            t0 = time.perf_counter()
            nh = len(hs(img))
            th.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            ns = len(sift.detectAndCompute(img, None)[0])
            ts.append(time.perf_counter() - t0)
        mh, ms = statistics.median(th), statistics.median(ts)
        rows[seq] = {"harris_sift_ms": round(mh * 1000, 2), "opencv_sift_ms": round(ms * 1000, 2),
                     "ratio": round(mh / ms, 3), "harris_sift_features": nh, "opencv_sift_features": ns}
    ratios = [r["ratio"] for r in rows.values()]
    return {"frames": rows, "median_ratio": round(statistics.median(ratios), 3)}


def markdown(report: dict) -> str:
    pairs = report["pairs"]
    names = list(pairs)
    lines = [f"# Homography benchmark ({report['machine']['cpu']}, 1 thread)", "",
             "Oxford affine pairs img1 vs img2..6, correct at a mean corner error <= 3 px.", "",
             "| method | " + " | ".join(SEQUENCES) + " | overall | median ms/pair | time ratio to peer |",
             "|---|" + "---|" * (len(SEQUENCES) + 3)]
    for n in names:
        r = pairs[n]
        lines.append(f"| {n} | " + " | ".join(f"{r['accuracy'][s]:.2f}" for s in SEQUENCES)
                     + f" | {r['accuracy_overall']:.2f} | {r['median_time_ms']:.1f} | {r['time_ratio_to_peer']:.2f} |")
    lines += ["", "box.png in box_in_scene.png (coverage of the hand-checked outline):", "",
              "| method | found | score | inliers | coverage | grade | ms |", "|---|---|---|---|---|---|---|"]
    for n, r in report["box"].items():
        lines.append(f"| {n} | {r['found']} | {r['score']} | {r['inliers']} | {r['coverage']:.3f} | {r['grade']} "
                     f"| {r['time_ms']:.1f} |")
    ft = report["frame_640x480"]
    lines += ["", "Features of a 640x480 frame: harris-sift vs OpenCV SIFT detect-and-compute (median ms):", "",
              "| frame | harris-sift | features | OpenCV SIFT | features | ratio |", "|---|---|---|---|---|---|"]
    for seq, r in ft["frames"].items():
        lines.append(f"| {seq} img1 | {r['harris_sift_ms']:.1f} | {r['harris_sift_features']} | "
                     f"{r['opencv_sift_ms']:.1f} | {r['opencv_sift_features']} | {r['ratio']:.2f} |")
    lines += ["", f"Median ratio: {ft['median_ratio']:.2f} (target <= 0.5).", "", "Targets:", ""]
    for k, v in report["targets"].items():
        lines.append(f"- {k}: {'met' if v else 'NOT met'}")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=15, help="timing repeats per 640x480 frame")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--methods", default=",".join(method_names()), help="comma-separated seeknav methods")
    args = ap.parse_args(argv)
    cv2.setNumThreads(1)
    names = [n for n in args.methods.split(",") if n]
    t0 = time.perf_counter()
    pairs = run_pairs(names, args.seed)
    box = run_box(names, args.seed)
    frames = run_frame_times(args.repeats)
    hs = pairs.get("harris-sift")
    targets = {
        "harris-sift accuracy >= plain OpenCV SIFT": bool(hs and hs["accuracy_overall"] >= pairs[PEER]["accuracy_overall"]),
        "harris-sift 640x480 features <= 0.5x OpenCV SIFT": frames["median_ratio"] <= 0.5,
        "box found with a good outline (harris-sift)": bool(box.get("harris-sift", {}).get("grade") == "good"),
    }
    report = {"benchmark": "homography", "machine": machine(), "seed": args.seed, "correct_px": CORRECT_PX,
              "peer": PEER, "pairs": pairs, "box": box, "frame_640x480": frames, "targets": targets,
              "wall_time_s": round(time.perf_counter() - t0, 1)}
    RESULTS.mkdir(parents=True, exist_ok=True)
    write_json_atomic(RESULTS / "homography.json", report)
    md = markdown(report)
    write_text_atomic(RESULTS / "homography.md", md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
