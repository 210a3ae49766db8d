"""``surf``: a SURF-style detector and descriptor (SURF itself is not in the OpenCV wheels).

Detector (Fast-Hessian): the determinant of the Hessian, its second derivatives approximated by
box filters evaluated in constant time on an integral image, over octaves of growing filter
sizes (9, 15, 21, 27; then 15, 27, 39, 51; ...) sampled with a step that doubles per octave;
maxima over the 3x3x3 neighbourhood in (x, y, scale) above a threshold, refined by a quadratic
fit. Orientation: the dominant direction of Haar-wavelet responses (size 4s) in a disc of radius
6s, by a sliding pi/3 window. Descriptor: a 20s square window, oriented, split into 4x4
sub-regions of 5x5 samples each; each sub-region contributes the sums of dx, |dx|, dy, |dy| of
Haar responses (size 2s) weighted by a Gaussian of 3.3s: 64 values, normalized to unit length.
The hot loops are numba kernels (one core).

By default the image is pre-filtered (bilateral filter and contrast stretch), as the wheeled
robot study's second iteration did before its SURF recognition.

References
----------
H. Bay, A. Ess, T. Tuytelaars and L. Van Gool, "Speeded-up robust features (SURF)", CVIU
110(3), 2008.
C. Evans, "Notes on the OpenSURF library", University of Bristol, 2009.
"""

from __future__ import annotations

import math

import cv2
import numba
import numpy as np

from seeknav.errors import BadInput
from seeknav.geometry import wrap_angle
from seeknav.vision.features import Features, FeatureMethod, register_method
from seeknav.vision.image import as_float32
from seeknav.vision.prefilter import PrefilterOptions

__all__ = ["Surf"]


@numba.njit(cache=True, inline="always")
def _box(ii, r, c, h, w):  # pragma: no cover - compiled
    rows = ii.shape[0] - 1
    cols = ii.shape[1] - 1
    r0 = min(max(r, 0), rows)
    c0 = min(max(c, 0), cols)
    r1 = min(max(r + h, 0), rows)
    c1 = min(max(c + w, 0), cols)
    return ii[r1, c1] - ii[r0, c1] - ii[r1, c0] + ii[r0, c0]


@numba.njit(cache=True)
def _hessian_layers(ii, sizes, step):  # pragma: no cover - compiled
    """Determinant-of-Hessian responses of filters ``sizes`` on a grid of ``step`` pixels."""
    rows = ii.shape[0] - 1
    cols = ii.shape[1] - 1
    hr = rows // step
    hc = cols // step
    out = np.zeros((len(sizes), hr, hc))
    for k in range(len(sizes)):
        L = sizes[k]
        l = L // 3
        b = (L - 1) // 2
        inv = 1.0 / (L * L)
        for i in range(hr):
            r = i * step
            for j in range(hc):
                c = j * step
                dxx = _box(ii, r - l + 1, c - b, 2 * l - 1, L) - 3.0 * _box(ii, r - l + 1, c - l // 2, 2 * l - 1, l)
                dyy = _box(ii, r - b, c - l + 1, L, 2 * l - 1) - 3.0 * _box(ii, r - l // 2, c - l + 1, l, 2 * l - 1)
                dxy = (_box(ii, r - l, c + 1, l, l) + _box(ii, r + 1, c - l, l, l)
                       - _box(ii, r - l, c - l, l, l) - _box(ii, r + 1, c + 1, l, l))
                dxx *= inv
                dyy *= inv
                dxy *= inv
                out[k, i, j] = dxx * dyy - 0.81 * dxy * dxy
    return out


@numba.njit(cache=True)
def _extrema(det, sizes, step, threshold):  # pragma: no cover - compiled
    """3x3x3 maxima above ``threshold``, refined: rows of (x, y, scale, response)."""
    nl, hr, hc = det.shape
    res = []
    for k in range(1, nl - 1):
        border = (sizes[k + 1] + 1) // (2 * step) + 1
        for i in range(border, hr - border):
            for j in range(border, hc - border):
                v = det[k, i, j]
                if v <= threshold:
                    continue
                is_max = True
                for dk in range(-1, 2):
                    for di in range(-1, 2):
                        for dj in range(-1, 2):
                            if (dk != 0 or di != 0 or dj != 0) and det[k + dk, i + di, j + dj] >= v:
                                is_max = False
                if not is_max:
                    continue
                # quadratic fit in (x, y, s)
                dx = 0.5 * (det[k, i, j + 1] - det[k, i, j - 1])
                dy = 0.5 * (det[k, i + 1, j] - det[k, i - 1, j])
                ds = 0.5 * (det[k + 1, i, j] - det[k - 1, i, j])
                dxx = det[k, i, j + 1] + det[k, i, j - 1] - 2 * v
                dyy = det[k, i + 1, j] + det[k, i - 1, j] - 2 * v
                dss = det[k + 1, i, j] + det[k - 1, i, j] - 2 * v
                dxy = 0.25 * (det[k, i + 1, j + 1] - det[k, i + 1, j - 1] - det[k, i - 1, j + 1] + det[k, i - 1, j - 1])
                dxs = 0.25 * (det[k + 1, i, j + 1] - det[k + 1, i, j - 1] - det[k - 1, i, j + 1] + det[k - 1, i, j - 1])
                dys = 0.25 * (det[k + 1, i + 1, j] - det[k + 1, i - 1, j] - det[k - 1, i + 1, j] + det[k - 1, i - 1, j])
                H = np.array([[dxx, dxy, dxs], [dxy, dyy, dys], [dxs, dys, dss]])
                g = np.array([dx, dy, ds])
                if abs(np.linalg.det(H)) < 1e-30:
                    continue
                off = -np.linalg.solve(H, g)
                if abs(off[0]) >= 0.5 or abs(off[1]) >= 0.5 or abs(off[2]) >= 0.5:
                    continue
                size_step = sizes[k] - sizes[k - 1]
                x = (j + off[0]) * step
                y = (i + off[1]) * step
                scale = 0.1333 * (sizes[k] + off[2] * size_step)
                res.append((x, y, scale, v))
    out = np.zeros((len(res), 4))
    for n in range(len(res)):
        for m in range(4):
            out[n, m] = res[n][m]
    return out


@numba.njit(cache=True, inline="always")
def _haar_x(ii, r, c, s):  # pragma: no cover - compiled
    h = s // 2
    return _box(ii, r - h, c, s, h) - _box(ii, r - h, c - h, s, h)


@numba.njit(cache=True, inline="always")
def _haar_y(ii, r, c, s):  # pragma: no cover - compiled
    h = s // 2
    return _box(ii, r, c - h, h, s) - _box(ii, r - h, c - h, h, s)


@numba.njit(cache=True)
def _orient_and_describe(ii, kps, upright):  # pragma: no cover - compiled
    n = kps.shape[0]
    ori = np.zeros(n)
    desc = np.zeros((n, 64), np.float32)
    rx = np.zeros(109)
    ry = np.zeros(109)
    ra = np.zeros(109)
    for p in range(n):
        x = kps[p, 0]
        y = kps[p, 1]
        s = kps[p, 2]
        si = max(1, int(round(s)))
        theta = 0.0
        if not upright:
            cnt = 0
            for i in range(-6, 7):
                for j in range(-6, 7):
                    if i * i + j * j < 36:
                        g = math.exp(-(i * i + j * j) / (2.0 * 2.5 * 2.5))
                        r = int(round(y + j * s))
                        c = int(round(x + i * s))
                        ax = g * _haar_x(ii, r, c, 4 * si)
                        ay = g * _haar_y(ii, r, c, 4 * si)
                        rx[cnt] = ax
                        ry[cnt] = ay
                        ra[cnt] = math.atan2(ay, ax)
                        cnt += 1
            best = 0.0
            a1 = 0.0
            while a1 < 2.0 * math.pi:
                a2 = a1 + math.pi / 3.0
                sx = 0.0
                sy = 0.0
                for k in range(cnt):
                    a = ra[k]
                    if a < 0:
                        a += 2.0 * math.pi
                    if (a1 < a < a2) or (a2 > 2.0 * math.pi and a < a2 - 2.0 * math.pi):
                        sx += rx[k]
                        sy += ry[k]
                if sx * sx + sy * sy > best:
                    best = sx * sx + sy * sy
                    theta = math.atan2(sy, sx)
                a1 += 0.15
        ori[p] = theta
        co = math.cos(theta)
        sn = math.sin(theta)
        inv = 1.0 / (2.0 * (3.3 * s) ** 2)
        for k in range(20):
            u = (k - 9.5) * s
            for m in range(20):
                v = (m - 9.5) * s
                px = x + co * u - sn * v
                py = y + sn * u + co * v
                r = int(round(py))
                c = int(round(px))
                dx = _haar_x(ii, r, c, 2 * si)
                dy = _haar_y(ii, r, c, 2 * si)
                w = math.exp(-(u * u + v * v) * inv)
                tx = w * (co * dx + sn * dy)
                ty = w * (-sn * dx + co * dy)
                base = ((m // 5) * 4 + (k // 5)) * 4
                desc[p, base] += tx
                desc[p, base + 1] += abs(tx)
                desc[p, base + 2] += ty
                desc[p, base + 3] += abs(ty)
        norm = 0.0
        for q in range(64):
            norm += desc[p, q] * desc[p, q]
        if norm > 0:
            norm = math.sqrt(norm)
            for q in range(64):
                desc[p, q] /= norm
    return ori, desc


@register_method("surf")
class Surf(FeatureMethod):
    """SURF-style Fast-Hessian keypoints with the 64-D Haar-wavelet descriptor (Bay et al. 2008).

    Parameters
    ----------
    threshold
        Determinant-of-Hessian threshold on an image scaled to 0..1 (OpenSURF's 0.0004).
    octaves
        Number of octaves (each four filter sizes).
    initial_step
        Sampling step of the first octave, pixels (doubles per octave).
    upright
        Skip the orientation (U-SURF): faster, not rotation invariant.
    max_features
        Keep at most this many, strongest first (``None``: all).
    prefilter, prefilter_options
        Bilateral filter and contrast stretch first (on by default).
    """

    binary = False
    dimension = 64
    default_prefilter = True

    def __init__(self, *, threshold: float = 0.0004, octaves: int = 4, initial_step: int = 2, upright: bool = False,
                 max_features: int | None = None, prefilter: bool | None = None,
                 prefilter_options: PrefilterOptions | None = None) -> None:
        super().__init__(prefilter=prefilter, prefilter_options=prefilter_options)
        if not threshold > 0:
            raise BadInput(f"must be > 0, got {threshold}", field="threshold")
        if not 1 <= int(octaves) <= 6:
            raise BadInput(f"must be in 1..6, got {octaves}", field="octaves")
        if int(initial_step) < 1:
            raise BadInput(f"must be >= 1, got {initial_step}", field="initial_step")
        self.threshold = float(threshold)
        self.octaves = int(octaves)
        self.initial_step = int(initial_step)
        self.upright = bool(upright)
        self.max_features = None if max_features is None else int(max_features)
        self._options.update(threshold=self.threshold, octaves=self.octaves, initial_step=self.initial_step,
                             upright=self.upright, max_features=self.max_features)

    def _extract(self, image: np.ndarray) -> Features:
        img = as_float32(image)
        ii = cv2.integral(img, sdepth=cv2.CV_64F)
        found = []
        for o in range(self.octaves):
            increment = 6 * 2 ** o  # octave o: 9, 15, 21, 27; then 15, 27, 39, 51; 27, 51, 75, 99; ...
            first = 3 + 3 * 2 ** (o + 1)
            sizes = np.array([first + increment * i for i in range(4)], dtype=np.int64)
            step = self.initial_step * 2 ** o
            if img.shape[0] // step < 8 or img.shape[1] // step < 8 or sizes[-1] > min(img.shape):
                break
            det = _hessian_layers(ii, sizes, step)
            found.append(_extrema(det, sizes, step, self.threshold))
        kps = np.vstack(found) if found else np.zeros((0, 4))
        if self.max_features is not None and len(kps) > self.max_features:
            kps = kps[np.argsort(-kps[:, 3], kind="stable")[: self.max_features]]
        if len(kps) == 0:
            return Features.empty(64, method=self.name)
        ori, desc = _orient_and_describe(ii, np.ascontiguousarray(kps[:, :3]), self.upright)
        return Features(kps[:, :2], kps[:, 2], wrap_angle(ori), kps[:, 3], desc, self.name, False)
