import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from seeknav.sensors import HOKUYO_URG04LX
from seeknav.sim.raycast import cast_rays, cast_rays_reference

SQUARE = np.array([[-2, -2, 2, -2], [2, -2, 2, 2], [2, 2, -2, 2], [-2, 2, -2, -2]], dtype=float)


def fan(n=360, angle_min=-math.pi, inc=None):
    return dict(angle_min=angle_min, angle_increment=inc or 2 * math.pi / n, n_rays=n)


def test_square_room_from_its_centre_matches_the_analytic_ranges():
    r, idx = cast_rays((0.0, 0.0), 0.0, segments=SQUARE, **fan())
    a = -math.pi + 2 * math.pi / 360 * np.arange(360)
    expected = 2.0 / np.maximum(np.abs(np.cos(a)), np.abs(np.sin(a)))
    np.testing.assert_allclose(r, expected, rtol=1e-9)
    assert (idx >= 0).all()
    # the beam straight ahead (angle 0) hits the wall x = 2, which is segment 1
    assert idx[180] == 1 and r[180] == pytest.approx(2.0)


def test_circle_of_segments_gives_the_radius_everywhere():
    k = 400
    t = np.linspace(0, 2 * math.pi, k + 1)
    pts = np.c_[3 * np.cos(t), 3 * np.sin(t)] + [1.0, -0.5]
    segs = np.hstack((pts[:-1], pts[1:]))
    r, _ = cast_rays((1.0, -0.5), 0.3, segments=segs, **fan(682, HOKUYO_URG04LX.angle_min, HOKUYO_URG04LX.angle_increment))
    # chords of a 400-gon sit between 3 cos(pi/400) and 3
    assert (r <= 3.0 + 1e-9).all() and (r >= 3 * math.cos(math.pi / k) - 1e-9).all()


def test_heading_rotates_the_fan():
    seg = np.array([[0.0, 3.0, 1.0, 3.0]])  # a short wall to the left of the origin
    r0, _ = cast_rays((0.0, 0.0), 0.0, segments=seg, angle_min=math.pi / 2, angle_increment=0.01, n_rays=1)
    r1, _ = cast_rays((0.0, 0.0), math.pi / 2, segments=seg, angle_min=0.0, angle_increment=0.01, n_rays=1)
    assert r0[0] == pytest.approx(3.0) and r1[0] == pytest.approx(3.0)
    r2, i2 = cast_rays((0.0, 0.0), -math.pi / 2, segments=seg, angle_min=0.0, angle_increment=0.01, n_rays=1)
    assert np.isinf(r2[0]) and i2[0] == -1


def test_nearest_segment_wins_and_nothing_behind_the_origin_counts():
    segs = np.array([[5.0, -1, 5.0, 1], [2.0, -1, 2.0, 1], [-1.0, -1, -1.0, 1]])
    r, idx = cast_rays((0.0, 0.0), 0.0, segments=segs, angle_min=0.0, angle_increment=0.1, n_rays=1)
    assert r[0] == pytest.approx(2.0) and idx[0] == 1


def test_empty_world_and_edge_on_segments():
    r, idx = cast_rays((0, 0), 0, segments=np.zeros((0, 4)), **fan(10))
    assert np.isinf(r).all() and (idx == -1).all()
    # a segment whose line passes through the origin is seen edge-on: no hit, no crash
    r, _ = cast_rays((0, 0), 0, segments=np.array([[1.0, 0.0, 2.0, 0.0]]), **fan(8))
    assert np.isinf(r).all()


def test_fan_straddling_the_pi_cut():
    seg = np.array([[-3.0, -1.0, -3.0, 1.0]])  # a wall behind the origin, across the -pi/pi cut
    r, _ = cast_rays((0, 0), math.pi, segments=seg, angle_min=-0.2, angle_increment=0.05, n_rays=9)
    a = -0.2 + 0.05 * np.arange(9)
    np.testing.assert_allclose(r, 3.0 / np.cos(a))


@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.sampled_from([(682, HOKUYO_URG04LX.angle_min, HOKUYO_URG04LX.angle_increment),
                     (361, -math.pi / 2, math.pi / 360), (360, -math.pi, 2 * math.pi / 360), (97, 0.3, 0.071)]),
)
def test_agrees_with_the_brute_force_loop(seed, geometry):
    rng = np.random.default_rng(seed)
    segs = rng.uniform(-6, 6, (30, 4))
    origin = rng.uniform(-3, 3, 2)
    heading = rng.uniform(-4, 4)
    n, amin, inc = geometry
    fast = cast_rays(origin, heading, angle_min=amin, angle_increment=inc, n_rays=n, segments=segs)
    slow = cast_rays_reference(origin, heading, angle_min=amin, angle_increment=inc, n_rays=n, segments=segs)
    np.testing.assert_allclose(fast[0], slow[0], rtol=1e-9)
    hit = np.isfinite(slow[0])
    # segment indices agree except where two segments are hit at the same distance (crossings)
    assert (fast[1][hit] == slow[1][hit]).mean() > 0.99


def test_rejects_a_bad_increment():
    with pytest.raises(ValueError):
        cast_rays((0, 0), 0, angle_min=0, angle_increment=0.0, n_rays=3, segments=SQUARE)
