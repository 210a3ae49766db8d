"""Tests of seeknav.io.ros2bag: ROS 2 bags written and read back, checked with rosbags itself."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability, QosReliability
from rosbags.rosbag2 import Writer
from rosbags.typesys import Stores, get_typestore

from seeknav.errors import BadInput
from seeknav.geometry import Pose2
from seeknav.io.ros2bag import (
    BagTopic,
    Ros2BagReader,
    Ros2BagWriter,
    StampedPose,
    StampedTransform,
    read_ros2_bag,
)
from seeknav.robot import CameraFrame, Odometry
from seeknav.sensors.camera import PinholeCamera, nao_head_camera
from seeknav.sensors.laser import HOKUYO_URG04LX, LaserScan

STORAGES = ["sqlite3", "mcap"]
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def special_scan(rng: np.random.Generator, stamp: float) -> LaserScan:
    """A URG-04LX scan with every kind of reading: NaN, +inf, 0, range_max, beyond, and normal."""
    spec = HOKUYO_URG04LX
    ranges = rng.uniform(0.1, 3.9, spec.n_beams)
    ranges[[0, 10]] = np.nan
    ranges[[1, 11]] = np.inf
    ranges[[2, 12]] = 0.0
    ranges[[3, 13]] = spec.range_max
    ranges[4] = 5.5
    ranges[5] = 0.01  # below range_min
    return spec.scan(ranges, stamp=stamp, frame_id="laser")


def raw_bag(path: Path, messages: list[tuple[str, str, int, bytes]]) -> None:
    """A bag written with rosbags' own writer: (topic, msgtype, timestamp_ns, raw CDR bytes)."""
    with Writer(path, version=9) as writer:
        connections = {}
        for topic, msgtype, ns, raw in messages:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=TYPESTORE)
            writer.write(connections[topic], ns, raw)


def header(ns: int, frame_id: str):
    T = TYPESTORE.types
    return T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), frame_id=frame_id
    )


def raw_image(ns: int, pixels: np.ndarray, encoding: str, step: int) -> bytes:
    """CDR bytes of an Image whose rows are ``step`` bytes long (padded with 0)."""
    height, width = pixels.shape[:2]
    rows = pixels.reshape(height, -1)
    padded = np.zeros((height, step), np.uint8)
    padded[:, : rows.shape[1]] = rows
    msg = TYPESTORE.types["sensor_msgs/msg/Image"](
        header=header(ns, "cam"),
        height=height,
        width=width,
        encoding=encoding,
        is_bigendian=0,
        step=step,
        data=padded.reshape(-1),
    )
    return bytes(TYPESTORE.serialize_cdr(msg, "sensor_msgs/msg/Image"))


def raw_scan(ns: int, scan: LaserScan, *, range_min: float | None = None, intensities: bool = False) -> bytes:
    """CDR bytes of a LaserScan message made by hand (optionally with another range_min)."""
    msg = TYPESTORE.types["sensor_msgs/msg/LaserScan"](
        header=header(ns, scan.frame_id),
        angle_min=scan.angle_min,
        angle_max=scan.angle_max,
        angle_increment=scan.angle_increment,
        time_increment=0.0,
        scan_time=0.1,
        range_min=scan.range_min if range_min is None else range_min,
        range_max=scan.range_max,
        ranges=scan.ranges.astype(np.float32),
        intensities=np.ones(len(scan) if intensities else 0, np.float32),
    )
    return bytes(TYPESTORE.serialize_cdr(msg, msg.__msgtype__))


# --------------------------------------------------------------------------- round trips
@pytest.mark.parametrize("storage", STORAGES)
def test_scans_round_trip_with_nan_inf_zero_and_max_range(tmp_path: Path, storage: str) -> None:
    rng = np.random.default_rng(7)
    scans = [special_scan(rng, stamp=10.0 + 0.1 * i) for i in range(3)]
    path = tmp_path / "scans"
    with Ros2BagWriter(path, storage=storage) as bag:
        for scan in scans:
            bag.write_scan("/scan", scan)

    back = list(read_ros2_bag(path))
    assert len(back) == len(scans)
    for original, got in zip(scans, back):
        assert isinstance(got, LaserScan)
        assert got.ranges.dtype == np.float64
        np.testing.assert_array_equal(got.ranges, original.ranges.astype(np.float32))
        assert np.array_equal(np.isnan(got.ranges), np.isnan(original.ranges))
        assert np.array_equal(np.isposinf(got.ranges), np.isposinf(original.ranges))
        assert np.array_equal(got.valid_mask(), original.valid_mask())
        assert np.array_equal(got.no_return_mask(), original.no_return_mask())
        np.testing.assert_allclose(got.angles, original.angles, atol=1e-5)
        assert got.angle_increment == pytest.approx(original.angle_increment, rel=1e-6)
        assert got.range_min == pytest.approx(original.range_min, rel=1e-6)
        assert got.range_max == original.range_max
        assert got.stamp == pytest.approx(original.stamp, abs=1e-9)
        assert got.frame_id == "laser"


@pytest.mark.parametrize("storage", STORAGES)
def test_odometry_round_trip(tmp_path: Path, storage: str) -> None:
    odoms = [
        Odometry(stamp=1.0, odom_T_base=Pose2(0.5, -1.25, 0.3), v=0.2, w=-0.1),
        Odometry(stamp=1.5, odom_T_base=Pose2(-3.0, 2.0, math.pi - 1e-3), v=-0.05, w=0.75),
        Odometry(stamp=2.0, odom_T_base=Pose2(0.0, 0.0, -math.pi / 2)),
    ]
    path = tmp_path / "odom"
    with Ros2BagWriter(path, storage=storage) as bag:
        for odom in odoms:
            bag.write_odometry("/odom", odom)

    back = list(read_ros2_bag(path))
    assert [type(o) for o in back] == [Odometry] * 3
    for original, got in zip(odoms, back):
        assert got.stamp == pytest.approx(original.stamp, abs=1e-9)
        assert got.odom_T_base.is_close(original.odom_T_base, atol=1e-9)
        assert got.v == pytest.approx(original.v)
        assert got.w == pytest.approx(original.w)


@pytest.mark.parametrize("storage", STORAGES)
def test_images_round_trip_with_camera_info(tmp_path: Path, storage: str) -> None:
    rng = np.random.default_rng(3)
    camera = nao_head_camera()
    frames = [
        CameraFrame(stamp=0.5 + i, image=rng.integers(0, 256, (480, 640), dtype=np.uint8), camera=camera)
        for i in range(2)
    ]
    path = tmp_path / "images"
    with Ros2BagWriter(path, storage=storage) as bag:
        for frame in frames:
            bag.write_image("/camera/image_raw", frame)
            bag.write_camera_info("/camera/camera_info", frame)

    back = list(read_ros2_bag(path))
    assert len(back) == 2
    for original, got in zip(frames, back):
        assert isinstance(got, CameraFrame)
        assert got.image.dtype == np.uint8
        np.testing.assert_array_equal(got.image, original.image)
        assert got.stamp == pytest.approx(original.stamp, abs=1e-9)
        assert got.frame_id == original.frame_id
        np.testing.assert_allclose(got.camera.K, camera.K)
        assert (got.camera.width, got.camera.height) == (640, 480)


def test_image_without_camera_info_gets_a_60_degree_camera(tmp_path: Path) -> None:
    image = np.arange(12 * 20, dtype=np.uint8).reshape(12, 20)
    frame = CameraFrame(stamp=1.0, image=image, camera=PinholeCamera.from_fov(20, 12, hfov_deg=90.0))
    path = tmp_path / "bare"
    with Ros2BagWriter(path) as bag:
        bag.write_image("/cam/image", frame)

    (got,) = read_ros2_bag(path)
    np.testing.assert_array_equal(got.image, image)
    assert math.degrees(got.camera.hfov) == pytest.approx(60.0)
    assert (got.camera.width, got.camera.height) == (20, 12)


def test_camera_info_recorded_after_the_image_still_serves_it(tmp_path: Path) -> None:
    camera = PinholeCamera(width=8, height=6, fx=10.0, fy=11.0, cx=3.5, cy=2.5)
    frame = CameraFrame(stamp=2.0, image=np.zeros((6, 8), np.uint8), camera=camera)
    late = CameraFrame(stamp=3.0, image=np.zeros((6, 8), np.uint8), camera=camera)
    path = tmp_path / "late"
    with Ros2BagWriter(path) as bag:
        bag.write_image("/camera/image_raw", frame)
        bag.write_camera_info("/camera/camera_info", late)

    (got,) = read_ros2_bag(path)
    assert (got.camera.fx, got.camera.fy, got.camera.cx, got.camera.cy) == (10.0, 11.0, 3.5, 2.5)


def test_color_and_padded_images_are_read_as_gray(tmp_path: Path) -> None:
    rng = np.random.default_rng(11)
    rgb = rng.integers(0, 256, (4, 5, 3), dtype=np.uint8)
    gray = np.rint(0.299 * rgb[..., 0] + 0.587 * rgb[..., 1] + 0.114 * rgb[..., 2]).astype(np.uint8)
    mono = rng.integers(0, 256, (4, 5), dtype=np.uint8)
    path = tmp_path / "color"
    raw_bag(
        path,
        [
            ("/a/image", "sensor_msgs/msg/Image", 1, raw_image(1, rgb, "rgb8", step=16)),
            ("/b/image", "sensor_msgs/msg/Image", 2, raw_image(2, rgb[..., ::-1].copy(), "bgr8", step=15)),
            ("/c/image", "sensor_msgs/msg/Image", 3, raw_image(3, mono, "mono8", step=8)),
        ],
    )
    a, b, c = read_ros2_bag(path)
    np.testing.assert_array_equal(a.image, gray)
    np.testing.assert_array_equal(b.image, gray)
    np.testing.assert_array_equal(c.image, mono)


def test_unsupported_image_encoding_raises_bad_input(tmp_path: Path) -> None:
    path = tmp_path / "mono16"
    pixels = np.zeros((2, 3, 2), np.uint8)
    raw_bag(path, [("/img", "sensor_msgs/msg/Image", 1, raw_image(1, pixels, "mono16", step=6))])
    with pytest.raises(BadInput, match="mono16") as info:
        list(read_ros2_bag(path))
    assert info.value.field == "/img"


@pytest.mark.parametrize("storage", STORAGES)
def test_tf_and_tf_static_round_trip(tmp_path: Path, storage: str) -> None:
    path = tmp_path / "tf"
    with Ros2BagWriter(path, storage=storage) as bag:
        bag.write_tf_static(0.0, "base_link", "laser", Pose2(0.12, -0.02, math.pi), z=0.3)
        bag.write_tf(0.5, "odom", "base_link", Pose2(1.0, 2.0, 0.25))
        bag.write_tf(1.0, "map", "odom", Pose2(-0.5, 0.1, -2.0))

    back = list(read_ros2_bag(path, tf=True))
    assert all(isinstance(t, StampedTransform) for t in back)
    assert [(t.parent, t.child, t.static) for t in back] == [
        ("base_link", "laser", True),
        ("odom", "base_link", False),
        ("map", "odom", False),
    ]
    assert back[0].parent_T_child.is_close(Pose2(0.12, -0.02, math.pi), atol=1e-12)
    assert back[0].z == pytest.approx(0.3)
    assert back[1].parent_T_child.is_close(Pose2(1.0, 2.0, 0.25), atol=1e-12)
    assert back[2].parent_T_child.is_close(Pose2(-0.5, 0.1, -2.0), atol=1e-12)
    assert [t.stamp for t in back] == pytest.approx([0.0, 0.5, 1.0])
    # Without tf=True the sensor reader yields nothing from a tf-only bag.
    assert list(read_ros2_bag(path)) == []

    with AnyReader([path]) as reader:
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
    assert qos["/tf"] == []
    (static_qos,) = qos["/tf_static"]
    assert static_qos.durability == QosDurability.TRANSIENT_LOCAL
    assert static_qos.reliability == QosReliability.RELIABLE


def test_pose_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "pose"
    with Ros2BagWriter(path) as bag:
        bag.write_pose("/goal", 4.0, Pose2(3.0, -1.0, 1.0), z=0.2)
        bag.write_pose("/start", 3.0, Pose2(0.0, 0.0, 0.0), frame_id="odom")

    back = list(read_ros2_bag(path, poses=True))
    assert back == [
        StampedPose(stamp=3.0, frame_id="odom", pose=back[0].pose, z=0.0),
        StampedPose(stamp=4.0, frame_id="map", pose=back[1].pose, z=pytest.approx(0.2)),
    ]
    assert back[0].pose.is_close(Pose2(0.0, 0.0, 0.0))
    assert back[1].pose.is_close(Pose2(3.0, -1.0, 1.0), atol=1e-12)


# --------------------------------------------------------------------------- bag contents
def test_bag_opens_with_rosbags_anyreader_with_types_counts_and_stamps(tmp_path: Path) -> None:
    rng = np.random.default_rng(5)
    camera = nao_head_camera()
    path = tmp_path / "mixed"
    with Ros2BagWriter(path) as bag:
        for i in range(4):
            t = 1_700_000_000.0 + 0.25 * i
            bag.write_scan("/scan", special_scan(rng, stamp=t))
            bag.write_odometry("/odom", Odometry(stamp=t, odom_T_base=Pose2(0.1 * i, 0.0, 0.0)))
            bag.write_tf(t, "odom", "base_link", Pose2(0.1 * i, 0.0, 0.0))
        frame = CameraFrame(stamp=1_700_000_000.5, image=np.zeros((480, 640), np.uint8), camera=camera)
        bag.write_image("/camera/image_raw", frame)
        bag.write_camera_info("/camera/camera_info", frame)
        bag.write_tf_static(1_700_000_000.0, "base_link", "laser", Pose2(0.1, 0.0, 0.0))
        bag.write_pose("/goal", 1_700_000_001.0, Pose2(1.0, 1.0, 0.0))

    expected = {
        "/scan": ("sensor_msgs/msg/LaserScan", 4),
        "/odom": ("nav_msgs/msg/Odometry", 4),
        "/tf": ("tf2_msgs/msg/TFMessage", 4),
        "/tf_static": ("tf2_msgs/msg/TFMessage", 1),
        "/camera/image_raw": ("sensor_msgs/msg/Image", 1),
        "/camera/camera_info": ("sensor_msgs/msg/CameraInfo", 1),
        "/goal": ("geometry_msgs/msg/PoseStamped", 1),
    }
    with AnyReader([path]) as reader:
        assert {name: (info.msgtype, info.msgcount) for name, info in reader.topics.items()} == expected
        assert reader.message_count == 16
        for conn, ns, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            stamp = msg.transforms[0].header.stamp if conn.msgtype.startswith("tf2") else msg.header.stamp
            assert stamp.sec * 10**9 + stamp.nanosec == ns
    assert Ros2BagReader(path).topics() == {name: BagTopic(name, t, n) for name, (t, n) in expected.items()}


def test_stamps_keep_nanoseconds_at_epoch_scale(tmp_path: Path) -> None:
    stamp = 1_700_000_000.123456789
    path = tmp_path / "epoch"
    with Ros2BagWriter(path) as bag:
        bag.write_pose("/p", stamp, Pose2())
    with AnyReader([path]) as reader:
        ((conn, ns, raw),) = list(reader.messages())
        msg = reader.deserialize(raw, conn.msgtype)
    assert msg.header.stamp.sec == 1_700_000_000
    assert abs(msg.header.stamp.nanosec - 123_456_789) < 1_000  # float64 holds ~0.24 us here
    assert ns == msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
    (back,) = read_ros2_bag(path, poses=True)
    assert back.stamp == stamp


def test_messages_come_back_in_time_order_across_topics(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    path = tmp_path / "order"
    with Ros2BagWriter(path) as bag:
        bag.write_scan("/scan", special_scan(rng, stamp=3.0))
        bag.write_odometry("/odom", Odometry(stamp=2.0, odom_T_base=Pose2()))
        bag.write_scan("/scan", special_scan(rng, stamp=1.0))
    records = list(Ros2BagReader(path).messages())
    assert [r.timestamp_ns for r in records] == [1 * 10**9, 2 * 10**9, 3 * 10**9]
    assert [r.topic for r in records] == ["/scan", "/odom", "/scan"]
    assert [type(r.value) for r in records] == [LaserScan, Odometry, LaserScan]


def test_unknown_topics_are_skipped(tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    scan = special_scan(rng, stamp=1.0)
    string = TYPESTORE.types["std_msgs/msg/String"](data="hello")
    path = tmp_path / "unknown"
    raw_bag(
        path,
        [
            ("/chatter", string.__msgtype__, 500, bytes(TYPESTORE.serialize_cdr(string, string.__msgtype__))),
            ("/scan", "sensor_msgs/msg/LaserScan", 10**9, raw_scan(10**9, scan, intensities=True)),
        ],
    )
    assert Ros2BagReader(path).topics()["/chatter"].msgtype == "std_msgs/msg/String"
    records = list(Ros2BagReader(path).messages(tf=True, poses=True))
    assert [(r.topic, type(r.value)) for r in records] == [("/scan", LaserScan)]
    np.testing.assert_array_equal(records[0].value.ranges, scan.ranges.astype(np.float32))


def test_topic_selection(tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    path = tmp_path / "select"
    with Ros2BagWriter(path) as bag:
        bag.write_scan("/front", special_scan(rng, stamp=1.0))
        bag.write_scan("/rear", special_scan(rng, stamp=2.0))
        bag.write_odometry("/odom", Odometry(stamp=1.5, odom_T_base=Pose2()))
    assert [type(x) for x in read_ros2_bag(path)] == [LaserScan, Odometry, LaserScan]
    only_rear = list(read_ros2_bag(path, scan_topic="/rear"))
    assert [type(x) for x in only_rear] == [Odometry, LaserScan]
    assert only_rear[1].stamp == pytest.approx(2.0)
    with pytest.raises(BadInput, match="/side") as info:
        read_ros2_bag(path, scan_topic="/side")
    assert str(path) in str(info.value)
    assert info.value.field == "/side"
    with pytest.raises(BadInput, match="carries nav_msgs/msg/Odometry"):
        read_ros2_bag(path, scan_topic="/odom")


# --------------------------------------------------------------------------- atomic writing
def test_existing_path_is_refused_without_overwrite(tmp_path: Path) -> None:
    path = tmp_path / "bag"
    with Ros2BagWriter(path) as bag:
        bag.write_pose("/p", 1.0, Pose2(1.0, 0.0, 0.0))
    with pytest.raises(BadInput, match="exists already") as info:
        with Ros2BagWriter(path) as bag:
            bag.write_pose("/p", 2.0, Pose2(2.0, 0.0, 0.0))
    assert str(path) in str(info.value)
    (kept,) = read_ros2_bag(path, poses=True)
    assert kept.pose.x == 1.0
    plain_file = tmp_path / "file.db3"
    plain_file.write_text("x")
    with pytest.raises(BadInput):
        Ros2BagWriter(plain_file).open()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag", "file.db3"]


def test_overwrite_replaces_the_bag_only_at_the_end(tmp_path: Path) -> None:
    path = tmp_path / "bag"
    with Ros2BagWriter(path) as bag:
        bag.write_pose("/p", 1.0, Pose2(1.0, 0.0, 0.0))
    with Ros2BagWriter(path, overwrite=True, storage="mcap") as bag:
        bag.write_pose("/q", 2.0, Pose2(2.0, 0.0, 0.0))
        # Still the old bag while the new one is being written.
        assert list(Ros2BagReader(path).topics()) == ["/p"]
    assert list(Ros2BagReader(path).topics()) == ["/q"]
    assert any(p.suffix == ".mcap" for p in path.iterdir())
    assert [p.name for p in tmp_path.iterdir()] == ["bag"]


def test_exception_inside_with_leaves_no_bag_behind(tmp_path: Path) -> None:
    rng = np.random.default_rng(4)
    path = tmp_path / "out" / "bag"
    with pytest.raises(RuntimeError, match="boom"):
        with Ros2BagWriter(path) as bag:
            bag.write_scan("/scan", special_scan(rng, stamp=1.0))
            raise RuntimeError("boom")
    assert not path.exists()
    assert list((tmp_path / "out").iterdir()) == []


def test_exception_with_overwrite_keeps_the_old_bag(tmp_path: Path) -> None:
    path = tmp_path / "bag"
    with Ros2BagWriter(path) as bag:
        bag.write_pose("/p", 1.0, Pose2(1.0, 0.0, 0.0))
    with pytest.raises(BadInput, match="stamp"):
        with Ros2BagWriter(path, overwrite=True) as bag:
            bag.write_pose("/q", 1.0, Pose2())
            bag.write_pose("/q", -1.0, Pose2())  # negative stamps cannot be ROS 2 time
    assert list(Ros2BagReader(path).topics()) == ["/p"]
    assert [p.name for p in tmp_path.iterdir()] == ["bag"]


def test_writer_rejects_bad_fields(tmp_path: Path) -> None:
    with Ros2BagWriter(tmp_path / "a") as bag:
        with pytest.raises(BadInput, match="absolute"):
            bag.write_pose("goal", 1.0, Pose2())
        with pytest.raises(BadInput, match="stamp"):
            bag.write_pose("/goal", float("nan"), Pose2())
        bag.write_pose("/goal", 1.0, Pose2())
        with pytest.raises(BadInput, match="already carries"):
            bag.write_odometry("/goal", Odometry(stamp=1.0, odom_T_base=Pose2()))
        with pytest.raises(TypeError):
            bag.write_scan("/scan", np.zeros(3))  # type: ignore[arg-type]
    assert Ros2BagReader(tmp_path / "a").topics()["/goal"].count == 1
    with pytest.raises(RuntimeError, match="not open"):
        bag.write_pose("/goal", 2.0, Pose2())
    with pytest.raises(BadInput, match="storage"):
        Ros2BagWriter(tmp_path / "b", storage="rosbag1")  # type: ignore[arg-type]


# --------------------------------------------------------------------------- bad input
def test_non_bag_folder_and_file_raise_bad_input_naming_the_path(tmp_path: Path) -> None:
    folder = tmp_path / "not_a_bag"
    folder.mkdir()
    (folder / "notes.txt").write_text("hello")
    for path in (folder, folder / "notes.txt", tmp_path / "missing"):
        with pytest.raises(BadInput) as info:
            read_ros2_bag(path)
        assert str(path) in str(info.value)
        assert "\n" not in str(info.value)


def test_broken_metadata_raises_bad_input(tmp_path: Path) -> None:
    folder = tmp_path / "broken"
    folder.mkdir()
    (folder / "metadata.yaml").write_text("rosbag2_bagfile_information: {version: 9, storage_id")
    with pytest.raises(BadInput, match="not a readable ROS 2 bag") as info:
        Ros2BagReader(folder)
    assert str(folder) in str(info.value)
    assert "\n" not in str(info.value)


def test_storage_file_path_opens_its_bag(tmp_path: Path) -> None:
    path = tmp_path / "bag"
    with Ros2BagWriter(path) as bag:
        bag.write_pose("/p", 1.0, Pose2())
    db3 = next(path.glob("*.db3"))
    assert Ros2BagReader(db3).path == path


def test_malformed_message_raises_bad_input_naming_file_and_topic(tmp_path: Path) -> None:
    rng = np.random.default_rng(6)
    good = special_scan(rng, stamp=1.0)
    path = tmp_path / "malformed"
    with Ros2BagWriter(path) as bag:
        bag.write_scan("/scan", good)
    # The same message in a bag written by rosbags itself, with its bytes cut short.
    with AnyReader([path]) as reader:
        ((conn, ns, raw),) = list(reader.messages())
    broken = tmp_path / "truncated"
    raw_bag(broken, [("/scan", "sensor_msgs/msg/LaserScan", ns, bytes(raw)[:40])])

    messages = read_ros2_bag(broken)
    with pytest.raises(BadInput) as info:
        list(messages)
    err = info.value
    assert err.field == "/scan"
    assert err.source == str(broken)
    assert str(broken) in str(err) and "/scan" in str(err)
    assert "\n" not in str(err)


def test_message_that_makes_no_valid_scan_raises_bad_input(tmp_path: Path) -> None:
    scan = HOKUYO_URG04LX.scan(np.ones(HOKUYO_URG04LX.n_beams))
    path = tmp_path / "invalid"
    # range_min above range_max: it deserializes, but it is no valid LaserScan.
    raw_bag(path, [("/scan", "sensor_msgs/msg/LaserScan", 5, raw_scan(5, scan, range_min=9.0))])
    with pytest.raises(BadInput, match="range_min") as info:
        list(read_ros2_bag(path))
    assert info.value.field == "/scan"
    assert str(path) in str(info.value)


def test_static_frames_put_the_optical_frame_as_rep_103_says(tmp_path: Path) -> None:
    from scipy.spatial.transform import Rotation

    from seeknav.io.ros_msgs import static_frames
    from seeknav.sensors.camera import CameraMount

    mount = CameraMount(x=0.05, y=0.02, z=0.5, yaw=0.3, pitch=0.4)
    frames = static_frames(Pose2(0.1, 0.0, 0.0), laser_z=0.3, camera_mount=mount)
    with Ros2BagWriter(tmp_path / "bag") as bag:
        for parent, child, pose, z, rotation in frames:
            bag.write_tf_static(0.0, parent, child, pose, z=z, rotation=rotation)
    with AnyReader([tmp_path / "bag"], default_typestore=TYPESTORE) as reader:
        got = {}
        for conn, _, raw in reader.messages():
            for ts in reader.deserialize(raw, conn.msgtype).transforms:
                got[(ts.header.frame_id, ts.child_frame_id)] = ts.transform
    assert set(got) == {("base_link", "laser"), ("base_link", "camera"), ("camera", "camera_optical")}
    q = got[("camera", "camera_optical")].rotation
    r = Rotation.from_quat([q.x, q.y, q.z, q.w])
    # the optical frame's z looks forward (camera x), its x to the right (-y), its y down (-z)
    np.testing.assert_allclose(r.apply(np.eye(3)), [[0, -1, 0], [0, 0, -1], [1, 0, 0]], atol=1e-12)
    # base_link -> camera -> camera_optical is the camera model's own base_R_optical
    c = got[("base_link", "camera")]
    base_r_camera = Rotation.from_quat([c.rotation.x, c.rotation.y, c.rotation.z, c.rotation.w])
    np.testing.assert_allclose((base_r_camera * r).as_matrix(), mount.base_R_optical, atol=1e-12)
    assert (c.translation.x, c.translation.y, c.translation.z) == pytest.approx((0.05, 0.02, 0.5))
