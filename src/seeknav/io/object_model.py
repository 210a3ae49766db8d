"""Object model files: a ``.npz`` archive of arrays plus a JSON header, no pickle.

Arrays: ``points (N, 2)``, ``scales``, ``orientations``, ``responses``, ``descriptors (N, D)``,
``support (N,)``, ``outline (4, 2)``; ``meta`` holds a JSON string with ``format``
(``"seeknav-object-model"``), ``version``, ``method``, ``options``, ``binary``, ``size``,
``n_views`` and ``name``. Loading never unpickles (``allow_pickle=False``); a file that is not
such an archive, or whose arrays do not fit together, is a one-line :class:`BadInput`.
"""

from __future__ import annotations

import json
import math
import os
import tokenize
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from seeknav.errors import BadInput
from seeknav.io.atomic import atomic_path
from seeknav.io.text import open_binary
from seeknav.vision.features import Features
from seeknav.vision.recognition import ObjectModel

__all__ = ["FORMAT", "VERSION", "save_object_model", "load_object_model"]

FORMAT = "seeknav-object-model"
VERSION = 1
_ARRAYS = ("points", "scales", "orientations", "responses", "descriptors", "support", "outline")
_OPTIONAL_ARRAYS = ("position_sigmas",)  # a model trained with synthesized views


def save_object_model(path: str | Path, model: ObjectModel) -> Path:
    """Write ``model`` to ``path`` (``.npz``) atomically."""
    meta = {
        "format": FORMAT,
        "version": VERSION,
        "method": model.method,
        "options": model.options,
        "binary": model.features.binary,
        "size": list(model.size),
        "n_views": model.n_views,
        "name": model.name,
    }
    f = model.features
    target = Path(path)
    with atomic_path(target, suffix=".npz") as tmp:
        with open(tmp, "wb") as fh:
            extra = {} if f.position_sigmas is None else {"position_sigmas": f.position_sigmas}
            np.savez_compressed(fh, meta=np.array(json.dumps(meta)), points=f.points, scales=f.scales,
                                orientations=f.orientations, responses=f.responses, descriptors=f.descriptors,
                                support=model.support, outline=model.outline, **extra)
    return target


MAX_MODEL_BYTES = 256 << 20
"""Largest object model read (bytes of the file, and of its arrays once decompressed)."""


def _check_member_sizes(z: Any, source: Path) -> None:
    """Refuse an ``.npz`` whose members decompress to more than :data:`MAX_MODEL_BYTES`, or
    whose ``.npy`` header claims more bytes than its member holds, before any is read."""
    total = 0
    for info in z.zip.infolist():
        total += info.file_size
        if total > MAX_MODEL_BYTES:
            raise BadInput(f"its arrays decompress to more than {MAX_MODEL_BYTES} bytes", source=source)
        if not info.filename.endswith(".npy"):
            continue
        with z.zip.open(info) as member:
            fmt = np.lib.format
            try:
                version = fmt.read_magic(member)
            except ValueError:  # no .npy file: np.load hands it over as bytes
                continue
            read_header = fmt.read_array_header_1_0 if version == (1, 0) else fmt.read_array_header_2_0
            shape, _, dtype = read_header(member)
            claimed = math.prod(shape) * dtype.itemsize
            if claimed > info.file_size:
                raise BadInput(f"the header claims {claimed} bytes, the member holds {info.file_size}",
                               source=source, field=info.filename.removesuffix(".npy"))


def _read_arrays(fh: Any, p: Path) -> dict[str, Any]:
    """Every member of the ``.npz`` open in ``fh``, each checked by its header first."""
    try:
        with np.load(fh, allow_pickle=False) as z:
            _check_member_sizes(z, p)
            return {k: z[k] for k in z.files}
    except BadInput:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError, zlib.error,
            NotImplementedError, RuntimeError,  # these two: an unsupported or encrypted zip member
            tokenize.TokenError,  # an .npy header that is not a closed dict (numpy tokenizes it)
            SyntaxError,  # an .npy dtype such as "(1,f8" (numpy evaluates the shape in it)
            TypeError,  # an .npy header dict with a key that is not a string, or unhashable
            OverflowError,  # an .npy shape beyond a C long
            MemoryError) as exc:  # an .npy header asking for more memory than there is
        raise BadInput(f"not a readable object model ({exc.__class__.__name__})", source=p) from None


def load_object_model(path: str | Path) -> ObjectModel:
    """Read an object model written by :func:`save_object_model`.

    Raises
    ------
    BadInput
        Missing, truncated or corrupt file, a wrong format or version, or inconsistent arrays.
    """
    p = Path(path)
    with open_binary(p) as fh:
        size = os.fstat(fh.fileno()).st_size
        if size > MAX_MODEL_BYTES:
            raise BadInput(f"{size} bytes, more than the {MAX_MODEL_BYTES} read", source=p)
        arrays = _read_arrays(fh, p)
    for key, value in arrays.items():  # np.load hands a member that is no .npy file over as bytes
        if not isinstance(value, np.ndarray):
            raise BadInput("not a .npy array", source=p, field=key)
    if "meta" not in arrays:
        raise BadInput("not an object model: no meta header", source=p, field="meta")
    try:
        meta = json.loads(str(arrays["meta"]))
    except json.JSONDecodeError:
        raise BadInput("the meta header is not JSON", source=p, field="meta") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise BadInput(f"not a {FORMAT} file", source=p, field="meta.format")
    if meta.get("version") != VERSION:
        raise BadInput(f"unsupported version {meta.get('version')!r} (this seeknav reads {VERSION})",
                       source=p, field="meta.version")
    for key in _ARRAYS:
        if key not in arrays:
            raise BadInput("missing array", source=p, field=key)
    for key in (*_ARRAYS, *(k for k in _OPTIONAL_ARRAYS if k in arrays)):
        arr = arrays[key]
        if arr.dtype.kind not in "biuf" or not np.isfinite(arr).all():
            raise BadInput(f"must hold finite numbers (got {arr.dtype} values)", source=p, field=key)
    if np.any(arrays["support"] < 0) or np.any(arrays["support"] != np.round(arrays["support"])):
        raise BadInput("must hold counts (non-negative integers)", source=p, field="support")
    for key in ("method", "options", "binary", "size"):
        if key not in meta:
            raise BadInput("missing from the header", source=p, field=f"meta.{key}")
    try:
        feats = Features(arrays["points"], arrays["scales"], arrays["orientations"], arrays["responses"],
                         arrays["descriptors"], str(meta["method"]), bool(meta["binary"]),
                         arrays.get("position_sigmas"))
        size = tuple(int(v) for v in meta["size"])
        if len(size) != 2:
            raise BadInput("must be [width, height]", field="meta.size")
        return ObjectModel(str(meta["method"]), dict(meta["options"]), feats, arrays["support"], size,
                           arrays["outline"], int(meta.get("n_views", 1)), str(meta.get("name", "")))
    except BadInput as exc:
        raise BadInput(exc.message, source=p, field=exc.field) from None
    except (TypeError, ValueError) as exc:
        raise BadInput(f"inconsistent model: {exc}", source=p) from None
