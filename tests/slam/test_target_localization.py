"""Target localization: outline centre + camera bearing + laser range -> range-bearing in base_link."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seeknav.errors import BadInput
from seeknav.geometry import Pose2
from seeknav.sensors import HOKUYO_URG04LX, CameraMount, LaserSpec, nao_head_camera
from seeknav.sim.raycast import cast_rays
from seeknav.sim.world import Poster, Wall, World
from seeknav.slam.errors import TargetNotLocalized
from seeknav.slam.target import locate_target, outline_centre

TEXTURE = np.full((40, 60), 128, dtype=np.uint8)


def scene(*, center=(2.5, 0.4), facing=math.pi + 0.5, base_T_laser=Pose2(), camera_mount=None):
    """A robot at the origin, a 0.6 m poster on a board, and a wall 1.5 m behind it."""
    poster = Poster.facing("P", TEXTURE, center=center, facing=facing, width=0.6, bottom=0.3)
    world = World(walls=(Wall((6.0, -5.0), (6.0, 5.0)),), posters=(poster,))
    cam = nao_head_camera(mount=camera_mount)
    uv, front = cam.project_world(poster.corners(), Pose2())
    assert front.all() and cam.in_image(uv).all()
    spec = HOKUYO_URG04LX
    ranges, _ = cast_rays((base_T_laser.x, base_T_laser.y), base_T_laser.theta, angle_min=spec.angle_min,
                          angle_increment=spec.angle_increment, n_rays=spec.n_beams,
                          segments=world.laser_segments(0.4))
    ranges[ranges >= spec.range_max] = np.inf
    return poster, cam, uv, spec.scan(ranges)


def true_range_bearing(poster):
    c = poster.center[:2]
    return math.hypot(*c), math.atan2(c[1], c[0])


@pytest.mark.parametrize(
    "base_T_laser, mount",
    [
        (Pose2(), None),
        (Pose2(0.12, -0.04, 0.05), CameraMount(x=0.05, y=0.06, z=0.48, yaw=-0.1)),
    ],
)
def test_locates_the_centre_of_a_slanted_poster_with_mount_offsets(base_T_laser, mount):
    poster, cam, uv, scan = scene(base_T_laser=base_T_laser, camera_mount=mount)
    hit = locate_target(uv, cam, scan, base_T_laser=base_T_laser, label="P")
    r, b = true_range_bearing(poster)
    assert hit.observation.range == pytest.approx(r, abs=0.005)
    assert hit.observation.bearing == pytest.approx(b, abs=0.002)
    assert hit.observation.label == "P"
    np.testing.assert_allclose(hit.point, poster.center[:2], atol=0.006)
    assert hit.beams.size > 10
    assert np.all(np.linalg.eigvalsh(hit.observation.covariance) > 0)


def test_ignoring_the_mount_offsets_would_be_wrong():
    """The mounting matters: the same scan read as if the laser sat at the base origin misses."""
    base_T_laser = Pose2(0.3, 0.1, 0.0)
    poster, cam, uv, scan = scene(base_T_laser=base_T_laser)
    right = locate_target(uv, cam, scan, base_T_laser=base_T_laser)
    wrong = locate_target(uv, cam, scan)
    r, _ = true_range_bearing(poster)
    assert abs(right.observation.range - r) < 0.005 < abs(wrong.observation.range - r)


def test_nan_inf_zero_and_out_of_range_beams_are_ignored():
    poster, cam, uv, scan = scene()
    clean = locate_target(uv, cam, scan)
    ranges = scan.ranges.copy()
    idx = clean.beams
    ranges[idx[0::4]] = np.nan
    ranges[idx[1::4]] = np.inf
    ranges[idx[2::8]] = 0.0
    ranges[idx[6::8]] = 100.0  # beyond range_max
    dirty = locate_target(uv, cam, scan.with_ranges(ranges))
    corrupted = set(idx[0::4]) | set(idx[1::4]) | set(idx[2::8]) | set(idx[6::8])
    assert not set(dirty.beams) & corrupted
    assert set(dirty.beams) == set(idx) - corrupted
    assert dirty.observation.range == pytest.approx(clean.observation.range, abs=0.01)
    # fewer beams: a larger range variance
    assert dirty.observation.covariance[0, 0] > clean.observation.covariance[0, 0]


def test_no_valid_beam_is_a_typed_failure():
    _, cam, uv, scan = scene()
    hit = locate_target(uv, cam, scan)
    ranges = scan.ranges.copy()
    ranges[hit.beams] = np.where(np.arange(hit.beams.size) % 2, np.nan, np.inf)
    with pytest.raises(TargetNotLocalized) as err:
        locate_target(uv, cam, scan.with_ranges(ranges), span_fraction=0.8)
    assert err.value.reason == "no_valid_beam"


def test_an_object_outside_the_laser_field_of_view_is_a_typed_failure():
    _, cam, uv, _ = scene(center=(2.5, 0.9))
    narrow = LaserSpec("narrow", angle_min=-0.1, angle_increment=0.01, n_beams=21, range_min=0.02, range_max=4.0,
                       rate_hz=10.0)
    with pytest.raises(TargetNotLocalized) as err:
        locate_target(uv, cam, narrow.scan(np.full(21, 2.0)))
    assert err.value.reason == "outside_laser_fov"


def test_beams_passing_beside_the_object_do_not_move_the_range():
    """With the whole span used, edge beams hit the wall behind; the median is unmoved."""
    poster, cam, uv, scan = scene(facing=math.pi)
    full = locate_target(uv, cam, scan, span_fraction=1.0)
    ranges = scan.ranges.copy()
    ranges[full.beams[:3]] = 6.0  # three beams at the edge see the wall 6 m away
    hit = locate_target(uv, cam, scan.with_ranges(ranges), span_fraction=1.0)
    assert hit.observation.range == pytest.approx(true_range_bearing(poster)[0], abs=0.005)


def test_outline_centre_is_the_image_of_the_rectangle_centre_not_the_corner_mean():
    poster, cam, uv, _ = scene(facing=math.pi + 0.9)  # strongly slanted: perspective matters
    centre_uv, _ = cam.project_world(poster.center.reshape(1, 3), Pose2())
    np.testing.assert_allclose(outline_centre(uv), centre_uv[0], atol=1e-9)
    assert np.linalg.norm(uv.mean(axis=0) - centre_uv[0]) > 0.5


def test_bad_outlines_are_bad_input():
    _, cam, uv, scan = scene()
    with pytest.raises(BadInput):
        locate_target(uv[:3], cam, scan)
    bad = uv.copy()
    bad[1, 0] = np.nan
    with pytest.raises(BadInput):
        locate_target(bad, cam, scan)
    with pytest.raises(BadInput):
        locate_target(uv, cam, scan, span_fraction=0.0)


def test_bearing_variance_follows_the_pixel_sigma():
    _, cam, uv, scan = scene()
    a = locate_target(uv, cam, scan, pixel_sigma=1.0).observation.covariance
    b = locate_target(uv, cam, scan, pixel_sigma=3.0).observation.covariance
    assert b[1, 1] == pytest.approx(9.0 * a[1, 1], rel=0.05)
    assert math.sqrt(a[1, 1]) == pytest.approx(1.0 / cam.fx, rel=0.1)
