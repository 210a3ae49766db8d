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


# ----------------------------------------------------------------- the reading layer
import bz2  # noqa: E402
import gzip  # noqa: E402
import lzma  # noqa: E402

from seeknav.io.text import numbered_lines, open_binary, open_text, read_bytes  # noqa: E402
from seeknav.limits import MAX_LINE_CHARS  # noqa: E402

_COMPRESS = {"plain": lambda b: b, "gzip": gzip.compress, "bz2": bz2.compress, "xz": lzma.compress}


@pytest.mark.parametrize("kind", sorted(_COMPRESS))
def test_every_compression_is_read_as_the_same_lines(tmp_path, kind):
    p = tmp_path / f"log.{kind}"
    p.write_bytes(_COMPRESS[kind]("one\ntwo\n\nthree".encode()))
    with open_text(p) as fh:
        got = list(numbered_lines(fh, source=p))
    assert got == [(1, "one\n"), (2, "two\n"), (3, "\n"), (4, "three")]
    assert read_text(p) == "one\ntwo\n\nthree"


@pytest.mark.parametrize("kind", ["gzip", "bz2", "xz"])
def test_a_line_longer_than_the_bound_is_refused_at_its_line(tmp_path, kind):
    p = tmp_path / "long.log"
    p.write_bytes(_COMPRESS[kind](b"short\n" + b"x" * (MAX_LINE_CHARS + 10) + b"\n"))
    with open_text(p) as fh, pytest.raises(BadInput) as err:
        list(numbered_lines(fh, source=p))
    assert err.value.line == 2 and "longer than" in str(err.value)


def test_a_small_line_bound_is_the_callers(tmp_path):
    p = tmp_path / "a.txt"
    p.write_text("abc\nabcdefgh\n")
    with open_text(p) as fh, pytest.raises(BadInput, match="longer than 5"):
        list(numbered_lines(fh, source=p, max_chars=5))


@pytest.mark.parametrize("kind", ["gzip", "bz2", "xz"])
def test_a_decompression_bomb_is_refused_when_it_passes_the_bound(tmp_path, kind, monkeypatch):
    import seeknav.io.text as text

    monkeypatch.setattr(text, "MIN_EXPANDED_BYTES", 1 << 16)
    p = tmp_path / "bomb.log"
    p.write_bytes(_COMPRESS[kind](b"0 1 2 3\n" * (1 << 16)))  # 512 KiB of lines, compresses > 100x
    with open_text(p) as fh, pytest.raises(BadInput, match="decompresses to more than"):
        for _ in numbered_lines(fh, source=p):
            pass


def test_a_truncated_stream_names_its_compression(tmp_path):
    p = tmp_path / "cut.log.xz"
    p.write_bytes(lzma.compress(b"line\n" * 1000)[:40])
    with open_text(p) as fh, pytest.raises(BadInput, match="xz stream is truncated"):
        list(numbered_lines(fh, source=p))


@pytest.mark.parametrize("kind", ["fifo", "device", "loop", "dangling", "socket"])
def test_only_regular_files_are_opened_and_nothing_blocks(tmp_path, kind):
    import socket

    p = tmp_path / "x"
    keep = None
    if kind == "fifo":
        os.mkfifo(p)  # opening it for reading would block until a writer comes
    elif kind == "device":
        p = "/dev/zero"
    elif kind == "loop":
        os.symlink(tmp_path / "y", p)
        os.symlink(p, tmp_path / "y")
    elif kind == "dangling":
        os.symlink(tmp_path / "nowhere", p)
    else:
        keep = socket.socket(socket.AF_UNIX)
        keep.bind(str(p))
    try:
        for read in (read_text, lambda q: read_bytes(q, max_bytes=10), open_binary):
            with pytest.raises(BadInput) as err:
                read(p)
            assert err.value.source == str(p)
            expected = {"fifo": "named pipe", "device": "character device", "loop": "symbolic link loop",
                        "dangling": "dangling link", "socket": "socket"}[kind]
            assert expected in str(err.value)
    finally:
        if keep is not None:
            keep.close()


def test_whole_reads_are_bounded_by_size_before_reading(tmp_path):
    p = tmp_path / "big.bin"
    with open(p, "wb") as fh:
        fh.truncate(1 << 40)  # a sparse terabyte: refused by its size, never read
    with pytest.raises(BadInput, match=f"{1 << 40} bytes, more than the 1000 read"):
        read_bytes(p, max_bytes=1000)
    with pytest.raises(BadInput, match="more than the"):
        read_text(p)
