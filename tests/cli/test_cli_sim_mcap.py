"""``seeknav sim`` also writes ``run.mcap`` for Foxglove beside the bag."""

import json

import pytest

from seeknav.cli.main import main

pytest.importorskip("mcap")
pytest.importorskip("foxglove")

from seeknav.io.foxglove import mcap_topics  # noqa: E402
from seeknav.io.outdir import LOCK_NAME, MANIFEST_NAME  # noqa: E402


def test_sim_writes_an_mcap_with_foxglove_schemas(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["sim", "--scenario", "nao-three-landmarks", "--out", str(out), "--duration", "2", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["outputs"]["mcap"] == "run.mcap"
    topics = mcap_topics(out / "run.mcap")
    assert topics["/scan"].schema == "foxglove.LaserScan" and topics["/scan"].count == report["scans"]
    assert topics["/camera/image_raw"].schema == "foxglove.CompressedImage"  # JPEG
    assert topics["/camera/image_raw"].count == report["frames"]
    # base_link -> laser, base_link -> camera, camera -> camera_optical, then odom -> base_link per scan
    assert topics["/tf"].schema == "foxglove.FrameTransform" and topics["/tf"].count == 3 + report["scans"]
    assert topics["/ground_truth/trajectory"].schema == "foxglove.PosesInFrame"
    assert not [p for p in out.iterdir() if p.name.startswith(".") and p.name not in (LOCK_NAME, MANIFEST_NAME)]
