"""The simulator's camera: grey images of a 2.5D world seen by a level pinhole camera.

The world is a :class:`~seeknav.sim.world.SurfaceTable`: vertical rectangles that stand on
floor segments of the ``map`` frame, each spanning heights ``bottom`` .. ``top``. Because the
camera is level (its optical axis is horizontal), every image column ``u`` looks along one
horizontal ray, and a column is rendered by one 2D ray cast against all segments
(the classic *ray casting* of 2.5D renderers [1]_). For a hit at forward depth ``z`` (metres
along the optical axis, not along the ray) row ``v`` sees the height

.. math:: h = z_c - (v - c_y) \\, z / f_y

where ``z_c`` is the optical centre's height, so a surface covers the rows
``c_y + (z_c - top) f_y / z <= v <= c_y + (z_c - bottom) f_y / z``. Each pixel shows the
nearest surface whose span contains its height; what no surface covers is floor (rows below
the horizon, a plain grey that darkens slightly with distance) or a plain light background.

Surfaces with a texture are one-sided, as posters are: seen from the side of their normal
``(dy, -dx)`` (the right of ``start -> end``) they show the texture, bilinearly sampled, with
texture column 0 at ``start`` and row 0 at ``top``; seen from behind they look like an
untextured surface. Untextured surfaces show their ``shade`` times a mild Lambertian factor
``0.6 + 0.4 |cos a|`` (``a`` between the horizontal ray and the surface normal), so corners
between walls stay visible. Lighting, blur and sensor noise are applied last
(:func:`render_view`).

:func:`render_view` is the fast renderer (a numba kernel, one core);
:func:`render_depth` gives the layers under it (intensity, depth, surface index);
:func:`render_view_reference` is a slow per-pixel 3D ray caster that the tests and
``benchmarks/bench_render.py`` check the fast one against.

References
----------
.. [1] F. Permadi, "Ray-Casting Tutorial for Game Development and Other Purposes", 1996.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import cv2
import numba
import numpy as np
from numpy.typing import NDArray

from seeknav.errors import BadInput
from seeknav.geometry import Pose2
from seeknav.sensors.camera import PinholeCamera
from seeknav.sim.world import SurfaceTable

__all__ = [
    "RenderedLayers",
    "render_view",
    "render_depth",
    "render_view_reference",
    "FLOOR_SHADE",
    "BACKGROUND_SHADE",
    "NO_SURFACE",
]

FLOOR_SHADE = 0.45
"""Grey level of the floor right under the camera, under unit light."""
FLOOR_FAR_FACTOR = 0.85
"""The floor's grey level far away, relative to :data:`FLOOR_SHADE`."""
FLOOR_FALLOFF_M = 8.0
"""Distance (metres of depth) over which the floor darkens towards its far grey level."""
BACKGROUND_SHADE = 0.8
"""Grey level above and beyond every surface (the ceiling, the sky), under unit light."""
NO_SURFACE = -1
"""Surface index of pixels that show the floor or the background."""

_MIN_DEPTH = 1e-6  # metres; hits nearer than this (the optical centre on a surface) are ignored
_PARALLEL_EPS = 1e-12  # |ray x segment| below this: the ray runs along the segment


class RenderedLayers(NamedTuple):
    """What each pixel of a rendered view shows, before lighting and noise.

    All arrays have the camera's shape ``(height, width)``.
    """

    intensity: NDArray[np.float32]
    """Grey level in [0, 1] under unit light (``light_gain=1``, ``light_offset=0``)."""
    depth: NDArray[np.float32]
    """Forward depth of the seen point, metres along the optical axis; ``inf`` for the background."""
    surface: NDArray[np.int32]
    """Row of the seen surface in the :class:`SurfaceTable`, or :data:`NO_SURFACE` (floor, background)."""


# --------------------------------------------------------------------------- public API
def render_view(
    table: SurfaceTable,
    camera: PinholeCamera,
    world_T_base: Pose2,
    *,
    light_gain: float = 1.0,
    light_offset: float = 0.0,
    noise_sigma: float = 0.0,
    blur_sigma: float = 0.0,
    rng: np.random.Generator | None = None,
) -> NDArray[np.uint8]:
    """Render the grey image that ``camera`` on a robot at ``world_T_base`` sees.

    Parameters
    ----------
    table
        The world's surfaces (:meth:`seeknav.sim.world.World.surface_table`), map frame.
    camera
        A level pinhole camera (``camera.is_level``); its mount places it on the robot.
    world_T_base
        The robot's pose ``base_link`` -> ``map``.
    light_gain, light_offset
        Lighting: a grey level ``g`` in [0, 1] becomes ``clip(light_gain * g + light_offset, 0, 1)``.
    noise_sigma
        Standard deviation of additive Gaussian sensor noise, in grey levels (0..255); 0 for none.
    blur_sigma
        Standard deviation of a Gaussian blur (defocus), pixels; 0 for none. Applied before noise.
    rng
        Source of the noise; required when ``noise_sigma > 0``.

    Returns
    -------
    ndarray
        ``(camera.height, camera.width)`` uint8 grey image.

    Raises
    ------
    seeknav.errors.BadInput
        (a ``ValueError``) for a camera that is not level, ``noise_sigma > 0`` without ``rng``,
        or a negative ``noise_sigma`` or ``blur_sigma``.

    Examples
    --------
    >>> from seeknav.sim.world import Wall, World
    >>> table = World(walls=(Wall((3.0, 2.0), (3.0, -2.0)),)).surface_table()
    >>> cam = PinholeCamera.from_fov(64, 48, hfov_deg=60.0)
    >>> image = render_view(table, cam, Pose2.identity())
    >>> image.shape, image.dtype, int(image[24, 32]) == round(0.62 * 255)
    ((48, 64), dtype('uint8'), True)
    """
    _check_lighting(noise_sigma, blur_sigma, rng)
    intensity = _render(table, camera, world_T_base, with_layers=False).intensity
    return _expose(
        intensity,
        light_gain=light_gain,
        light_offset=light_offset,
        noise_sigma=noise_sigma,
        blur_sigma=blur_sigma,
        rng=rng,
    )


def render_depth(table: SurfaceTable, camera: PinholeCamera, world_T_base: Pose2) -> RenderedLayers:
    """The layers of the view of :func:`render_view`: intensity, depth and surface index per pixel.

    Parameters
    ----------
    table, camera, world_T_base
        As in :func:`render_view`.

    Returns
    -------
    RenderedLayers
        ``(camera.height, camera.width)`` arrays: grey level under unit light, forward depth
        (metres, ``inf`` for the background) and the index of the surface in ``table``
        (:data:`NO_SURFACE` for floor and background).

    Raises
    ------
    seeknav.errors.BadInput
        For a camera that is not level.
    """
    return _render(table, camera, world_T_base, with_layers=True)


def _render(
    table: SurfaceTable, camera: PinholeCamera, world_T_base: Pose2, *, with_layers: bool
) -> RenderedLayers:
    """Run the column kernel; ``depth`` and ``surface`` are empty ``(0, 0)`` arrays unless ``with_layers``."""
    _check_level(camera)
    world_R_optical, origin = camera.world_T_optical(world_T_base)
    forward = world_R_optical[:2, 2]  # the optical axis (z), horizontal for a level camera
    right = world_R_optical[:2, 0]  # the optical x axis
    segments = np.ascontiguousarray(table.segments, dtype=np.float64)
    floor_intensity, floor_depth = _floor_rows(camera)

    shape = (camera.height, camera.width)
    layer_shape = shape if with_layers else (0, 0)  # fresh pages cost: allocate only what is used
    intensity = np.empty(shape, dtype=np.float32)
    depth = np.empty(layer_shape, dtype=np.float32)
    surface = np.empty(layer_shape, dtype=np.int32)
    _render_columns(
        segments,
        np.ascontiguousarray(table.bottom, dtype=np.float64),
        np.ascontiguousarray(table.top, dtype=np.float64),
        np.ascontiguousarray(table.shade, dtype=np.float64),
        np.ascontiguousarray(table.texture_index, dtype=np.int64),
        _front_facing(segments, origin[:2]),
        np.ascontiguousarray(table.atlas, dtype=np.float32),
        np.ascontiguousarray(table.texture_rects, dtype=np.int64).reshape(-1, 4),
        float(origin[0]),
        float(origin[1]),
        float(origin[2]),
        float(forward[0]),
        float(forward[1]),
        float(right[0]),
        float(right[1]),
        float(camera.fx),
        float(camera.fy),
        float(camera.cx),
        float(camera.cy),
        floor_intensity,
        floor_depth,
        intensity,
        depth,
        surface,
    )
    return RenderedLayers(intensity, depth, surface)


def render_view_reference(
    table: SurfaceTable,
    camera: PinholeCamera,
    world_T_base: Pose2,
    *,
    light_gain: float = 1.0,
    light_offset: float = 0.0,
    noise_sigma: float = 0.0,
    blur_sigma: float = 0.0,
    rng: np.random.Generator | None = None,
) -> NDArray[np.uint8]:
    """The image of :func:`render_view`, computed pixel by pixel by a 3D ray caster (slow).

    Each pixel's ray (:meth:`PinholeCamera.rays`, rotated into the map frame) is intersected
    with every surface rectangle in 3D, independently of the column decomposition of the fast
    renderer. Only for tests and benchmarks: several seconds for a 640x480 image of 200 surfaces.

    Parameters and result are those of :func:`render_view`.
    """
    _check_lighting(noise_sigma, blur_sigma, rng)
    _check_level(camera)
    height, width = camera.height, camera.width
    vv, uu = np.mgrid[0:height, 0:width]
    pixels = np.column_stack((uu.ravel(), vv.ravel())).astype(float)
    rays_base = camera.rays(pixels)  # unit (N, 3) in base_link
    rays_xy = world_T_base.rotate_vectors(rays_base[:, :2])
    rays_z = rays_base[:, 2]
    world_R_optical, origin = camera.world_T_optical(world_T_base)
    axis_cos = rays_xy @ world_R_optical[:2, 2] + rays_z * world_R_optical[2, 2]  # ray . optical axis

    seg = np.asarray(table.segments, dtype=float).reshape(-1, 4)
    p0 = seg[:, :2]
    edge = seg[:, 2:] - p0
    to_start = p0 - origin[:2]
    edge_len = np.hypot(edge[:, 0], edge[:, 1])
    intensity = np.empty(height * width)
    for i in range(height * width):
        dx, dy, dz = rays_xy[i, 0], rays_xy[i, 1], rays_z[i]
        with np.errstate(divide="ignore", invalid="ignore"):
            cross = dx * edge[:, 1] - dy * edge[:, 0]
            dist = (to_start[:, 0] * edge[:, 1] - to_start[:, 1] * edge[:, 0]) / cross
            along = (to_start[:, 0] * dy - to_start[:, 1] * dx) / cross
            height_at = origin[2] + dist * dz
            hit = (
                (np.abs(cross) > _PARALLEL_EPS)
                & (dist * axis_cos[i] > _MIN_DEPTH)
                & (along >= 0.0)
                & (along <= 1.0)
                & (height_at >= table.bottom)
                & (height_at <= table.top)
            )
        if hit.any():
            m = int(np.argmin(np.where(hit, dist, np.inf)))
            textured = table.texture_index[m] >= 0 and cross[m] < 0.0  # ray against the normal
            if textured:
                span = table.top[m] - table.bottom[m]
                intensity[i] = _bilinear_reference(
                    table.atlas,
                    table.texture_rects[table.texture_index[m]],
                    row=(table.top[m] - height_at[m]) / span,
                    col=along[m],
                )
            else:
                cos = abs(cross[m]) / (math.hypot(dx, dy) * edge_len[m])
                intensity[i] = table.shade[m] * (0.6 + 0.4 * cos)
        elif dz < 0.0:
            intensity[i] = _floor_intensity(-origin[2] / dz * axis_cos[i])
        else:
            intensity[i] = BACKGROUND_SHADE
    return _expose(
        intensity.reshape(height, width).astype(np.float32),
        light_gain=light_gain,
        light_offset=light_offset,
        noise_sigma=noise_sigma,
        blur_sigma=blur_sigma,
        rng=rng,
    )


# --------------------------------------------------------------------------- helpers
def _check_level(camera: PinholeCamera) -> None:
    if not camera.is_level:
        raise BadInput(
            f"the renderer needs a level camera, got pitch {camera.mount.pitch:.6g} rad",
            field="camera.mount.pitch",
        )


def _check_lighting(noise_sigma: float, blur_sigma: float, rng: np.random.Generator | None) -> None:
    if not noise_sigma >= 0.0:
        raise BadInput(f"must be >= 0, got {noise_sigma}", field="noise_sigma")
    if not blur_sigma >= 0.0:
        raise BadInput(f"must be >= 0, got {blur_sigma}", field="blur_sigma")
    if noise_sigma > 0.0 and rng is None:
        raise BadInput("noise_sigma > 0 needs an rng (numpy.random.Generator)", field="rng")


def _floor_intensity(depth: NDArray[np.float64] | float) -> NDArray[np.float64] | float:
    """Grey level of the floor at forward ``depth`` (metres): :data:`FLOOR_SHADE` darkening slowly."""
    fade = np.exp(-np.asarray(depth) / FLOOR_FALLOFF_M)
    return FLOOR_SHADE * (FLOOR_FAR_FACTOR + (1.0 - FLOOR_FAR_FACTOR) * fade)


def _floor_rows(camera: PinholeCamera) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """``(height,)`` grey level and depth of what each row shows when no surface covers it.

    Rows below the horizon (``v > cy``) see the floor at depth ``z_c f_y / (v - c_y)``; the
    others see the background at infinite depth.
    """
    below = np.arange(camera.height, dtype=float) - camera.cy
    with np.errstate(divide="ignore"):
        depth = np.where(below > 0.0, camera.mount.z * camera.fy / below, np.inf)
    intensity = np.where(below > 0.0, _floor_intensity(depth), BACKGROUND_SHADE)
    return intensity.astype(np.float32), depth.astype(np.float32)


def _front_facing(segments: NDArray[np.float64], origin_xy: NDArray[np.float64]) -> NDArray[np.bool_]:
    """``(M,)`` True where ``origin_xy`` lies on the normal side ``(dy, -dx)`` of each segment."""
    ex = segments[:, 2] - segments[:, 0]
    ey = segments[:, 3] - segments[:, 1]
    return (origin_xy[0] - segments[:, 0]) * ey - (origin_xy[1] - segments[:, 1]) * ex > 0.0


def _bilinear_reference(
    atlas: NDArray[np.float32], rect: NDArray[np.int64], *, row: float, col: float
) -> float:
    """Bilinear sample of the texture ``rect`` of ``atlas`` at fractional position (0..1, 0..1)."""
    row0, col0, rows, cols = (int(x) for x in rect)
    r = min(max(row * rows - 0.5, 0.0), rows - 1.0)
    c = min(max(col * cols - 0.5, 0.0), cols - 1.0)
    r_lo, c_lo = int(r), int(c)
    r_hi, c_hi = min(r_lo + 1, rows - 1), min(c_lo + 1, cols - 1)
    fr, fc = r - r_lo, c - c_lo
    tex = atlas[row0 : row0 + rows, col0 : col0 + cols]
    top = (1.0 - fc) * tex[r_lo, c_lo] + fc * tex[r_lo, c_hi]
    bottom = (1.0 - fc) * tex[r_hi, c_lo] + fc * tex[r_hi, c_hi]
    return float((1.0 - fr) * top + fr * bottom)


def _expose(
    intensity: NDArray[np.float32],
    *,
    light_gain: float,
    light_offset: float,
    noise_sigma: float,
    blur_sigma: float,
    rng: np.random.Generator | None,
) -> NDArray[np.uint8]:
    """Lighting, blur, noise and quantization of a ``(H, W)`` grey image in [0, 1] to uint8."""
    out = intensity * np.float32(255.0 * light_gain) + np.float32(255.0 * light_offset)
    np.clip(out, 0.0, 255.0, out=out)
    if blur_sigma > 0.0:
        out = cv2.GaussianBlur(out, (0, 0), sigmaX=blur_sigma, borderType=cv2.BORDER_REPLICATE)
    if noise_sigma > 0.0:
        assert rng is not None  # checked by _check_lighting
        out += np.float32(noise_sigma) * rng.standard_normal(out.shape, dtype=np.float32)
        np.clip(out, 0.0, 255.0, out=out)
    out += np.float32(0.5)
    return out.astype(np.uint8)


@numba.njit(cache=True)
def _render_columns(
    segments,
    bottom,
    top,
    shade,
    texture_index,
    front,
    atlas,
    texture_rects,
    ox,
    oy,
    oz,
    ax,
    ay,
    rx,
    ry,
    fx,
    fy,
    cx,
    cy,
    floor_intensity,
    floor_depth,
    intensity,
    depth,
    surface,
):  # pragma: no cover - compiled
    """Fill ``intensity``, ``depth`` and ``surface`` (H, W) column by column.

    ``(ox, oy, oz)`` is the optical centre, ``(ax, ay)`` the optical axis and ``(rx, ry)`` the
    optical x axis in the map frame. Column ``u`` casts the ray ``a + (u - cx) / fx * r``,
    whose forward component is 1, so the ray parameter of a hit is its forward depth.
    ``depth`` and ``surface`` are written only when they have the shape of ``intensity``.
    """
    height, width = intensity.shape
    with_layers = depth.shape == intensity.shape
    n_seg = segments.shape[0]
    hit_depth = np.empty(n_seg)
    hit_along = np.empty(n_seg)
    hit_cos = np.empty(n_seg)
    hit_index = np.empty(n_seg, dtype=np.int64)
    filled = np.empty(height, dtype=np.bool_)
    for u in range(width):
        slope = (u - cx) / fx
        dx = ax + slope * rx
        dy = ay + slope * ry
        ray_len = math.sqrt(dx * dx + dy * dy)

        # All hits of this column's ray, kept sorted by depth (insertion sort: few hits).
        n_hit = 0
        for m in range(n_seg):
            x0 = segments[m, 0]
            y0 = segments[m, 1]
            ex = segments[m, 2] - x0
            ey = segments[m, 3] - y0
            cross = dx * ey - dy * ex
            if abs(cross) < _PARALLEL_EPS:
                continue
            wx = x0 - ox
            wy = y0 - oy
            z = (wx * ey - wy * ex) / cross
            if z <= _MIN_DEPTH:
                continue
            s = (wx * dy - wy * dx) / cross
            if s < 0.0 or s > 1.0:
                continue
            j = n_hit
            while j > 0 and hit_depth[j - 1] > z:
                hit_depth[j] = hit_depth[j - 1]
                hit_along[j] = hit_along[j - 1]
                hit_cos[j] = hit_cos[j - 1]
                hit_index[j] = hit_index[j - 1]
                j -= 1
            hit_depth[j] = z
            hit_along[j] = s
            hit_cos[j] = abs(cross) / (ray_len * math.sqrt(ex * ex + ey * ey))
            hit_index[j] = m
            n_hit += 1

        # Near to far: each surface takes the rows of its height span not taken yet.
        filled[:] = False
        left = height
        for k in range(n_hit):
            if left == 0:
                break
            z = hit_depth[k]
            m = hit_index[k]
            px_per_m = fy / z
            r0 = max(0, int(math.ceil(cy + (oz - top[m]) * px_per_m)))
            r1 = min(height - 1, int(math.floor(cy + (oz - bottom[m]) * px_per_m)))
            if r0 > r1:
                continue
            t = texture_index[m]
            if t >= 0 and front[m]:
                row0 = texture_rects[t, 0]
                col0 = texture_rects[t, 1]
                rows = texture_rects[t, 2]
                cols = texture_rects[t, 3]
                c = min(max(hit_along[k] * cols - 0.5, 0.0), cols - 1.0)
                c_lo = int(c)
                c_hi = min(c_lo + 1, cols - 1)
                fc = c - c_lo
                rows_per_m = rows / (top[m] - bottom[m])
                for r in range(r0, r1 + 1):
                    if filled[r]:
                        continue
                    h = oz - (r - cy) / px_per_m
                    tr = min(max((top[m] - h) * rows_per_m - 0.5, 0.0), rows - 1.0)
                    r_lo = int(tr)
                    r_hi = min(r_lo + 1, rows - 1)
                    fr = tr - r_lo
                    a_lo = row0 + r_lo
                    a_hi = row0 + r_hi
                    upper = (1.0 - fc) * atlas[a_lo, col0 + c_lo] + fc * atlas[a_lo, col0 + c_hi]
                    lower = (1.0 - fc) * atlas[a_hi, col0 + c_lo] + fc * atlas[a_hi, col0 + c_hi]
                    intensity[r, u] = (1.0 - fr) * upper + fr * lower
                    if with_layers:
                        depth[r, u] = z
                        surface[r, u] = m
                    filled[r] = True
                    left -= 1
            else:
                value = shade[m] * (0.6 + 0.4 * hit_cos[k])
                for r in range(r0, r1 + 1):
                    if filled[r]:
                        continue
                    intensity[r, u] = value
                    if with_layers:
                        depth[r, u] = z
                        surface[r, u] = m
                    filled[r] = True
                    left -= 1

        for r in range(height):
            if not filled[r]:
                intensity[r, u] = floor_intensity[r]
                if with_layers:
                    depth[r, u] = floor_depth[r]
                    surface[r, u] = NO_SURFACE
