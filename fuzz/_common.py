"""Shared pieces of the atheris harnesses in this folder (issue 11, item 1).

Each ``fuzz_<parser>.py`` defines

* ``TestOneInput(data: bytes)``: feeds the bytes to one parser; the documented errors
  (:class:`~seeknav.errors.BadInput` and its subclasses, :class:`~seeknav.drivers.errors.ScipError`
  for SCIP frames) are fine as long as their message is one line naming the file; anything else
  propagates and atheris reports it as a crash;
* ``seeds() -> dict[str, bytes]``: a small seed corpus, made by seeknav's own writers and, where
  the shared data folder is present, from the first lines of real files (built at run time, never
  committed).

Run one harness as ``python fuzz/fuzz_carmen.py [libFuzzer flags] CORPUS_DIR...``, or all of them
with ``python fuzz/run.py``. Imported as a module (by ``run.py`` to write the seeds, or by the
pytest that replays the seeds) a harness is not instrumented and does not need atheris.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import shutil
import sys
import tempfile
from collections import Counter
from collections.abc import Callable
from pathlib import Path

FUZZ_DIR = Path(__file__).resolve().parent
REPO = FUZZ_DIR.parent
SEEKNAV_SRC = REPO / "src" / "seeknav"

# the harnesses import seeknav from the working tree even without an editable install
if str(REPO / "src") not in sys.path:
    sys.path.insert(0, str(REPO / "src"))


def numba_modules() -> list[str]:
    """seeknav modules that use numba: atheris instruments pure Python only, and a jitted
    function's bytecode must stay as numba expects it, so these are left alone."""
    names = []
    for path in SEEKNAV_SRC.rglob("*.py"):
        text = path.read_text(encoding="utf-8", errors="replace")
        if "numba" in text or "njit" in text:
            rel = path.relative_to(SEEKNAV_SRC.parent).with_suffix("")
            parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
            names.append(".".join(parts))
    return sorted(names)


def instrumented(module_name: str):
    """A context for the harness's seeknav imports: atheris' import hook (seeknav only, less the
    numba modules) when the harness runs as the fuzzer (``__main__``), else nothing."""
    if module_name != "__main__":
        return contextlib.nullcontext()
    import atheris

    return atheris.instrument_imports(include=["seeknav"], exclude=numba_modules())


_SCRATCH: Path | None = None

OUTCOMES: Counter = Counter()
"""What :func:`expect` saw in this process: ``"loaded"`` or the error's class name, counted."""


def scratch() -> Path:
    """A folder for the files a harness writes, one per input. ``run.py`` passes one in
    ``SEEKNAV_FUZZ_SCRATCH`` (and removes it: libFuzzer leaves without Python's atexit);
    otherwise a temporary folder, in memory where /dev/shm exists."""
    global _SCRATCH
    if _SCRATCH is None:
        given = os.environ.get("SEEKNAV_FUZZ_SCRATCH")
        if given:
            _SCRATCH = Path(given)
            _SCRATCH.mkdir(parents=True, exist_ok=True)
        else:
            base = "/dev/shm" if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK) else None
            _SCRATCH = Path(tempfile.mkdtemp(prefix="seeknav-fuzz-", dir=base))
            atexit.register(shutil.rmtree, _SCRATCH, ignore_errors=True)
    return _SCRATCH


def read_all(records) -> int:
    """Read a log to its end (a parser's errors come while iterating); the record count."""
    return sum(1 for _ in records)


def put(name: str, data: bytes) -> Path:
    """Write ``data`` to ``name`` in the scratch folder (replacing what an earlier input left)."""
    path = scratch() / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    return path


def split(data: bytes) -> tuple[bytes, bytes]:
    """Two files from one input: a 2-byte little-endian length, the first file, the second."""
    if len(data) < 2:
        return data, b""
    n = data[0] | data[1] << 8
    return data[2 : 2 + n], data[2 + n :]


def join(first: bytes, second: bytes) -> bytes:
    """The inverse of :func:`split` (for seeds); ``first`` is cut at 65535 bytes."""
    first = first[:0xFFFF]
    return bytes([len(first) & 0xFF, len(first) >> 8]) + first + second


def expect(load: Callable[[], object], errors: tuple[type[BaseException], ...] | None = None,
           source: str | os.PathLike[str] | None = None) -> str:
    """Run ``load()``. It may return, or raise one of ``errors`` (default: ``BadInput``) whose
    message is one line and names ``source``; anything else propagates, so the fuzzer stops on it.
    Returns ``"loaded"`` or the error's class name."""
    from seeknav.errors import BadInput

    errors = errors or (BadInput,)
    try:
        load()
    except errors as exc:
        text = exc.one_line() if isinstance(exc, BadInput) else str(exc)
        if len(text.splitlines()) > 1:
            raise AssertionError(f"{type(exc).__name__} message is not one line: {text!r}") from exc
        if source is not None and isinstance(exc, BadInput) and str(source) not in text:
            raise AssertionError(f"{type(exc).__name__} message does not name {source}: {text!r}") from exc
        OUTCOMES[type(exc).__name__] += 1
        return type(exc).__name__
    OUTCOMES["loaded"] += 1
    return "loaded"


def data_dir() -> Path | None:
    """The shared data folder (``SEEKNAV_DATA``, or ``../shared/data``), or None."""
    from seeknav.data import data_root

    return data_root()


def head_lines(path: Path, n: int, *, keep: Callable[[str], bool] = lambda line: True) -> bytes:
    """The first ``n`` lines of a text file (gzip or plain) that ``keep`` accepts."""
    import gzip

    opener = gzip.open if path.suffix == ".gz" else open
    out: list[str] = []
    with opener(path, "rt", encoding="utf-8", errors="replace") as fh:
        for line in fh:
            if keep(line):
                out.append(line)
                if len(out) == n:
                    break
    return "".join(out).encode()


def main(test_one_input: Callable[[bytes], None]) -> None:
    """Run the harness under atheris/libFuzzer with the command line's flags and corpus folders."""
    import atheris

    atheris.Setup(sys.argv, test_one_input)
    atheris.Fuzz()
