"""seeknav.io.ros2bag: occupancy grids, paths and detections written and read back, and checked
with rosbags' own AnyReader (no seeknav typestore) as a ROS 2 user would read them."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from seeknav.errors import BadInput
from seeknav.geometry import Pose2
from seeknav.io.ros2bag import (
    DETECTION_2D_ARRAY,
    OCCUPANCY_GRID,
    PATH,
    BoxDetection,
    Ros2BagReader,
    Ros2BagWriter,
    StampedDetections,
    StampedGrid,
    StampedPath,
    read_ros2_bag,
)
from seeknav.slam.grid import OccupancyGrid

STORAGES = ["sqlite3", "mcap"]
# The RIHS01 type hash that rosidl generates for vision_msgs 4.x Detection2DArray (its
# detection2_d_array__functions.c): equal only if every nested field matches the real package.
VISION_MSGS_DETECTION2DARRAY_HASH = "RIHS01_214274120007f4a683866481336b70310268cfa107aebe9d594a6acf75bda968"


def sample_grid(rng: np.random.Generator) -> OccupancyGrid:
    """A non-square grid with unknown, free and occupied cells and an off-zero origin."""
    grid = OccupancyGrid(resolution=0.05, origin=(-1.25, 2.5), shape=(7, 11))
    grid.logodds[:] = rng.uniform(-4.0, 4.0, grid.shape).astype(np.float32)
    grid.logodds[rng.random(grid.shape) < 0.3] = 0.0  # unknown
    grid.logodds[0, 0] = 4.0  # row 0 (bottom, at the origin), column 0: occupied
    grid.logodds[6, 0] = -4.0  # top-left when drawn: free
    return grid


def raw_messages(path):
    """[(topic, msgtype, digest, message)] decoded by rosbags alone, from the bag's own definitions."""
    out = []
    with AnyReader([path]) as reader:
        for conn, _ts, raw in reader.messages():
            out.append((conn.topic, conn.msgtype, conn.digest, reader.deserialize(raw, conn.msgtype)))
    return out


@pytest.mark.parametrize("storage", STORAGES)
def test_occupancy_grid_round_trip(tmp_path, storage):
    grid = sample_grid(np.random.default_rng(1))
    written = grid.to_occupancy()
    path = tmp_path / "map_bag"
    with Ros2BagWriter(path, storage=storage) as bag:
        bag.write_occupancy_grid("/map", 12.5, grid)
    (record,) = Ros2BagReader(path).messages(maps=True)
    assert record.topic == "/map" and record.timestamp_ns == 12_500_000_000
    got = record.value
    assert isinstance(got, StampedGrid) and got.stamp == 12.5 and got.frame_id == "map"
    assert got.values.dtype == np.int8 and np.array_equal(got.values, written)
    assert np.array_equal(got.grid.to_occupancy(), written)
    assert got.grid.resolution == 0.05  # stored as float32, read as the decimal it was
    assert got.grid.origin == (-1.25, 2.5) and got.grid.shape == (7, 11)
    # the map is not read unless asked for
    assert list(read_ros2_bag(path)) == []


def test_occupancy_grid_is_stored_in_ros_order(tmp_path):
    """What a ROS 2 node sees: width = columns, data row by row from the origin (row 0 = lowest y)."""
    grid = sample_grid(np.random.default_rng(2))
    path = tmp_path / "map_bag"
    with Ros2BagWriter(path) as bag:
        bag.write_occupancy_grid("/map", 1.0, grid, frame_id="world")
    ((topic, msgtype, _digest, msg),) = raw_messages(path)
    assert (topic, msgtype) == ("/map", OCCUPANCY_GRID)
    info = msg.info
    assert (info.width, info.height) == (11, 7)
    assert info.resolution == pytest.approx(0.05, rel=1e-7)
    assert (info.origin.position.x, info.origin.position.y, info.origin.orientation.w) == (-1.25, 2.5, 1.0)
    assert msg.header.frame_id == "world" and msg.info.map_load_time.sec == 1
    data = np.asarray(msg.data)
    assert data.dtype == np.int8 and data.size == 77
    # cell (0, 0) first (log-odds +4: 98 %), the row at the top (y highest) last (log-odds -4: 2 %)
    assert data[0] == 98 and data[6 * 11] == 2
    assert np.array_equal(data.reshape(7, 11), grid.to_occupancy())
    # the cell holding a map point is data[row * width + col] with row from y, col from x
    x, y = -1.25 + 0.05 * 3.5, 2.5 + 0.05 * 5.5
    col = math.floor((x - info.origin.position.x) / info.resolution)
    row = math.floor((y - info.origin.position.y) / info.resolution)
    assert (row, col) == (5, 3) and data[row * info.width + col] == grid.to_occupancy()[5, 3]


def test_a_ros_map_with_extreme_values_keeps_them_exactly(tmp_path):
    """A map_server-style map (0 / 100 / -1): the values exact; the log-odds grid agrees on free,
    occupied and unknown (50, log-odds 0, is unknown to it)."""
    values = np.array([[0, 100, -1], [100, 0, 50]], dtype=np.int8)

    class RosMap:  # any object with to_occupancy(), resolution, origin
        resolution = 0.1
        origin = (0.0, 0.0)

        def to_occupancy(self):
            return values

    path = tmp_path / "map_bag"
    with Ros2BagWriter(path) as bag:
        bag.write_occupancy_grid("/map", 0.0, RosMap())
    (got,) = read_ros2_bag(path, maps=True)
    assert np.array_equal(got.values, values)
    assert np.array_equal(got.grid.occupied_mask(), values == 100)
    assert np.array_equal(got.grid.free_mask(), values == 0)
    assert np.array_equal(got.grid.known_mask(), (values >= 0) & (values != 50))


def test_a_bad_grid_is_refused(tmp_path):
    class Bad:
        resolution = 0.1
        origin = (0.0, 0.0)

        def __init__(self, values):
            self.values = values

        def to_occupancy(self):
            return self.values

    with Ros2BagWriter(tmp_path / "bag") as bag:
        with pytest.raises(BadInput, match="-1 .* or 0..100"):
            bag.write_occupancy_grid("/map", 0.0, Bad(np.array([[0, 101]])))
        with pytest.raises(BadInput, match="non-empty"):
            bag.write_occupancy_grid("/map", 0.0, Bad(np.zeros(3)))
        with pytest.raises(TypeError):
            bag.write_occupancy_grid("/map", 0.0, np.zeros((2, 2)))


@pytest.mark.parametrize("storage", STORAGES)
def test_path_round_trip(tmp_path, storage):
    rng = np.random.default_rng(3)
    poses = [Pose2(*rng.uniform(-5, 5, 2), rng.uniform(-3.1, 3.1)) for _ in range(25)]
    stamps = [0.1 * k for k in range(25)]
    path = tmp_path / "bag"
    with Ros2BagWriter(path, storage=storage) as bag:
        bag.write_path("/trajectory", 2.4, poses, stamps=stamps)
        bag.write_path("/plan", 3.0, poses[:3], frame_id="odom")
    records = list(Ros2BagReader(path).messages(paths=True))
    assert [r.topic for r in records] == ["/trajectory", "/plan"]
    traj, plan = (r.value for r in records)
    assert isinstance(traj, StampedPath) and traj.stamp == pytest.approx(2.4) and traj.frame_id == "map"
    assert len(traj.poses) == 25
    for got, want in zip(traj.poses, poses):
        assert got.is_close(want, atol=1e-12)
    assert traj.stamps == pytest.approx(stamps, abs=1e-9)
    assert plan.frame_id == "odom" and plan.stamps == [3.0] * 3
    assert all(a.is_close(b, atol=1e-12) for a, b in zip(plan.poses, poses[:3]))
    # as ROS sees it
    msgs = {t: (mt, m) for t, mt, _d, m in raw_messages(path)}
    msgtype, msg = msgs["/trajectory"]
    assert msgtype == PATH and len(msg.poses) == 25
    assert msg.poses[7].header.frame_id == "map" and msg.poses[7].pose.position.x == poses[7].x


def test_path_stamps_must_match_the_poses(tmp_path):
    with Ros2BagWriter(tmp_path / "bag") as bag:
        with pytest.raises(BadInput, match="2 stamps for 3 poses"):
            bag.write_path("/trajectory", 1.0, [Pose2()] * 3, stamps=[0.0, 1.0])


def test_an_empty_path_round_trips(tmp_path):
    with Ros2BagWriter(tmp_path / "bag") as bag:
        bag.write_path("/plan", 1.0, [])
    (got,) = read_ros2_bag(tmp_path / "bag", paths=True)
    assert got.poses == [] and got.stamps == []


class Outlined:
    """Like seeknav.vision.recognition.Detection: an outline and an integer score."""

    def __init__(self, outline, score):
        self.outline = outline
        self.score = score


@pytest.mark.parametrize("storage", STORAGES)
def test_detections_round_trip(tmp_path, storage):
    boxes = [
        BoxDetection((320.5, 240.25), (64.0, 48.5), theta=0.2, class_id="box", score=17.0, id="d1"),
        BoxDetection((10.0, 20.0), (4.0, 2.0)),
    ]
    outline = np.array([[100.0, 50.0], [180.0, 55.0], [175.0, 120.0], [98.0, 110.0]])
    path = tmp_path / "bag"
    with Ros2BagWriter(path, storage=storage) as bag:
        bag.write_detections("/camera/detections", 4.2, boxes)
        bag.write_detections("/camera/detections", 4.3, [Outlined(outline, 9), Outlined(None, 0)])
        bag.write_detections("/camera/detections", 4.4, [])
    records = list(Ros2BagReader(path).messages(detections=True))
    assert [r.timestamp_ns for r in records] == [4_200_000_000, 4_300_000_000, 4_400_000_000]
    first, second, third = (r.value for r in records)
    assert isinstance(first, StampedDetections) and first.frame_id == "camera"
    assert first.detections == boxes
    # an outline becomes the axis-aligned box around it; one without an outline is skipped
    (made,) = second.detections
    assert made.center == (139.0, 85.0) and made.size == (82.0, 70.0) and made.score == 9.0
    assert third.detections == []


def test_detections_are_vision_msgs_for_ros_users(tmp_path):
    path = tmp_path / "bag"
    box = BoxDetection((320.5, 240.25), (64.0, 48.5), class_id="box", score=17.0, id="d1")
    with Ros2BagWriter(path) as bag:
        bag.write_detections("/camera/detections", 4.2, [box], frame_id="camera_optical")
    ((topic, msgtype, digest, msg),) = raw_messages(path)
    assert (topic, msgtype) == ("/camera/detections", DETECTION_2D_ARRAY)
    assert digest == VISION_MSGS_DETECTION2DARRAY_HASH
    (det,) = msg.detections
    assert msg.header.frame_id == det.header.frame_id == "camera_optical"
    assert (det.bbox.center.position.x, det.bbox.center.position.y, det.bbox.size_x, det.bbox.size_y) == (
        320.5, 240.25, 64.0, 48.5)
    assert det.results[0].hypothesis.class_id == "box" and det.results[0].hypothesis.score == 17.0
    assert det.id == "d1"


def test_a_bag_of_every_output_lists_the_right_types(tmp_path):
    path = tmp_path / "bag"
    with Ros2BagWriter(path) as bag:
        bag.write_occupancy_grid("/map", 1.0, sample_grid(np.random.default_rng(4)))
        bag.write_path("/trajectory", 1.0, [Pose2(), Pose2(1.0, 0.0, 0.0)])
        bag.write_detections("/camera/detections", 1.0, [BoxDetection((1.0, 2.0), (3.0, 4.0))])
    with AnyReader([path]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
    assert types == {"/map": OCCUPANCY_GRID, "/trajectory": PATH, "/camera/detections": DETECTION_2D_ARRAY}
    assert {t.name: t.count for t in Ros2BagReader(path).topics().values()} == {
        "/map": 1, "/trajectory": 1, "/camera/detections": 1}
    values = list(read_ros2_bag(path, maps=True, paths=True, detections=True))
    assert [type(v).__name__ for v in values] == ["StampedGrid", "StampedPath", "StampedDetections"]


def test_a_rotated_map_origin_is_bad_input(tmp_path):
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    T = store.types
    stamp = T["builtin_interfaces/msg/Time"](sec=1, nanosec=0)
    q = Pose2(0.0, 0.0, 0.5).as_quaternion()
    origin = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
                                        orientation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]))
    msg = T[OCCUPANCY_GRID](header=T["std_msgs/msg/Header"](stamp=stamp, frame_id="map"),
                            info=T["nav_msgs/msg/MapMetaData"](map_load_time=stamp, resolution=0.1, width=2, height=1,
                                                               origin=origin),
                            data=np.zeros(2, dtype=np.int8))
    path = tmp_path / "bag"
    with Writer(path, version=9) as writer:
        conn = writer.add_connection("/map", OCCUPANCY_GRID, typestore=store)
        writer.write(conn, 1_000_000_000, store.serialize_cdr(msg, OCCUPANCY_GRID))
    with pytest.raises(BadInput, match="rotated map origin") as info:
        list(read_ros2_bag(path, maps=True))
    assert info.value.field == "/map"


def test_a_map_is_offered_transient_local_so_rosbag2_replays_it_latched(tmp_path):
    import yaml

    grid = OccupancyGrid(resolution=0.05, origin=(0.0, 0.0), shape=(4, 5))
    with Ros2BagWriter(tmp_path / "bag") as bag:
        bag.write_occupancy_grid("/map", 1.0, grid)
        bag.write_path("/plan", 1.0, [Pose2(0.0, 0.0, 0.0)])
    # rosbag2's metadata.yaml: each topic's offered_qos_profiles, which `ros2 bag play` offers
    meta = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    qos = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
           for t in meta["topics_with_message_count"]}
    (map_qos,) = qos["/map"]
    assert (map_qos["durability"], map_qos["reliability"]) == ("transient_local", "reliable")
    assert qos["/plan"] == []  # other topics keep the player's default (volatile)
