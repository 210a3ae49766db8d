"""Regression tests for what the atheris harnesses in ``fuzz/`` found (issue 11, item 1).

Each input is the fuzzer's (or, for the MemoryError, written by hand while fixing the
TokenError next to it); none comes from the shared data.
"""

from __future__ import annotations

import io
import zipfile

import numpy as np
import pytest

from seeknav.drivers import scip
from seeknav.drivers.errors import MalformedResponse
from seeknav.errors import BadInput
from seeknav.io.object_model import load_object_model


def test_a_scip_echo_with_a_control_character_gives_a_one_line_error():
    """fuzz_scip: an echo starting with a form feed made ``MalformedResponse('\\x0c\\x00 data
    response without a time-stamp')``, two lines for ``str.splitlines``. The command symbol of
    an unprintable echo now shows its bytes as ``?``."""
    response = scip.parse_response(b"\x0c\x00\x00\x00\x00\x00\x00\x00\n00P")
    assert response.command == "??"
    with pytest.raises(MalformedResponse) as info:
        scip.decode_distance(response, encoding=3)
    assert len(str(info.value).splitlines()) == 1
    assert scip.parse_response(b"GD0044072501\n00P").command == "GD"  # printable echoes unchanged


def _npz_with_member(name: str, data: bytes) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr(name, data)
    return buf.getvalue()


def test_an_object_model_whose_npy_header_is_not_closed_is_bad_input(tmp_path):
    """fuzz_object_model: an ``.npy`` header cut inside its dict made numpy's header tokenizer
    raise ``tokenize.TokenError`` out of ``load_object_model``."""
    header = (b"\x93NUMPY\x01\x00~\x00{'descr': '<f8', 'fortran_order': False, 'shape': (8,), }"
              + b" " * 22 + b"\x02\x05\x93NUMPY\x01\x00~\x00" + b" " * 34 + b"{ ")
    path = tmp_path / "model.npz"
    path.write_bytes(_npz_with_member("points.npy", header))
    with pytest.raises(BadInput) as info:
        load_object_model(path)
    assert "TokenError" in info.value.one_line() and str(path) in info.value.one_line()


def _npy(header: str, body: bytes = b"\0" * 64) -> bytes:
    """An .npy (version 1.0) member with the header dict text ``header`` as written, padded."""
    text = header.encode()
    text += b" " * ((64 - (10 + len(text) + 1) % 64) % 64) + b"\n"
    return b"\x93NUMPY\x01\x00" + len(text).to_bytes(2, "little") + text + body


@pytest.mark.parametrize("header, numpy_raises", [
    # 146 TiB: numpy allocates the array before it reads the data
    ("{'descr': '<f8', 'fortran_order': False, 'shape': (10000000000000, 2), }", "MemoryError"),
    # fuzz_object_model: numpy.dtype evaluates the sub-array shape of a comma string
    ("{'descr': '(1,f8', 'fortran_order': False, 'shape': (2,), }", "SyntaxError"),
    # fuzz_object_model: numpy sorts the header's keys to complain about them
    ("{'descr': '<f8', 'fortran_order': False, b'shape': (7,), }", "TypeError"),
    ("{'descr': '<f8', [1]: 2, 'shape': (1,), }", "TypeError"),
    ("{'descr': '<f8', 'fortran_order': False, 'shape': (1000000000000000000000000000000,), }", "OverflowError"),
])
def test_an_object_model_whose_npy_header_numpy_cannot_read_is_bad_input(tmp_path, header, numpy_raises):
    """numpy's .npy header reader raises more than ValueError on a broken header; each is BadInput."""
    data = _npz_with_member("points.npy", _npy(header))
    with pytest.raises(Exception) as raw, np.load(io.BytesIO(data), allow_pickle=False) as z:
        z["points"]  # what numpy itself does with the member
    assert type(raw.value).__name__ == numpy_raises
    path = tmp_path / "model.npz"
    path.write_bytes(data)
    with pytest.raises(BadInput) as info:
        load_object_model(path)
    # a shape beyond the member's bytes is refused on its header, before numpy allocates it
    needle = "the header claims" if numpy_raises in ("MemoryError", "OverflowError") else numpy_raises
    assert needle in info.value.one_line() and str(path) in info.value.one_line()


def test_an_object_model_member_that_is_no_npy_file_is_bad_input(tmp_path):
    """fuzz_object_model: a member whose magic is not ``\\x93NUMPY`` comes out of ``np.load`` as
    ``bytes``, and ``load_object_model`` failed on it with ``AttributeError: 'bytes' object has no
    attribute 'dtype'``."""
    path = tmp_path / "model.npz"
    path.write_bytes(_npz_with_member("points.npy", b"\x93NUMpY\x01\x00~\x00{'descr': '<f8'"))
    with pytest.raises(BadInput) as info:
        load_object_model(path)
    assert info.value.field == "points" and str(path) in info.value.one_line()

