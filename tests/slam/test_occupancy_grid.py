import math

import numpy as np
import pytest

from seeknav.geometry import Pose2
from seeknav.io.map_server import read_map, write_map
from seeknav.sensors import HOKUYO_URG04LX, LaserScan
from seeknav.slam.grid import UNKNOWN, OccupancyGrid


def wall_scan(distance: float, n: int = 181) -> LaserScan:
    """A scan facing a wall x = distance (laser frame), 90 degrees wide."""
    a = np.linspace(-math.pi / 4, math.pi / 4, n)
    return LaserScan(distance / np.cos(a), angle_min=a[0], angle_increment=a[1] - a[0], range_min=0.02, range_max=4.0)


def test_cells_and_points_round_trip():
    g = OccupancyGrid(resolution=0.1, origin=(-2.0, 1.0), shape=(30, 40))
    pts = np.array([[-2.0, 1.0], [-1.95, 1.05], [1.99, 3.99]])
    cells = g.world_to_cell(pts)
    assert cells.tolist() == [[0, 0], [0, 0], [29, 39]]
    np.testing.assert_allclose(g.cell_to_world([[0, 0]]), [[-1.95, 1.05]])
    assert g.contains(cells).all() and not g.contains([[30, 0]]).any()


def test_a_wall_scan_marks_the_wall_occupied_and_the_way_free():
    g = OccupancyGrid(resolution=0.05, origin=(-1.0, -2.0), shape=(80, 80))
    pose = Pose2(0.0, 0.0, 0.0)
    for _ in range(3):
        g.integrate_scan(wall_scan(1.5), pose)
    occ = g.to_occupancy()
    wall = g.world_to_cell([[1.5 + 0.01, 0.0], [1.5 + 0.01, 0.5]])
    way = g.world_to_cell([[0.5, 0.0], [1.0, 0.3]])
    behind = g.world_to_cell([[2.0, 0.0]])
    # the wall x = 1.5 lies on a cell border: its end points fall on one side or the other
    assert all(occ[r, c - 1 : c + 1].max() > 65 for r, c in wall)
    assert (occ[way[:, 0], way[:, 1]] < 30).all()
    assert occ[behind[0, 0], behind[0, 1]] == UNKNOWN


def test_pose_moves_the_wall():
    g = OccupancyGrid(resolution=0.05, origin=(-3.0, -3.0), shape=(120, 120))
    g.integrate_scan(wall_scan(1.0), Pose2(0.0, 0.0, math.pi / 2))  # facing +y: the wall is y = 1
    cell = g.world_to_cell([[0.0, 1.01]])[0]
    assert g.occupied_mask()[cell[0], cell[1]]
    assert not g.occupied_mask()[tuple(g.world_to_cell([[1.01, 0.0]])[0])]


def test_invalid_readings_change_nothing_and_no_returns_only_clear():
    g = OccupancyGrid(resolution=0.05, origin=(-1.0, -1.0), shape=(40, 40))
    bad = HOKUYO_URG04LX.scan(np.array([np.nan, 0.0, 0.01, -1.0] * 170 + [np.nan, np.nan]))
    g.integrate_scan(bad, Pose2())
    assert not g.known_mask().any()
    g.integrate_scan(HOKUYO_URG04LX.scan(np.full(682, np.inf)), Pose2(), max_clear_range=0.8)
    assert g.known_mask().any() and not g.occupied_mask().any()
    assert g.free_mask()[tuple(g.world_to_cell([[0.5, 0.0]])[0])]


def test_grid_grows_and_keeps_its_content():
    g = OccupancyGrid(resolution=0.1, origin=(0.0, 0.0), shape=(10, 10))
    g.integrate_scan(wall_scan(0.5), Pose2(0.3, 0.5, 0.0))
    before = g.occupied_mask().sum()
    g.integrate_scan(wall_scan(2.0), Pose2(0.3, 0.5, math.pi))  # reaches x = -1.7, outside
    assert g.origin[0] < -1.7 and g.occupied_mask().sum() > before
    assert g.occupied_mask()[tuple(g.world_to_cell([[0.81, 0.5]])[0])]


def test_likelihood_field_peaks_on_obstacles():
    g = OccupancyGrid(resolution=0.05, origin=(-1.0, -2.0), shape=(80, 80))
    for _ in range(3):
        g.integrate_scan(wall_scan(1.5), Pose2())
    field = g.likelihood_field(sigma=0.1)
    on = tuple(g.world_to_cell([[1.51, 0.0]])[0])
    near = tuple(g.world_to_cell([[1.36, 0.0]])[0])
    far = tuple(g.world_to_cell([[0.5, 0.0]])[0])
    assert field[on] == pytest.approx(1.0) and field[on] > field[near] > field[far]
    assert g.distance_field()[far] == pytest.approx(1.0, abs=0.06)


def test_map_server_round_trip(tmp_path):
    g = OccupancyGrid(resolution=0.05, origin=(-1.0, -2.0), shape=(80, 80))
    for _ in range(3):
        g.integrate_scan(wall_scan(1.5), Pose2())
    path = write_map(g, tmp_path / "map.yaml", png=True)
    assert (tmp_path / "map.pgm").exists() and (tmp_path / "map.png").exists()
    back = read_map(path)
    assert back.shape == g.shape and back.origin == pytest.approx(g.origin) and back.resolution == 0.05
    np.testing.assert_array_equal(back.occupied_mask(), g.occupied_mask())
    np.testing.assert_array_equal(back.free_mask(), g.free_mask())
    np.testing.assert_array_equal(back.known_mask(), g.occupied_mask() | g.free_mask())


def test_map_server_bad_files(tmp_path):
    from seeknav.errors import BadInput

    y = tmp_path / "m.yaml"
    y.write_text("image: nothing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(BadInput, match="image"):
        read_map(y)
    y.write_text("image: m.pgm\nresolution: -1\norigin: [0, 0, 0]\n")
    with pytest.raises(BadInput, match="resolution"):
        read_map(y)
    y.write_text("resolution: 0.05\n")
    with pytest.raises(BadInput, match="image: missing"):
        read_map(y)
