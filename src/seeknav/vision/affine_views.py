"""Affine view synthesis: features of an image as it would look from oblique viewpoints (ASIFT).

A planar object seen at latitude ``theta`` off its normal is, locally, the frontal view squeezed
by ``t = 1 / cos(theta)`` along one direction (the *tilt*) after a rotation ``phi`` (the
*longitude*). Simulating a few such views of a model image and describing each lets features
match a scene that sees the object obliquely, where the descriptors of the frontal view no
longer do. Each simulated view is the image rotated by ``phi``, blurred along x by
``0.8 * sqrt(t**2 - 1)`` (anti-aliasing) and shrunk by ``t`` along x (Morel and Yu 2009); its
keypoints are mapped back into the original image's pixels, and those near the simulated
view's border (where the warp made edges of its own) are dropped.

Several descriptors then describe one place, so match with the FGINN ratio test
(``separation`` of :func:`seeknav.vision.matching.match_features`).

References
----------
J.-M. Morel and G. Yu, "ASIFT: A new framework for fully affine invariant image comparison",
SIAM Journal on Imaging Sciences 2(2), 2009.
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

import cv2
import numpy as np
from numpy.typing import NDArray

from seeknav.errors import BadInput
from seeknav.vision.features import Features
from seeknav.vision.image import check_gray

__all__ = ["DEFAULT_TILTS", "HALF_STEP_ZOOMS", "TILT_SIGMA_POWER", "VIEW_MAX_PIXELS", "view_affines", "simulate_view",
           "synthesized_features"]

#: Tilts simulated by default: about 45 and 60 degrees off the normal.
DEFAULT_TILTS = (math.sqrt(2.0), 2.0)

VIEW_MAX_PIXELS = 1 << 21
"""Largest image (pixels, 2.1 million: a 1920x1080 frame fits) whose oblique views are made at
its own size; the views of a larger one are made from it reduced to this size (INTER_AREA),
their keypoints mapped back to its pixels, so that the nine default views cost at most about
2.3 times what the image itself does (at 8.4 MP they would cost 9 times)."""

#: Positional uncertainty of a keypoint found in a view of tilt ``t``, relative to one found in
#: the image itself: ``t ** TILT_SIGMA_POWER``. Its position error in the view is stretched by
#: ``t`` along the tilt axis when mapped back (and a corner detector's position is not affine
#: covariant), so the image's own keypoints fix a homography more precisely; weighting them so
#: keeps the tilted views' recall without their imprecision. (A power of 2 did as well on the
#: synthesized zoom+rotation pairs and lost a real HPatches pair.)
TILT_SIGMA_POWER = 1.0

#: Half of harris-sift's default pyramid step (``2**(1/3)``): one view between its scales.
HALF_STEP_ZOOMS = (2.0 ** (1.0 / 6.0),)


def view_affines(tilts: Sequence[float] = DEFAULT_TILTS, *, longitude_step_deg: float = 72.0
                 ) -> list[tuple[float, float]]:
    """The ``(tilt, longitude)`` pairs to simulate: for each tilt ``t``, longitudes from 0 to 180
    degrees (exclusive) in steps of ``longitude_step_deg / t`` (Morel and Yu's sampling).

    Returns
    -------
    list of (float, float)
        Tilt (> 1) and longitude in radians.

    Examples
    --------
    >>> [(round(t, 3), round(math.degrees(p))) for t, p in view_affines([2.0])]
    [(2.0, 0), (2.0, 36), (2.0, 72), (2.0, 108), (2.0, 144)]
    """
    out = []
    for t in tilts:
        if not t > 1:
            raise BadInput(f"tilts must be > 1, got {t}", field="tilts")
        step = math.radians(longitude_step_deg) / t
        out += [(float(t), k * step) for k in range(int(math.ceil(math.pi / step - 1e-9)))]
    return out


def simulate_view(image: np.ndarray, tilt: float, longitude: float) -> tuple[np.ndarray, NDArray[np.float64],
                                                                               NDArray[np.bool_]]:
    """The image seen with the given tilt after a rotation by ``longitude``.

    Parameters
    ----------
    image
        ``(rows, cols)`` grey image; not changed.
    tilt
        ``t >= 1``: the view is shrunk by ``t`` along its x axis.
    longitude
        Rotation before the tilt, radians.

    Returns
    -------
    view : ndarray
        The simulated view (same dtype), on a canvas that holds the whole rotated image.
    A : ndarray, shape (2, 3)
        Maps original pixels into view pixels: ``[x_v, y_v]^T = A [x, y, 1]^T``.
    valid : ndarray of bool, shape of ``view``
        Pixels that come from inside the image.
    """
    img = check_gray(image)
    h, w = img.shape
    c, s = math.cos(longitude), math.sin(longitude)
    corners = np.array([[0, 0], [w, 0], [w, h], [0, h]], np.float64)
    R = np.array([[c, s], [-s, c]])
    rc = corners @ R.T
    lo, hi = rc.min(axis=0), rc.max(axis=0)
    A_rot = np.hstack([R, -lo[:, None]])
    size = (int(math.ceil(hi[0] - lo[0])), int(math.ceil(hi[1] - lo[1])))
    view = cv2.warpAffine(img, A_rot, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    valid = cv2.warpAffine(np.full((h, w), 255, np.uint8), A_rot, size, flags=cv2.INTER_NEAREST,
                           borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    if tilt > 1:
        view = cv2.GaussianBlur(view, (0, 0), sigmaX=0.8 * math.sqrt(tilt * tilt - 1.0), sigmaY=0.01)
        new_w = max(1, int(round(size[0] / tilt)))
        fx = new_w / size[0]
        view = cv2.resize(view, (new_w, size[1]), interpolation=cv2.INTER_LINEAR)
        valid = cv2.resize(valid, (new_w, size[1]), interpolation=cv2.INTER_NEAREST)
        S = np.array([[fx, 0.0, 0.5 * fx - 0.5], [0.0, 1.0, 0.0]])
        A = np.hstack([S[:, :2] @ A_rot[:, :2], (S[:, :2] @ A_rot[:, 2] + S[:, 2])[:, None]])
    else:
        A = A_rot
    return view, A, valid > 0


def synthesized_features(extract: Callable[[np.ndarray], Features], image: np.ndarray, *,
                         tilts: Sequence[float] = DEFAULT_TILTS, longitude_step_deg: float = 72.0,
                         border: float = 8.0, zooms: Sequence[float] = ()) -> Features:
    """Features of the image itself and of its simulated oblique views, in the image's pixels.

    Parameters
    ----------
    extract
        A feature method (``Features`` of a grey image).
    image
        ``(rows, cols)`` grey image.
    tilts, longitude_step_deg
        The views to simulate (see :func:`view_affines`); no tilts: the image's own features.
    border
        Keypoints closer than this (view pixels) to a view's border are dropped.
    zooms
        Also the image shrunk by each of these factors (> 1): a detector that samples scale in
        steps (harris-sift's pyramid) then has descriptors between its steps too, for a scene
        whose zoom falls between them (:data:`HALF_STEP_ZOOMS`).

    Returns
    -------
    Features
        The image's own features first, then each view's, positions mapped back by the
        inverse affine map; scales multiplied by ``sqrt(t)`` (the mean stretch back), or by
        the zoom; ``position_sigmas`` 1 for the image's own and the zoomed features,
        ``t ** TILT_SIGMA_POWER`` for a tilted view's. An image of more than :data:`VIEW_MAX_PIXELS` has its tilted views made from
        it reduced to that size.
    """
    img = check_gray(image)
    own = extract(img)
    parts = [own]
    kernel = np.ones((3, 3), np.uint8)
    # the views of a large image are made from it reduced to VIEW_MAX_PIXELS (their cost bounded)
    shrink = min(1.0, math.sqrt(VIEW_MAX_PIXELS / img.size))
    src = img if shrink == 1.0 else cv2.resize(img, (max(1, round(img.shape[1] * shrink)),
                                                     max(1, round(img.shape[0] * shrink))), interpolation=cv2.INTER_AREA)
    sx, sy = img.shape[1] / src.shape[1], img.shape[0] / src.shape[0]
    for t, phi in view_affines(tilts, longitude_step_deg=longitude_step_deg) if tilts else []:
        view, A, valid = simulate_view(src, t, phi)
        f = extract(view)
        if len(f) == 0:
            continue
        inner = cv2.erode(valid.astype(np.uint8), kernel, iterations=max(1, int(round(border))))
        xi = np.clip(np.rint(f.points[:, 0]).astype(int), 0, view.shape[1] - 1)
        yi = np.clip(np.rint(f.points[:, 1]).astype(int), 0, view.shape[0] - 1)
        keep = inner[yi, xi] > 0
        if not keep.any():
            continue
        f = f.subset(np.nonzero(keep)[0])
        Ainv = cv2.invertAffineTransform(A)
        back = f.points @ Ainv[:, :2].T + Ainv[:, 2]
        if shrink != 1.0:  # pixels of the reduced image to the image's own
            back = (back + 0.5) * np.array([sx, sy]) - 0.5
        parts.append(Features(back, f.scales * math.sqrt(t * sx * sy), f.orientations, f.responses, f.descriptors,
                              own.method or f.method, f.binary, np.full(len(f), t ** TILT_SIGMA_POWER)))
    rows, cols = img.shape
    for z in zooms:
        if not z > 1:
            raise BadInput(f"zooms must be > 1, got {z}", field="zooms")
        size = (max(1, int(round(cols / z))), max(1, int(round(rows / z))))
        f = extract(cv2.resize(img, size, interpolation=cv2.INTER_AREA))
        if len(f) == 0:
            continue
        fx, fy = cols / size[0], rows / size[1]
        back = np.column_stack([(f.points[:, 0] + 0.5) * fx - 0.5, (f.points[:, 1] + 0.5) * fy - 0.5])
        parts.append(Features(back, f.scales * math.sqrt(fx * fy), f.orientations, f.responses, f.descriptors,
                              own.method or f.method, f.binary))
    if len(parts) == 1:
        return own
    return Features(np.vstack([p.points for p in parts]), np.concatenate([p.scales for p in parts]),
                    np.concatenate([p.orientations for p in parts]), np.concatenate([p.responses for p in parts]),
                    np.vstack([p.descriptors for p in parts]), own.method, own.binary,
                    np.concatenate([p.sigmas() for p in parts]))
