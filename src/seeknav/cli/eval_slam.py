"""seeknav eval-slam: the accuracy of an estimated trajectory against a reference.

Both files are TUM trajectories (t x y z qx qy qz qw); poses are matched by time stamp.
Reports the relative error of Kümmerle et al. 2009 over consecutive pose pairs (local) and
random pairs (global), translation in metres and rotation in degrees (mean and standard
deviation), and the absolute trajectory error after SE(2) alignment.

With ``--log LOG`` (the laser log both trajectories belong to) it also says how well the
log's scans agree when each trajectory places them, which needs no ground truth: at revisited
places (each scan against the scans within 5 m of it after at least 10 m of travel) and
between consecutive scans; the median point-to-surface distance and the share within 3 cm.
A reference whose scans agree less than the estimate's is itself in error by about that much.
Poses are matched to scans by stamp (``--max-dt``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from seeknav.cli.common import add_json, add_seed, describe, print_json


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("eval-slam", help="relative and absolute error of a trajectory against a reference",
                       description=describe(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("estimate", type=Path, metavar="EST.tum")
    p.add_argument("reference", type=Path, metavar="REF.tum")
    p.add_argument("--log", type=Path, metavar="LOG",
                   help="the laser log of both trajectories: also report how well its scans agree when placed by each")
    p.add_argument("--pairs", type=int, default=1000, help="random pose pairs for the global error (default 1000)")
    p.add_argument("--max-dt", type=float, default=0.01, metavar="S",
                   help="largest stamp difference of matched poses, seconds (default 0.01)")
    add_seed(p, default=0)
    add_json(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from seeknav.errors import BadInput
    from seeknav.io.tum import read_tum
    from seeknav.slam.metrics import evaluate_trajectory

    if args.pairs < 1:
        raise BadInput(f"must be >= 1, got {args.pairs}", field="--pairs")
    if not (args.max_dt >= 0 and np.isfinite(args.max_dt)):
        raise BadInput(f"must be a non-negative number of seconds, got {args.max_dt}", field="--max-dt")
    est_t, est = read_tum(args.estimate)
    ref_t, ref = read_tum(args.reference)
    try:
        errors = evaluate_trajectory(est_t, est, ref_t, ref, global_pairs=args.pairs, max_dt=args.max_dt,
                                     rng=np.random.default_rng(args.seed))
    except BadInput as exc:
        raise BadInput(exc.message, source=f"{args.estimate} vs {args.reference}", field=exc.field) from None
    result = errors.as_dict()
    if args.log is not None:
        from seeknav.io.laserlog import read_laser_records

        _, records = read_laser_records(args.log)
        result["scan_consistency"] = {
            "estimate": _scan_consistency(records, args.log, est_t, est, args.max_dt, args.estimate),
            "reference": _scan_consistency(records, args.log, ref_t, ref, args.max_dt, args.reference)}
    if args.json:
        print_json(result)
        return 0
    lt, lr = errors.local_translation_m, errors.local_rotation_deg
    gt, gr = errors.global_translation_m, errors.global_rotation_deg
    print(f"matched poses: {errors.matched_poses}")
    print(f"local  (consecutive pairs): {lt.mean:.4f} +- {lt.std:.4f} m, {lr.mean:.3f} +- {lr.std:.3f} deg")
    print(f"global (random pairs):      {gt.mean:.4f} +- {gt.std:.4f} m, {gr.mean:.3f} +- {gr.std:.3f} deg")
    print(f"ATE after alignment:        {errors.ate_rmse_m:.4f} m RMSE, {errors.ate_m.median:.4f} m median")
    for who, c in result.get("scan_consistency", {}).items():
        print(f"scans placed by the {who}: " + ", ".join(
            f"{kind} {_cell(c[kind])}" for kind in ("revisits", "consecutive")) + f" ({c['scans']} scans)")
    return 0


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
