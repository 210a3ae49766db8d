import math

import numpy as np
import pytest

from seeknav.sensors import HOKUYO_URG04LX, LaserScan, sick_lms_for_beams


def test_urg04lx_spec_matches_the_datasheet():
    s = HOKUYO_URG04LX
    assert s.n_beams == 682
    assert math.isclose(math.degrees(s.angle_increment), 360 / 1024)
    assert 239 < math.degrees(s.field_of_view) < 240.5
    assert (s.range_min, s.range_max, s.rate_hz) == (0.02, 4.0, 10.0)
    # the front beam (SCIP step 384) looks straight ahead
    assert math.isclose(s.angles()[384 - 44], 0.0, abs_tol=1e-12)


@pytest.mark.parametrize("n, step", [(180, 1.0), (181, 1.0), (360, 0.5), (361, 0.5)])
def test_sick_specs_cover_180_degrees_from_minus_90(n, step):
    s = sick_lms_for_beams(n)
    assert s.n_beams == n and math.isclose(math.degrees(s.angle_increment), step)
    assert math.isclose(s.angle_min, -math.pi / 2)
    with pytest.raises(ValueError, match="beams"):
        sick_lms_for_beams(100)


def test_invalid_readings_are_masked_not_turned_into_obstacles():
    ranges = [1.0, np.nan, np.inf, 0.0, 0.01, 4.0, 5.0, -1.0, 2.0, -np.inf]
    scan = LaserScan(ranges, angle_min=0.0, angle_increment=math.radians(10), range_min=0.02, range_max=4.0)
    np.testing.assert_array_equal(
        scan.valid_mask(), [True, False, False, False, False, False, False, False, True, False]
    )
    pts = scan.points()
    assert pts.shape == (2, 2)
    np.testing.assert_allclose(pts[0], [1.0, 0.0])
    np.testing.assert_allclose(pts[1], [2 * math.cos(math.radians(80)), 2 * math.sin(math.radians(80))])
    np.testing.assert_array_equal(
        scan.no_return_mask(), [False, False, True, False, False, True, True, False, False, False]
    )
    full, mask = scan.points_with_mask()
    assert full.shape == (10, 2) and np.isnan(full[~mask]).all()


def test_scan_is_immutable_and_copies_its_input():
    src = np.array([1.0, 2.0])
    scan = HOKUYO_URG04LX.scan(np.ones(682), stamp=3.0)
    assert scan.stamp == 3.0 and len(scan) == 682 and scan.frame_id == "laser"
    with pytest.raises(ValueError):
        scan.ranges[0] = 5.0
    s2 = LaserScan(src, angle_min=0, angle_increment=0.1, range_min=0, range_max=10)
    src[0] = 9.0
    assert s2.ranges[0] == 1.0
    assert s2.with_ranges([3.0, 4.0], stamp=1.0).ranges.tolist() == [3.0, 4.0]


def test_bad_scan_geometry_is_rejected():
    with pytest.raises(ValueError):
        LaserScan([1.0], angle_min=0, angle_increment=0.0, range_min=0, range_max=1)
    with pytest.raises(ValueError):
        LaserScan([1.0], angle_min=0, angle_increment=0.1, range_min=2, range_max=1)
