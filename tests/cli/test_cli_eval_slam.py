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
