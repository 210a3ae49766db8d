"""Local features and the registry of detector/descriptor methods, chosen by name.

A *method* turns a grey image into :class:`Features`: keypoints (position, scale, orientation,
response) and one descriptor per keypoint. Methods are small classes with keyword-only options,
registered under a name (``harris-sift``, ``sift``, ``surf``, ``orb``, ``akaze``) and made with
:func:`create_method`::

    method = create_method("harris-sift", sigma=3.0)
    feats = method.detect_and_describe(image)

Conventions: pixel ``(x, y)`` with x to the right and y down, the centre of the top-left pixel at
``(0, 0)``; ``scale`` in pixels (the method's characteristic scale of the keypoint);
``orientation`` in radians, the direction ``atan2(dy, dx)`` of the keypoint's dominant gradient
in image coordinates. Float descriptors are unit length (``float32``); binary descriptors are
packed bits (``uint8``) compared by Hamming distance.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, ClassVar

import numpy as np
from numpy.typing import NDArray

from seeknav.errors import BadInput
from seeknav.vision.image import check_gray
from seeknav.vision.prefilter import PrefilterOptions, prefilter

__all__ = [
    "Features",
    "FeatureMethod",
    "register_method",
    "create_method",
    "method_names",
    "normalize_rows",
]


def normalize_rows(descriptors: NDArray[np.floating]) -> NDArray[np.float32]:
    """Scale each row to unit Euclidean length (all-zero rows stay zero), as ``float32``."""
    d = np.asarray(descriptors, dtype=np.float32)
    if d.ndim != 2:
        raise BadInput(f"descriptors must have shape (N, D), got {d.shape}", field="descriptors")
    norms = np.linalg.norm(d, axis=1, keepdims=True)
    return np.divide(d, norms, out=np.zeros_like(d), where=norms > 0)


@dataclass(frozen=True, eq=False)
class Features:
    """Keypoints and their descriptors, one row each.

    Attributes
    ----------
    points : ndarray, shape (N, 2), float64
        ``(x, y)`` pixel positions.
    scales : ndarray, shape (N,), float64
        Characteristic scale of each keypoint, pixels.
    orientations : ndarray, shape (N,), float64
        Dominant orientation, radians in ``[-pi, pi)``.
    responses : ndarray, shape (N,), float64
        Detector response (larger is stronger; comparable within one method only).
    descriptors : ndarray, shape (N, D)
        ``float32`` unit-length rows, or ``uint8`` packed bits when ``binary``.
    method : str
        Name of the method that made them.
    binary : bool
        Whether descriptors are packed binary strings (Hamming distance).
    position_sigmas : ndarray, shape (N,), float64, or None
        Relative positional uncertainty of each keypoint: 1 for one found in the image itself,
        more for one found in a synthesized view and mapped back
        (:func:`seeknav.vision.affine_views.synthesized_features`); ``None``: all 1. A
        homography fit weights its correspondences by them (:func:`seeknav.vision.pair.fit_pair`).
    """

    points: NDArray[np.float64]
    scales: NDArray[np.float64]
    orientations: NDArray[np.float64]
    responses: NDArray[np.float64]
    descriptors: np.ndarray
    method: str = ""
    binary: bool = False
    position_sigmas: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        n = len(self.points)
        pts = np.asarray(self.points, dtype=np.float64).reshape(n, 2)
        object.__setattr__(self, "points", pts)
        for name in ("scales", "orientations", "responses"):
            arr = np.asarray(getattr(self, name), dtype=np.float64).reshape(-1)
            if arr.shape != (n,):
                raise BadInput(f"has {arr.shape[0]} values for {n} keypoints", field=name)
            object.__setattr__(self, name, arr)
        desc = np.asarray(self.descriptors)
        if desc.ndim != 2 or desc.shape[0] != n:
            raise BadInput(f"must have shape (N={n}, D), got {desc.shape}", field="descriptors")
        dtype = np.uint8 if self.binary else np.float32
        object.__setattr__(self, "descriptors", np.ascontiguousarray(desc, dtype=dtype))
        if self.position_sigmas is not None:
            sig = np.asarray(self.position_sigmas, dtype=np.float64).reshape(-1)
            if sig.shape != (n,) or not (np.isfinite(sig) & (sig > 0)).all():
                raise BadInput(f"needs {n} positive values, got {sig.shape[0]}", field="position_sigmas")
            object.__setattr__(self, "position_sigmas", sig)

    def sigmas(self) -> NDArray[np.float64]:
        """:attr:`position_sigmas`, ones where there are none."""
        return np.ones(len(self)) if self.position_sigmas is None else self.position_sigmas

    def __len__(self) -> int:
        return len(self.points)

    @property
    def dimension(self) -> int:
        """Descriptor length (bytes for binary descriptors)."""
        return int(self.descriptors.shape[1])

    def subset(self, index: NDArray[np.integer] | NDArray[np.bool_]) -> "Features":
        """The features selected by an index or a boolean mask, in that order."""
        return Features(self.points[index], self.scales[index], self.orientations[index],
                        self.responses[index], self.descriptors[index], self.method, self.binary,
                        None if self.position_sigmas is None else self.position_sigmas[index])

    @classmethod
    def empty(cls, dimension: int, *, method: str = "", binary: bool = False) -> "Features":
        """No features, with descriptors of the given length."""
        z = np.zeros(0)
        return cls(np.zeros((0, 2)), z, z, z, np.zeros((0, dimension), np.uint8 if binary else np.float32),
                   method, binary)


class FeatureMethod:
    """Base class of the detector/descriptor methods.

    Subclasses set ``name``, ``binary`` and ``dimension`` and implement :meth:`_extract` on a
    checked (and, if asked, pre-filtered) image. Options are keyword-only and fixed at
    construction; :meth:`options` returns them for saving next to a model.

    Parameters
    ----------
    prefilter
        Run :func:`seeknav.vision.prefilter.prefilter` (bilateral filter and contrast stretch)
        on the image first. Each method has its own default.
    prefilter_options
        Options of the pre-filter.
    """

    name: ClassVar[str] = ""
    binary: ClassVar[bool] = False
    dimension: ClassVar[int] = 0
    default_prefilter: ClassVar[bool] = False

    def __init__(self, *, prefilter: bool | None = None, prefilter_options: PrefilterOptions | None = None) -> None:
        self.prefilter = self.default_prefilter if prefilter is None else bool(prefilter)
        self.prefilter_options = prefilter_options or PrefilterOptions()
        self._options: dict[str, Any] = {"prefilter": self.prefilter}

    def options(self) -> dict[str, Any]:
        """The options this method was made with (JSON-friendly), for :func:`create_method`."""
        return dict(self._options)

    def detect_and_describe(self, image: np.ndarray) -> Features:
        """Detect keypoints in a grey image and describe them.

        Parameters
        ----------
        image
            ``(rows, cols)`` ``uint8`` or ``float32`` (0..1) grey image; it is not changed.

        Returns
        -------
        Features
            Possibly empty (a flat image has none).

        Raises
        ------
        BadInput
            Colour, empty, tiny, wrong dtype or non-finite image.
        """
        img = check_gray(image)
        if self.prefilter:
            img = prefilter(img, options=self.prefilter_options)
        return self._extract(img)

    __call__ = detect_and_describe

    def _extract(self, image: np.ndarray) -> Features:  # pragma: no cover - abstract
        raise NotImplementedError

    def __repr__(self) -> str:
        opts = ", ".join(f"{k}={v!r}" for k, v in self._options.items())
        return f"{type(self).__name__}({opts})"


_REGISTRY: dict[str, Callable[..., FeatureMethod]] = {}


def register_method(name: str) -> Callable[[type[FeatureMethod]], type[FeatureMethod]]:
    """Class decorator: register a :class:`FeatureMethod` subclass under ``name``."""

    def deco(cls: type[FeatureMethod]) -> type[FeatureMethod]:
        if name in _REGISTRY:
            raise ValueError(f"feature method {name!r} is already registered")
        cls.name = name
        _REGISTRY[name] = cls
        return cls

    return deco


def _load_builtins() -> None:
    # importing the modules registers their methods
    from seeknav.vision import harris_sift, opencv_methods, surf  # noqa: F401


def method_names() -> list[str]:
    """Names of the registered methods, sorted."""
    _load_builtins()
    return sorted(_REGISTRY)


def create_method(name: str, **options: Any) -> FeatureMethod:
    """Make the method registered under ``name`` with keyword ``options``.

    Raises
    ------
    BadInput
        Unknown name, or an option the method does not take.
    """
    _load_builtins()
    try:
        cls = _REGISTRY[name]
    except KeyError:
        raise BadInput(f"unknown feature method {name!r}; choose from {', '.join(sorted(_REGISTRY))}",
                       field="method") from None
    try:
        return cls(**options)
    except TypeError as exc:
        raise BadInput(f"bad options for {name}: {exc}", field="method options") from None
