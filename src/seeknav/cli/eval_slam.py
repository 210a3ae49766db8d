"""seeknav eval-slam: the accuracy of an estimated trajectory, against ground-truth relations or a reference.

The estimate is a TUM trajectory (t x y z qx qy qz qw) with the log's own stamps, in the
robot's odometry frame (what seeknav slam and seeknav odom write).

With --relations FILE (the Freiburg benchmark's relations: t1 t2 x y z roll pitch yaw, the
pose at t2 in the frame of the pose at t1) it reports the metric of Kümmerle et al. 2009 as
Cartographer's compute_relations_metrics computes it: for each relation the estimated poses
P1, P2 at t1 and t2, E = (P1^-1 P2) expected^-1; the mean and sample standard deviation of
|translation(E)| (m), of its square, of |rotation(E)| (deg) and of its square; how many
relations were used and how many skipped (a stamp with no pose within --max-dt, default 0.1 s
here: counted and listed, never dropped silently), how many err by more than 0.5 m, and the
worst relation. With --out DIR it also writes relations.json (every relation's error) and
relations.png (their histograms).

With a reference REF.tum (another trajectory, e.g. a SLAM output; not ground truth) it reports
the relative error over consecutive pose pairs (local) and random pairs (global), translation
in metres and rotation in degrees (mean and standard deviation), and the absolute trajectory
error after SE(2) alignment. Poses are matched by stamp (--max-dt, default 0.01 s here), in
the order of the reference's stamps, so neither file's order matters.

With --log LOG (the laser log both trajectories belong to) it also says how well the log's
scans agree when each trajectory places them, which needs no ground truth: at revisited
places (each scan against the scans within 5 m of it after at least 10 m of travel) and
between consecutive scans; the median point-to-surface distance and the share within 3 cm.
A reference whose scans agree less than the estimate's is itself in error by about that much.

A trajectory with two different poses at one stamp, a quaternion that is not of unit length
or a coordinate beyond 1e7 m is an error naming the file and line.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from seeknav.cli.common import add_json, add_out, add_seed, describe, ensure_out_dir, print_json


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("eval-slam", help="error of a trajectory against ground-truth relations or a reference",
                       description=describe(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("estimate", type=Path, metavar="EST.tum")
    p.add_argument("reference", type=Path, metavar="REF.tum", nargs="?", default=None,
                   help="a reference trajectory to compare with (optional with --relations)")
    p.add_argument("--relations", type=Path, metavar="FILE",
                   help="ground-truth relations (t1 t2 x y z roll pitch yaw): the Kuemmerle et al. metric")
    p.add_argument("--log", type=Path, metavar="LOG",
                   help="the laser log of the trajectories: also report how well its scans agree when placed by each")
    p.add_argument("--pairs", type=int, default=1000,
                   help="random pose pairs for the global error against REF (default 1000, at most 10^6)")
    p.add_argument("--max-dt", type=float, default=None, metavar="S",
                   help="largest stamp difference of matched poses, seconds (default 0.1 for relations, "
                        "0.01 against REF)")
    add_out(p)
    add_seed(p, default=0)
    add_json(p)
    p.set_defaults(run=run)


_MAX_PAIRS = 1_000_000


def run(args: argparse.Namespace) -> int:
    import math

    import numpy as np

    from seeknav.errors import BadInput
    from seeknav.io.tum import read_tum

    if args.reference is None and args.relations is None:
        raise BadInput("give REF.tum or --relations FILE (or both)", field="reference")
    if not 1 <= args.pairs <= _MAX_PAIRS:
        raise BadInput(f"must be in [1, {_MAX_PAIRS}], got {args.pairs}", field="--pairs")
    if args.max_dt is not None and not (0 <= args.max_dt <= 1e6 and math.isfinite(args.max_dt)):
        raise BadInput(f"must be a non-negative number of seconds, got {args.max_dt}", field="--max-dt")
    if args.out is not None:
        ensure_out_dir(args.out)
    est_t, est = read_tum(args.estimate, unique_stamps=True)
    result: dict = {"estimate": str(args.estimate)}
    if args.relations is not None:
        result["relations"] = _relations(args, est_t, est)
    if args.reference is not None:
        from seeknav.slam.metrics import evaluate_trajectory

        ref_t, ref = read_tum(args.reference, unique_stamps=True)
        max_dt = 0.01 if args.max_dt is None else args.max_dt
        try:
            errors = evaluate_trajectory(est_t, est, ref_t, ref, global_pairs=args.pairs, max_dt=max_dt,
                                         rng=np.random.default_rng(args.seed))
        except BadInput as exc:
            raise BadInput(exc.message, source=f"{args.estimate} vs {args.reference}", field=exc.field) from None
        result.update({"reference": str(args.reference), **errors.as_dict()})
        if args.log is not None:
            from seeknav.io.laserlog import read_laser_records

            _, records = read_laser_records(args.log)
            result["scan_consistency"] = {
                "estimate": _scan_consistency(records, args.log, est_t, est, max_dt, args.estimate),
                "reference": _scan_consistency(records, args.log, ref_t, ref, max_dt, args.reference)}
    elif args.log is not None:
        raise BadInput("--log compares the scans under EST.tum and REF.tum: give REF.tum too", field="--log")
    if args.json:
        print_json(result)
        return 0
    if "relations" in result:
        r = result["relations"]
        t, a = r["translation_m"], r["rotation_deg"]
        print(f"relations: {r['used']} used, {r['skipped']} skipped (no pose within {r['max_dt_s']} s)")
        print(f"  translation: {t['mean']:.4f} +- {t['std']:.4f} m (median {t['median']:.4f}, max {t['max']:.3f}); "
              f"{r['over_0.5m']} over 0.5 m")
        print(f"  rotation:    {a['mean']:.3f} +- {a['std']:.3f} deg (median {a['median']:.3f}, max {a['max']:.2f})")
        w = r["worst"]
        print(f"  worst: {w['file']}:{w['line']} ({w['t1']:.6f} -> {w['t2']:.6f}): "
              f"{w['translation_m']:.3f} m, {w['rotation_deg']:.2f} deg")
    if args.reference is not None:
        e = result
        lt, lr = e["local_translation_m"], e["local_rotation_deg"]
        gt, gr = e["global_translation_m"], e["global_rotation_deg"]
        print(f"against {args.reference} (matched poses: {e['matched_poses']}):")
        print(f"  local  (consecutive pairs): {lt['mean']:.4f} +- {lt['std']:.4f} m, {lr['mean']:.3f} +- {lr['std']:.3f} deg")
        print(f"  global (random pairs):      {gt['mean']:.4f} +- {gt['std']:.4f} m, {gr['mean']:.3f} +- {gr['std']:.3f} deg")
        print(f"  ATE after alignment:        {e['ate_rmse_m']:.4f} m RMSE, {e['ate_m']['median']:.4f} m median")
    for who, c in result.get("scan_consistency", {}).items():
        print(f"scans placed by the {who}: " + ", ".join(
            f"{kind} {_cell(c[kind])}" for kind in ("revisits", "consecutive")) + f" ({c['scans']} scans)")
    return 0


def _relations(args: argparse.Namespace, est_t, est) -> dict:
    """The relation metric of the estimate, with its outputs in ``--out``."""
    import numpy as np

    from seeknav.errors import BadInput
    from seeknav.io.relations import read_relations
    from seeknav.slam.metrics import relation_errors

    rel = read_relations(args.relations)
    max_dt = 0.1 if args.max_dt is None else args.max_dt
    errors = relation_errors(est_t, est, rel.t1, rel.t2, rel.expected, max_dt=max_dt)
    if errors.used == 0:
        raise BadInput(f"none of the {len(rel)} relations has poses within {max_dt} s of both its stamps "
                       f"(estimate stamps {est_t.min():.3f} .. {est_t.max():.3f}, relations "
                       f"{min(rel.t1.min(), rel.t2.min()):.3f} .. {max(rel.t1.max(), rel.t2.max()):.3f}): "
                       "are they of the same log?", source=args.estimate, field="stamps")
    k = errors.worst()
    at = int(np.flatnonzero(errors.index == k)[0])  # its place among the evaluated relations
    worst = {"file": str(args.relations), "line": int(rel.lines[k]), "t1": float(rel.t1[k]), "t2": float(rel.t2[k]),
             "translation_m": float(errors.translation[at]), "rotation_deg": float(np.degrees(errors.rotation[at]))}
    out = {"file": str(args.relations), **errors.summary(), "worst": worst,
           "skipped_lines": [int(rel.lines[i]) for i in errors.skipped_index[:20]]}
    if args.out is not None:
        from seeknav.io.atomic import write_json_atomic
        from seeknav.viz.metrics import relation_errors_figure
        from seeknav.viz.world import save_figure

        per = [{"line": int(rel.lines[i]), "t1": float(rel.t1[i]), "t2": float(rel.t2[i]),
                "translation_m": float(t), "rotation_deg": float(np.degrees(r))}
               for i, t, r in zip(errors.index, errors.translation, errors.rotation)]
        write_json_atomic(args.out / "relations.json", {**out, "relations": per,
                                                        "skipped": [int(rel.lines[i]) for i in errors.skipped_index]})
        save_figure(relation_errors_figure(errors.translation, np.degrees(errors.rotation),
                                           title=f"{args.estimate.name}: {errors.used} relations of {args.relations.name}"),
                    args.out / "relations.png")
        out["outputs"] = {"relations": "relations.json", "picture": "relations.png"}
    return out


def _cell(c: dict) -> str:
    if c["median_m"] is None:
        return "none"
    return f"{100 * c['median_m']:.2f} cm median, {100 * c['within_3cm']:.1f} % within 3 cm"


def _scan_consistency(records, log_path: Path, stamps, poses, max_dt: float, trajectory: Path) -> dict:
    """Revisit and consecutive consistency of the log's scans (``records``) placed by one trajectory."""
    from seeknav.errors import BadInput
    from seeknav.slam.metrics import associate, consecutive_consistency, revisit_consistency

    i_traj, i_scan = associate(stamps, [r.stamp for r in records], max_dt=max_dt)
    if len(i_traj) < 2:
        raise BadInput(f"only {len(i_traj)} poses match a scan of {log_path} by stamp (within {max_dt} s)",
                       source=trajectory, field="stamps")
    order = sorted(range(len(i_scan)), key=lambda k: i_scan[k])  # in the log's order
    pts = [records[i_scan[k]].base_points() for k in order]
    placed = [poses[i_traj[k]] for k in order]
    return {"scans": len(placed), "revisits": revisit_consistency(pts, placed).summary(),
            "consecutive": consecutive_consistency(pts, placed).summary()}
