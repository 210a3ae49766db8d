"""Reading text inputs: one-line errors that say why a file cannot be read."""

from __future__ import annotations

import os

import pytest

from seeknav.errors import BadInput, ConfigError
from seeknav.io.text import read_text


def test_reads_utf8_text(tmp_path):
    p = tmp_path / "a.txt"
    p.write_text("héllo\n", encoding="utf-8")
    assert read_text(p) == "héllo\n"


@pytest.mark.parametrize(
    ("make", "why"),
    [
        (lambda d: d / "missing.yaml", "no such file"),
        (lambda d: d, "a folder, not a file"),
        (lambda d: (d / "bin.log").write_bytes(b"\xff\xfe\x00bad") and d / "bin.log", "not a text file"),
    ],
)
def test_unreadable_inputs_name_the_file_and_the_reason(tmp_path, make, why):
    path = make(tmp_path)
    with pytest.raises(BadInput) as err:
        read_text(path)
    assert err.value.source == str(path)
    assert why in str(err.value) and "\n" not in str(err.value)


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads every file")
def test_a_file_without_read_permission(tmp_path):
    p = tmp_path / "secret.txt"
    p.write_text("x")
    p.chmod(0)
    with pytest.raises(BadInput, match="permission denied"):
        read_text(p)


def test_the_error_type_is_the_callers(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        read_text(tmp_path / "scene.yaml", error=ConfigError)
