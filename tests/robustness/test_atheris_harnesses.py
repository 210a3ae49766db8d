"""The atheris harnesses in ``fuzz/`` replayed on their seed corpora (so they don't rot).

Each ``fuzz/fuzz_<parser>.py`` is imported as a plain module (not instrumented; atheris is only
needed to fuzz, ``pip install -e '.[fuzz]'`` and ``python fuzz/run.py``), its ``seeds()`` are
built, and ``TestOneInput`` is run on each seed and on a few cut and flipped variants of it: each
must load or raise the documented error with a one-line message naming the file. The seeds made
by seeknav's writers must load (the harness would otherwise fuzz only error paths).
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import pytest

FUZZ_DIR = Path(__file__).resolve().parents[2] / "fuzz"
HARNESSES = sorted(p.stem for p in FUZZ_DIR.glob("fuzz_*.py"))


@pytest.fixture(scope="module")
def common():
    sys.path.insert(0, str(FUZZ_DIR))
    try:
        yield importlib.import_module("_common")
    finally:
        sys.path.remove(str(FUZZ_DIR))


def variants(data: bytes) -> list[bytes]:
    out = [data]
    for n in (len(data) // 3, len(data) // 2, len(data) - 1):
        if 0 <= n < len(data):
            out.append(data[:n])
    for at in (len(data) // 4, len(data) // 2, 3 * len(data) // 4):
        if at < len(data):
            out.append(data[:at] + bytes([data[at] ^ 0x5A]) + data[at + 1 :])
    return out


def test_every_parser_has_a_harness():
    assert len(HARNESSES) >= 12, HARNESSES


@pytest.mark.parametrize("name", HARNESSES)
def test_harness_replays_its_seeds(common, name):
    module = importlib.import_module(name)
    assert isinstance(getattr(module, "PARSER", None), str), f"{name} says not what it fuzzes (PARSER)"
    seeds = module.seeds()
    assert seeds, f"{name} has no seeds"
    common.OUTCOMES.clear()
    for key, data in seeds.items():
        assert isinstance(data, bytes), key
        for variant in variants(data):
            module.TestOneInput(variant)  # raises on anything but a documented error
    assert common.OUTCOMES["loaded"] > 0, f"{name}: no seed loaded ({dict(common.OUTCOMES)})"
