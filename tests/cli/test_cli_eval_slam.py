import json
import math

import numpy as np
import pytest

from seeknav.cli.main import main
from seeknav.geometry import Pose2
from seeknav.io.tum import write_tum


def test_eval_slam_reports_a_known_perturbation(tmp_path, capsys):
    ref = [Pose2()]
    for k in range(1, 100):
        ref.append(ref[-1] @ Pose2(0.2, 0.0, 0.05))
    est = [Pose2()]
    for a, b in zip(ref[:-1], ref[1:]):
        est.append(est[-1] @ a.between(b) @ Pose2(0.0, 0.02, 0.0))
    t = np.arange(100) * 0.1
    write_tum(tmp_path / "ref.tum", t, ref)
    write_tum(tmp_path / "est.tum", t, est)
    assert main(["eval-slam", str(tmp_path / "est.tum"), str(tmp_path / "ref.tum"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["matched_poses"] == 100
    assert math.isclose(out["local_translation_m"]["mean"], 0.02, rel_tol=1e-4)
    assert out["local_rotation_deg"]["mean"] < 1e-4


def test_eval_slam_bad_file_is_one_line_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.tum"
    bad.write_text("0 1 2 3\n")
    good = tmp_path / "good.tum"
    write_tum(good, [0.0, 1.0], [Pose2(), Pose2(1, 0, 0)])
    assert main(["eval-slam", str(bad), str(good)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"{bad}:1:" in err and "8 finite numbers" in err
    far = tmp_path / "far.tum"
    write_tum(far, [50.0, 51.0], [Pose2(), Pose2(1, 0, 0)])
    assert main(["eval-slam", str(far), str(good)]) == 2
    assert "matching stamps" in capsys.readouterr().err


def test_eval_slam_with_the_log_says_how_well_each_trajectory_places_the_scans(tmp_path, capsys, data_dir):
    from seeknav.io.laserlog import read_laser_records

    log = data_dir / "laser" / "urg04lx_mines" / "exp2.dat"
    _, recs = read_laser_records(log, max_scans=60)
    t = [r.stamp for r in recs]
    odom = [r.odometry.odom_T_base for r in recs]
    # a trajectory with every pose jittered places consecutive scans worse than the odometry
    rng = np.random.default_rng(1)
    jitter = [p @ Pose2(*rng.normal(0.0, [0.05, 0.05, 0.03])) for p in odom]
    write_tum(tmp_path / "odom.tum", t, odom)
    write_tum(tmp_path / "jitter.tum", t, jitter)
    assert main(["eval-slam", str(tmp_path / "jitter.tum"), str(tmp_path / "odom.tum"), "--log", str(log),
                 "--json"]) == 0
    c = json.loads(capsys.readouterr().out)["scan_consistency"]
    assert c["estimate"]["scans"] == c["reference"]["scans"] == 60
    est, ref = c["estimate"]["consecutive"], c["reference"]["consecutive"]
    assert est["median_m"] > 2 * ref["median_m"] and est["within_3cm"] < ref["within_3cm"]
    assert c["reference"]["revisits"]["median_m"] is None  # 60 scans travel less than 10 m: no revisit
    assert main(["eval-slam", str(tmp_path / "jitter.tum"), str(tmp_path / "odom.tum"), "--log", str(log)]) == 0
    assert "scans placed by the estimate: revisits none, consecutive" in capsys.readouterr().out
    # a trajectory whose stamps match no scan of the log: one line, exit 2
    write_tum(tmp_path / "far.tum", [1e6, 1e6 + 1], [Pose2(), Pose2()])
    assert main(["eval-slam", str(tmp_path / "far.tum"), str(tmp_path / "far.tum"), "--log", str(log)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "match a scan" in err


def _relations_file(path, stamps, poses, pairs):
    lines = []
    for i, j in pairs:
        r = poses[i].between(poses[j])
        lines.append(f"{stamps[i]:.6f} {stamps[j]:.6f} {r.x:.9f} {r.y:.9f} 0 0 0 {r.theta:.9f}")
    path.write_text("\n".join(lines) + "\n")
    return path


def test_eval_slam_relations_report_the_kuemmerle_metric_with_skips_and_pictures(tmp_path, capsys):
    truth = [Pose2()]
    for k in range(1, 200):
        truth.append(truth[-1] @ Pose2(0.1, 0.0, 0.03))
    t = 1000.0 + np.arange(200) * 0.2
    # every estimated step 2 cm too far sideways: a relation over n steps errs by about 2n cm
    est = [Pose2()]
    for a, b in zip(truth[:-1], truth[1:]):
        est.append(est[-1] @ a.between(b) @ Pose2(0.0, 0.02, 0.0))
    write_tum(tmp_path / "est.tum", t, est)
    pairs = [(k, k + 1) for k in range(0, 150, 10)]
    rel = _relations_file(tmp_path / "gt.relations", t, truth, pairs)
    with rel.open("a") as fh:
        fh.write(f"{t[5] + 0.5:.6f} {t[9]:.6f} 0.1 0 0 0 0 0\n")  # a stamp with no pose: skipped
    assert main(["eval-slam", str(tmp_path / "est.tum"), "--relations", str(rel), "--out", str(tmp_path / "o"),
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)["relations"]
    assert out["used"] == len(pairs) and out["skipped"] == 1 and out["skipped_lines"] == [len(pairs) + 1]
    assert math.isclose(out["translation_m"]["mean"], 0.02, rel_tol=1e-3)
    assert out["over_0.5m"] == 0 and out["worst"]["line"] in range(1, len(pairs) + 1)
    per = json.loads((tmp_path / "o" / "relations.json").read_text())
    assert len(per["relations"]) == len(pairs) and per["skipped"] == [len(pairs) + 1]
    assert (tmp_path / "o" / "relations.png").stat().st_size > 10_000
    # the text report says the same
    assert main(["eval-slam", str(tmp_path / "est.tum"), "--relations", str(rel)]) == 0
    text = capsys.readouterr().out
    assert f"{len(pairs)} used, 1 skipped" in text and "0.0200 +-" in text


def test_eval_slam_relations_of_another_log_are_one_line_exit_2(tmp_path, capsys):
    t = np.arange(20) * 0.2
    poses = [Pose2(0.1 * k, 0, 0) for k in range(20)]
    write_tum(tmp_path / "est.tum", t, poses)
    rel = _relations_file(tmp_path / "r.relations", t + 500.0, poses, [(0, 3), (4, 9)])
    assert main(["eval-slam", str(tmp_path / "est.tum"), "--relations", str(rel)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "same log" in err and "stamps" in err
    assert main(["eval-slam", str(tmp_path / "est.tum")]) == 2
    assert "--relations" in capsys.readouterr().err


@pytest.mark.parametrize("line, what", [
    ("1.0 0 0 0 0 0 0 0", "norm 0"),            # a zero quaternion has no rotation
    ("1.0 0 0 0 0 0 0 2", "norm 2"),
    ("1.0 1e12 0 0 0 0 0 1", "beyond"),
    ("0.0 5 0 0 0 0 0 1", "another pose on line 2"),  # the stamp of line 2, another pose
])
def test_eval_slam_refuses_trajectories_that_would_give_wrong_numbers(tmp_path, capsys, line, what):
    bad = tmp_path / "bad.tum"
    bad.write_text("# t x y z qx qy qz qw\n0.0 0 0 0 0 0 0 1\n2.0 1 0 0 0 0 0 1\n" + line + "\n")
    good = tmp_path / "good.tum"
    write_tum(good, [0.0, 1.0, 2.0], [Pose2(), Pose2(0.5, 0, 0), Pose2(1, 0, 0)])
    assert main(["eval-slam", str(bad), str(good)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"{bad}:4:" in err and what in err


def test_eval_slam_json_is_strict_json_even_with_one_pair(tmp_path, capsys):
    write_tum(tmp_path / "a.tum", [0.0, 1.0], [Pose2(), Pose2(1, 0, 0)])
    write_tum(tmp_path / "b.tum", [0.0, 1.0], [Pose2(), Pose2(1.1, 0, 0)])
    assert main(["eval-slam", str(tmp_path / "a.tum"), str(tmp_path / "b.tum"), "--json", "--pairs", "1"]) == 0
    text = capsys.readouterr().out
    assert "NaN" not in text and "Infinity" not in text
    json.loads(text)
    assert main(["eval-slam", str(tmp_path / "a.tum"), str(tmp_path / "b.tum"), "--pairs", "1000000000"]) == 2
    assert "--pairs" in capsys.readouterr().err


def test_slam_on_the_raw_intel_log_meets_the_relations(tmp_path, capsys, data_dir):
    # the first 1500 scans of the raw Intel log (bzip2, read as a stream) against Kuemmerle's relations
    log = data_dir / "laser" / "kuemmerle" / "intel.clf.bz2"
    assert main(["slam", str(log), "--max-scans", "1500", "--out", str(tmp_path / "s"), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["scans"] == 1500 and report["slam"]["loop_attempts"] >= report["slam"]["loop_accepted"] > 0
    rel = data_dir / "laser" / "kuemmerle" / "intel.relations"
    assert main(["eval-slam", str(tmp_path / "s" / "trajectory.tum"), "--relations", str(rel), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)["relations"]
    assert out["used"] > 100 and out["used"] + out["skipped"] == 2984  # the rest is after scan 1500
    assert out["translation_m"]["mean"] < 0.03 and out["rotation_deg"]["mean"] < 0.6 and out["over_0.5m"] == 0
