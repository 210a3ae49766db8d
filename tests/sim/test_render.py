"""Tests of the simulator's camera renderer (seeknav.sim.render)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from seeknav.assets import texture_path
from seeknav.geometry import Pose2
from seeknav.sensors.camera import CameraMount, PinholeCamera, nao_head_camera
from seeknav.sim.render import (
    BACKGROUND_SHADE,
    FLOOR_SHADE,
    NO_SURFACE,
    render_depth,
    render_view,
    render_view_reference,
)
from seeknav.sim.world import Box, Poster, Wall, World

CAMERA = nao_head_camera()  # 640x480, level at 0.48 m, 5 cm ahead of base_link
SMALL = PinholeCamera.from_fov(64, 48, hfov_deg=60.0, mount=CameraMount(z=0.5))


def _poster_ahead(texture: np.ndarray, *, x: float, width: float, bottom: float, y: float = 0.0) -> Poster:
    """A poster centred at ``(x, y)`` whose texture faces -x (towards a robot at the origin)."""
    return Poster.facing("poster", texture, center=(x, y), facing=math.pi, width=width, bottom=bottom)


def _random_texture(shape: tuple[int, int], seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, shape, dtype=np.uint8)


def _signed_distance_to_quad(quad_uv: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """``(H, W)`` distance (px) of each pixel centre to the edge of a convex quadrilateral,
    positive inside and negative outside (exact inside, a lower bound of the distance outside)."""
    vv, uu = np.mgrid[0 : shape[0], 0 : shape[1]].astype(float)
    centre = quad_uv.mean(axis=0)
    dist = np.full(shape, np.inf)
    for a, b in zip(quad_uv, np.roll(quad_uv, -1, axis=0)):
        n = np.array([b[1] - a[1], a[0] - b[0]]) / np.linalg.norm(b - a)
        if (centre - a) @ n < 0:
            n = -n
        dist = np.minimum(dist, (uu - a[0]) * n[0] + (vv - a[1]) * n[1])
    return dist


def _poster_index(world: World, name: str = "poster") -> int:
    table = world.surface_table()
    textured = np.flatnonzero(table.texture_index >= 0)
    return int(textured[[p.name for p in world.posters].index(name)])


# --------------------------------------------------------------------------- posters
def test_poster_covers_its_projected_outline():
    poster = _poster_ahead(_random_texture((90, 120)), x=3.0, y=0.4, width=1.2, bottom=0.2)
    world = World(posters=(poster,))
    world_T_base = Pose2(0.4, -0.1, 0.15)
    layers = render_depth(world.surface_table(), CAMERA, world_T_base)

    uv, in_front = CAMERA.project_world(poster.corners(), world_T_base)
    assert in_front.all() and CAMERA.in_image(uv).all()
    dist = _signed_distance_to_quad(uv, layers.surface.shape)
    index = _poster_index(world)
    inside, outside = dist > 1.5, dist < -1.5
    assert inside.sum() > 5000
    assert np.all(layers.surface[inside] == index)
    assert not np.any(layers.surface[outside] == index)
    # the poster is seen at the depth of its board
    expected_depth = CAMERA.world_to_camera(poster.center.reshape(1, 3), world_T_base)[0, 2]
    centre_uv = np.round(CAMERA.project_world(poster.center.reshape(1, 3), world_T_base)[0][0]).astype(int)
    assert layers.depth[centre_uv[1], centre_uv[0]] == pytest.approx(expected_depth, abs=0.02)


def test_texture_orientation_left_right_top_bottom():
    # four quadrants: top-left 0, top-right 85, bottom-left 170, bottom-right 255
    texture = np.zeros((60, 80), dtype=np.uint8)
    texture[:30, 40:] = 85
    texture[30:, :40] = 170
    texture[30:, 40:] = 255
    poster = _poster_ahead(texture, x=2.5, width=1.0, bottom=0.1)
    world_T_base = Pose2(0.0, 0.0, 0.05)
    image = render_view(World(posters=(poster,)).surface_table(), CAMERA, world_T_base)

    (x0, y0), (x1, y1) = poster.start, poster.end
    for s, h_frac, expected in [(0.25, 0.25, 0), (0.75, 0.25, 85), (0.25, 0.75, 170), (0.75, 0.75, 255)]:
        h = poster.top - h_frac * (poster.top - poster.bottom)
        point = np.array([[x0 + s * (x1 - x0), y0 + s * (y1 - y0), h]])
        u, v = np.round(CAMERA.project_world(point, world_T_base)[0][0]).astype(int)
        assert abs(int(image[v, u]) - expected) <= 2, (s, h_frac)


def test_poster_seen_from_behind_shows_the_board_shade():
    poster = _poster_ahead(_random_texture((60, 80)), x=2.0, width=1.0, bottom=0.3)
    world = World(posters=(poster,))
    table = world.surface_table()
    behind = Pose2(4.0, 0.0, math.pi)  # looking back at the poster from +x, its untextured side
    layers = render_depth(table, CAMERA, behind)
    uv, _ = CAMERA.project_world(poster.corners(), behind)
    inside = _signed_distance_to_quad(uv, layers.surface.shape) > 1.5
    assert inside.sum() > 2000
    assert np.all(layers.surface[inside] == _poster_index(world))
    values = layers.intensity[inside]
    assert values.max() - values.min() < 0.01  # no texture
    assert poster.board_shade * 0.6 <= values.mean() <= poster.board_shade + 1e-6

    front = render_depth(table, CAMERA, Pose2.identity())
    uv, _ = CAMERA.project_world(poster.corners(), Pose2.identity())
    inside = _signed_distance_to_quad(uv, front.surface.shape) > 1.5
    assert front.intensity[inside].std() > 0.1  # the random texture


@pytest.mark.parametrize("source", ["random", "box.png"])
def test_bilinear_sampling_matches_cv2_resize(source):
    if source == "random":
        texture = _random_texture((12, 16), seed=3)  # magnified 4 times
    else:
        full = cv2.imread(str(texture_path(source)), cv2.IMREAD_GRAYSCALE)
        texture = np.ascontiguousarray(full[:222, :296])  # 4:3, minified about 4.6 times
    # A frontal poster that exactly fills the image: at depth D the image spans W D / fx metres.
    depth = 1.0
    width = SMALL.width * depth / SMALL.fx
    height = width * texture.shape[0] / texture.shape[1]
    assert height == pytest.approx(SMALL.height * depth / SMALL.fy)
    poster = _poster_ahead(texture, x=depth, width=width, bottom=SMALL.mount.z - height / 2)
    layers = render_depth(World(posters=(poster,)).surface_table(), SMALL, Pose2.identity())

    expected = cv2.resize(texture, (SMALL.width, SMALL.height), interpolation=cv2.INTER_LINEAR).astype(float)
    rendered = layers.intensity.astype(float) * 255.0
    core = (slice(2, -2), slice(2, -2))
    assert np.all(layers.surface[core] == 0)
    assert np.abs(rendered[core] - expected[core]).max() <= 2.0
    # the test can tell bilinear from nearest-neighbour sampling
    nearest = cv2.resize(texture, (SMALL.width, SMALL.height), interpolation=cv2.INTER_NEAREST).astype(float)
    assert np.abs(rendered[core] - nearest[core]).max() > 10.0


# --------------------------------------------------------------------------- occlusion
def test_wall_between_camera_and_poster_hides_it():
    poster = _poster_ahead(_random_texture((60, 80)), x=4.0, width=1.0, bottom=0.3)
    wall = Wall((2.0, 1.0), (2.0, -1.0), height=2.5)
    world = World(walls=(wall,), posters=(poster,))
    layers = render_depth(world.surface_table(), CAMERA, Pose2.identity())
    uv, _ = CAMERA.project_world(poster.corners(), Pose2.identity())
    inside = _signed_distance_to_quad(uv, layers.surface.shape) > 0
    assert np.all(layers.surface[inside] == 0)  # the wall is surface 0
    assert not np.any(layers.surface == _poster_index(world))
    assert np.allclose(layers.depth[inside], 2.0 - CAMERA.mount.x, atol=1e-3)

    no_wall = render_depth(World(posters=(poster,)).surface_table(), CAMERA, Pose2.identity())
    assert np.all(no_wall.surface[inside] == _poster_index(World(posters=(poster,))))


def test_low_box_hides_only_the_lower_part_of_a_wall():
    wall = Wall((5.0, 2.0), (5.0, -2.0), height=2.5)
    box = Box(center=(2.5, 0.0), size=(0.4, 1.0), height=0.6)
    world = World(walls=(wall,), boxes=(box,))
    layers = render_depth(world.surface_table(), CAMERA, Pose2.identity())
    box_faces = {1, 2, 3, 4}  # all_walls(): the wall, then the box's four sides

    u = int(round(CAMERA.cx))
    edges = np.array([[2.3, 0.0, 0.6], [2.3, 0.0, 0.0], [5.0, 0.0, 2.5], [5.0, 0.0, 0.0]])  # box front, wall
    v_top, v_bottom, v_wall_top, v_wall_bottom = CAMERA.project_world(edges, Pose2.identity())[0][:, 1]
    assert v_top < v_wall_bottom < v_bottom  # the box covers the wall's foot
    column = layers.surface[:, u]
    rows = np.arange(CAMERA.height)
    wall_rows = (rows > v_wall_top + 1) & (rows < v_top - 1)
    box_rows = (rows > v_top + 1) & (rows < v_bottom - 1)
    assert wall_rows.sum() > 50 and box_rows.sum() > 10
    assert np.all(column[wall_rows] == 0)
    assert set(column[box_rows].tolist()) <= box_faces
    assert not np.any(column[rows > v_top + 1] == 0)


def test_glass_wall_is_seen_by_the_camera():
    world = World(walls=(Wall((3.0, 1.0), (3.0, -1.0), glass=True),))
    assert world.laser_segments(0.3).shape[0] == 0  # invisible to the laser...
    layers = render_depth(world.surface_table(), SMALL, Pose2.identity())
    assert layers.surface[SMALL.height // 2, SMALL.width // 2] == 0  # ...but not to the camera
    image = render_view(world.surface_table(), SMALL, Pose2.identity())
    assert abs(int(image[SMALL.height // 2, SMALL.width // 2]) - 0.62 * 255) <= 2


# --------------------------------------------------------------------------- shading
def test_floor_and_background_are_plain():
    layers = render_depth(World().surface_table(), CAMERA, Pose2.identity())
    assert np.all(layers.surface == NO_SURFACE)
    above = np.arange(CAMERA.height) < CAMERA.cy
    assert np.all(layers.intensity[above] == np.float32(BACKGROUND_SHADE))
    assert np.all(np.isinf(layers.depth[above]))
    floor = layers.intensity[~above]
    assert np.all(floor == floor[:, :1])  # featureless: constant along each row
    assert np.all(np.diff(floor[:, 0]) >= 0)  # darker towards the horizon (farther)
    assert 0.3 < floor.min() < floor.max() <= FLOOR_SHADE
    # the floor's depth is where the row's ray meets z = 0
    v = CAMERA.height - 1
    assert layers.depth[v, 0] == pytest.approx(CAMERA.mount.z * CAMERA.fy / (v - CAMERA.cy), rel=1e-5)


def test_untextured_wall_shading_depends_on_incidence():
    frontal = World(walls=(Wall((3.0, 2.0), (3.0, -2.0)),))
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    oblique = World(walls=(Wall((3.0 - 2 * c, -2 * s), (3.0 + 2 * c, 2 * s)),))  # normal 60 deg off the ray
    centre = (SMALL.height // 2, SMALL.width // 2)
    i_frontal = render_depth(frontal.surface_table(), SMALL, Pose2.identity()).intensity[centre]
    i_oblique = render_depth(oblique.surface_table(), SMALL, Pose2.identity()).intensity[centre]
    assert i_frontal == pytest.approx(0.62, abs=0.005)
    assert i_oblique == pytest.approx(0.62 * (0.6 + 0.4 * 0.5), abs=0.01)


def test_light_gain_and_offset():
    table = World(walls=(Wall((3.0, 2.0), (3.0, -2.0)),)).surface_table()
    layers = render_depth(table, SMALL, Pose2.identity())
    image = render_view(table, SMALL, Pose2.identity(), light_gain=0.5, light_offset=0.1)
    expected = np.clip(0.5 * layers.intensity + 0.1, 0, 1) * 255
    assert np.abs(image - expected).max() <= 0.51
    saturated = render_view(table, SMALL, Pose2.identity(), light_gain=3.0)
    assert saturated.max() == 255 and np.all(saturated[layers.intensity > 1 / 3 + 1e-3] == 255)


def test_blur_smooths_the_texture():
    poster = _poster_ahead(_random_texture((60, 80)), x=2.0, width=1.0, bottom=0.3)
    table = World(posters=(poster,)).surface_table()
    sharp = render_view(table, CAMERA, Pose2.identity())
    blurred = render_view(table, CAMERA, Pose2.identity(), blur_sigma=2.0)
    def roughness(image):
        return np.abs(np.diff(image.astype(float), axis=1)).mean()

    assert roughness(blurred) < 0.5 * roughness(sharp)
    assert abs(blurred.astype(float).mean() - sharp.astype(float).mean()) < 1.0


# --------------------------------------------------------------------------- noise and errors
def test_noise_is_seeded():
    table = World(walls=(Wall((3.0, 2.0), (3.0, -2.0)),)).surface_table()
    pose = Pose2(0.1, 0.2, 0.1)

    def noisy(seed):
        return render_view(table, SMALL, pose, noise_sigma=4.0, rng=np.random.default_rng(seed))

    a, b, c = noisy(7), noisy(7), noisy(8)
    clean = render_view(table, SMALL, pose)
    assert a.dtype == np.uint8 and a.shape == (SMALL.height, SMALL.width)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    residual = a.astype(float) - clean
    assert 3.0 < residual.std() < 5.0 and abs(residual.mean()) < 0.5


def test_noise_without_rng_raises():
    table = World().surface_table()
    with pytest.raises(ValueError, match="rng"):
        render_view(table, SMALL, Pose2.identity(), noise_sigma=2.0)
    with pytest.raises(ValueError):
        render_view(table, SMALL, Pose2.identity(), blur_sigma=-1.0)


def test_pitched_camera_raises():
    pitched = SMALL.with_mount(CameraMount(z=0.5, pitch=0.1))
    table = World(walls=(Wall((3.0, 2.0), (3.0, -2.0)),)).surface_table()
    for render in (render_view, render_depth, render_view_reference):
        with pytest.raises(ValueError, match="level"):
            render(table, pitched, Pose2.identity())


# --------------------------------------------------------------------------- reference
def test_fast_renderer_agrees_with_the_per_pixel_reference():
    texture = cv2.imread(str(texture_path("graf.png")), cv2.IMREAD_GRAYSCALE)
    world = World(
        walls=(
            Wall((-1.0, -3.0), (6.0, -3.0)),
            Wall((6.0, -3.0), (6.0, 3.0), shade=0.7),
            Wall((6.0, 3.0), (-1.0, 3.0)),
            Wall((2.0, 1.0), (2.5, 1.8), glass=True),
        ),
        boxes=(
            Box(center=(3.0, -1.0), size=(0.6, 0.4), yaw=0.4),
            Box(center=(4.5, 1.5), size=(0.5, 0.5), height=1.2),
        ),
        posters=(_poster_ahead(texture, x=5.0, y=0.2, width=1.2, bottom=0.4),),
    )
    table = world.surface_table()
    camera = PinholeCamera.from_fov(64, 48, hfov_deg=60.9, vfov_deg=47.6, mount=CAMERA.mount)
    turned = camera.with_mount(CameraMount(x=0.1, y=0.05, z=0.7, yaw=0.3))  # off-centre, looking left
    views = [(camera, Pose2(0.0, 0.0, 0.0)), (camera, Pose2(1.0, 0.5, -0.3)), (camera, Pose2(0.5, -2.0, 0.9))]
    views += [(camera, Pose2(5.5, 0.0, math.pi)), (turned, Pose2(0.5, -0.5, -0.2))]
    for view_camera, pose in views:
        fast = render_view(table, view_camera, pose, light_gain=0.9, light_offset=0.05)
        slow = render_view_reference(table, view_camera, pose, light_gain=0.9, light_offset=0.05)
        differ = np.abs(fast.astype(int) - slow) > 2
        assert differ.mean() < 0.01, pose
        assert len(np.unique(render_depth(table, view_camera, pose).surface)) >= 2
