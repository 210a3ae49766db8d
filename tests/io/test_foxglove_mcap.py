"""MCAP for Foxglove: written by FoxgloveMcapWriter, read back with the mcap reader and decoded
with the protobuf descriptors stored in the file (as Foxglove itself does)."""

import math

import numpy as np
import pytest

pytest.importorskip("mcap")
pytest.importorskip("foxglove")
protobuf = pytest.importorskip("google.protobuf")

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory  # noqa: E402
from mcap.reader import make_reader  # noqa: E402

from seeknav.errors import BadInput  # noqa: E402
from seeknav.geometry import Pose2  # noqa: E402
from seeknav.io.foxglove import FoxgloveMcapWriter, ImageDetection, iter_mcap_messages, mcap_topics  # noqa: E402
from seeknav.robot import CameraFrame  # noqa: E402
from seeknav.sensors.camera import PinholeCamera  # noqa: E402
from seeknav.sensors.laser import HOKUYO_URG04LX  # noqa: E402


def decode_all(path):
    """{topic: [(schema name, log_time_ns, decoded protobuf message)]} using only the file's own schemas."""
    classes = {}
    out = {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=True):
            if schema.id not in classes:
                assert schema.encoding == "protobuf" and channel.message_encoding == "protobuf"
                pool = descriptor_pool.DescriptorPool()
                for fd in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
                    pool.Add(fd)
                classes[schema.id] = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
            out.setdefault(channel.topic, []).append(
                (schema.name, message.log_time, classes[schema.id].FromString(message.data)))
    return out


def yaw(q):
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y**2 + q.z**2))


@pytest.fixture
def run_file(tmp_path):
    rng = np.random.default_rng(0)
    ranges = rng.uniform(0.1, 3.9, 682)
    ranges[[3, 7, 11]] = [np.nan, np.inf, 0.0]
    scan = HOKUYO_URG04LX.scan(ranges, stamp=12.25)
    camera = PinholeCamera.from_fov(64, 48, hfov_deg=60)
    image = rng.integers(0, 256, (48, 64), dtype=np.uint8)
    frame = CameraFrame(stamp=12.5, image=image, camera=camera)
    occupancy = np.full((3, 4), -1, dtype=np.int8)
    occupancy[1, :] = [0, 0, 100, 50]
    path = tmp_path / "run.mcap"
    with FoxgloveMcapWriter(path) as out:
        out.write_transform("/tf", 0.0, "base_link", "laser", Pose2(0.1, 0.0, 0.0), z=0.3)
        out.write_scan("/scan", scan)
        out.write_grid("/map", 13.0, occupancy, resolution=0.05, origin=(-1.0, -2.0))
        out.write_poses("/trajectory", 13.0, [Pose2(0, 0, 0), Pose2(1.0, 0.5, math.pi / 2)], frame_id="map")
        out.write_image("/camera/image", frame)
        out.write_image("/camera/image/compressed", frame, compression="png")
        out.write_detections("/camera/detections", 12.5,
                             [ImageDetection(np.array([[1.0, 2.0], [30, 2], [30, 20], [1, 20]]), label="box 12")])
        out.write_log("/speech", 14.0, "Object found, moving forward.")
    return path, dict(ranges=ranges, image=image, occupancy=occupancy)


def test_topics_schemas_and_counts(run_file):
    path, _ = run_file
    topics = mcap_topics(path)
    assert {t: (v.schema, v.count) for t, v in topics.items()} == {
        "/tf": ("foxglove.FrameTransform", 1),
        "/scan": ("foxglove.LaserScan", 1),
        "/map": ("foxglove.Grid", 1),
        "/trajectory": ("foxglove.PosesInFrame", 1),
        "/camera/image": ("foxglove.RawImage", 1),
        "/camera/image/compressed": ("foxglove.CompressedImage", 1),
        "/camera/detections": ("foxglove.ImageAnnotations", 1),
        "/speech": ("foxglove.Log", 1),
    }
    stamps = [r.log_time_ns for r in iter_mcap_messages(path)]
    assert stamps == sorted(stamps) and stamps[0] == 0 and stamps[-1] == 14_000_000_000


def test_round_trip_decodes_to_the_written_values(run_file):
    path, data = run_file
    msgs = decode_all(path)
    _, t_ns, scan = msgs["/scan"][0]
    assert t_ns == 12_250_000_000 and (scan.timestamp.seconds, scan.timestamp.nanos) == (12, 250_000_000)
    assert scan.frame_id == "laser" and len(scan.ranges) == 682
    assert math.isclose(scan.start_angle, HOKUYO_URG04LX.angle_min) and math.isclose(
        scan.end_angle, HOKUYO_URG04LX.angle_max)
    expected = np.where(np.isfinite(data["ranges"]) & (data["ranges"] > 0.02), data["ranges"], 0.0)
    np.testing.assert_array_equal(np.array(scan.ranges), expected)  # float64: bit-exact

    tf = msgs["/tf"][0][2]
    assert (tf.parent_frame_id, tf.child_frame_id) == ("base_link", "laser")
    assert (tf.translation.x, tf.translation.z) == (0.1, 0.3) and tf.rotation.w == 1.0

    grid = msgs["/map"][0][2]
    assert grid.column_count == 4 and grid.cell_stride == 5 and grid.row_stride == 20
    assert grid.cell_size.x == 0.05 and (grid.pose.position.x, grid.pose.position.y) == (-1.0, -2.0)
    cells = np.frombuffer(grid.data, dtype=np.uint8).reshape(3, 4, 5)
    np.testing.assert_array_equal(cells[..., 0].view(np.int8), data["occupancy"])
    assert [f.name for f in grid.fields] == ["occupancy", "red", "green", "blue", "alpha"]
    assert cells[1, 2, 1] == 0 and cells[1, 0, 1] == 255  # occupied black, free white

    poses = msgs["/trajectory"][0][2]
    assert poses.frame_id == "map" and len(poses.poses) == 2
    assert math.isclose(yaw(poses.poses[1].orientation), math.pi / 2) and poses.poses[1].position.y == 0.5

    raw = msgs["/camera/image"][0][2]
    assert (raw.width, raw.height, raw.encoding, raw.step) == (64, 48, "mono8", 64)
    np.testing.assert_array_equal(np.frombuffer(raw.data, np.uint8).reshape(48, 64), data["image"])
    import cv2

    png = msgs["/camera/image/compressed"][0][2]
    assert png.format == "png"
    np.testing.assert_array_equal(cv2.imdecode(np.frombuffer(png.data, np.uint8), cv2.IMREAD_UNCHANGED),
                                  data["image"])

    ann = msgs["/camera/detections"][0][2]
    assert len(ann.points) == 1 and len(ann.points[0].points) == 4 and ann.texts[0].text == "box 12"
    assert (ann.points[0].points[0].x, ann.points[0].points[0].y) == (1.5, 2.5)  # corner-origin pixels

    log = msgs["/speech"][0][2]
    assert log.message == "Object found, moving forward." and log.name == "seeknav" and log.level == 2  # INFO


def test_a_failed_run_leaves_no_file_and_keeps_the_old_one(tmp_path):
    path = tmp_path / "run.mcap"
    path.write_bytes(b"old")
    with pytest.raises(RuntimeError):
        with FoxgloveMcapWriter(path) as out:
            out.write_log("/speech", 1.0, "hello")
            raise RuntimeError("boom")
    assert path.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == ["run.mcap"]


def test_bad_values_are_bad_input(tmp_path):
    with FoxgloveMcapWriter(tmp_path / "x.mcap") as out:
        with pytest.raises(BadInput, match="absolute"):
            out.write_log("speech", 1.0, "x")
        with pytest.raises(BadInput, match="stamp"):
            out.write_log("/speech", -1.0, "x")
        out.write_log("/speech", 1.0, "x")
        with pytest.raises(BadInput, match="carries foxglove.Log"):
            out.write_poses("/speech", 1.0, [Pose2()])
        with pytest.raises(BadInput, match="level"):
            out.write_log("/speech", 1.0, "x", level="loud")
        with pytest.raises(BadInput):
            out.write_grid("/map", 1.0, np.zeros(3), resolution=0.05)
    with pytest.raises(BadInput):
        mcap_topics(tmp_path / "missing.mcap")
    (tmp_path / "junk.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(BadInput):
        mcap_topics(tmp_path / "junk.mcap")


def test_frames_as_jpeg_are_small_and_close_to_the_image(tmp_path):
    import cv2

    # a smooth, camera-like frame (random noise does not compress, a real scene does)
    yy, xx = np.mgrid[0:240, 0:320]
    image = (128 + 60 * np.sin(xx / 17.0) * np.cos(yy / 23.0)).astype(np.uint8)
    frame = CameraFrame(stamp=1.0, image=image, camera=PinholeCamera.from_fov(320, 240, hfov_deg=60))
    path = tmp_path / "jpeg.mcap"
    with FoxgloveMcapWriter(path) as out:
        out.write_image("/camera/image", frame, compression="jpeg")
        out.write_image("/camera/image/png", frame, compression="png")
        with pytest.raises(ValueError):
            out.write_image("/camera/image", frame, compression="webp")
        with pytest.raises(ValueError):
            out.write_image("/camera/image", frame, compression="jpeg", jpeg_quality=101)
    msgs = decode_all(path)
    jpeg, png = msgs["/camera/image"][0][2], msgs["/camera/image/png"][0][2]
    assert jpeg.format == "jpeg" and jpeg.frame_id == "camera_optical"
    assert jpeg.data[:3] == b"\xff\xd8\xff" and jpeg.data[-2:] == b"\xff\xd9"  # JFIF: SOI ... EOI
    assert len(jpeg.data) < len(png.data) / 3
    back = cv2.imdecode(np.frombuffer(jpeg.data, np.uint8), cv2.IMREAD_UNCHANGED)
    assert back.shape == image.shape and back.dtype == np.uint8
    assert np.abs(back.astype(int) - image).mean() < 2.0  # quality 90: under 2 grey levels off on average
