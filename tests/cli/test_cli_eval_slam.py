import json
import math

import numpy as np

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
