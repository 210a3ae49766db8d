"""Property and fuzz tests of every parser and loader (issue 11, item 1).

Each fuzzer feeds a parser malformed input: random bytes, empty files, valid files cut short,
valid files with one field mutated (NaN, inf, negative, huge, wrong type, missing), wrong line
or token counts. The property: the input either loads, or raises the parser's documented
error (:class:`~seeknav.errors.BadInput` and its subclasses; the SCIP decoder's
:class:`~seeknav.drivers.errors.ScipError`), whose message is one line naming the file. No
other exception, and no hang (hypothesis' deadline; inputs are kept small).

The valid seeds are written by seeknav's own writers, so the fuzzers run without the shared
data folder; the ``*_real_seed`` fuzzers start from the first lines of the shared logs.

Set ``SEEKNAV_FUZZ_REPORT=FILE`` to write how many inputs each fuzzer tried and what became
of them (the README's "Robustness" table is made from it).
"""

from __future__ import annotations

import gzip
import io
import json
import math
import os
import shutil
import zipfile
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from seeknav.drivers import scip
from seeknav.drivers.errors import ScipError
from seeknav.errors import BadInput, ConfigError
from seeknav.geometry import Pose2
from seeknav.robot import Odometry
from seeknav.sensors.laser import HOKUYO_URG04LX


def _fuzz_harness(name: str):
    """An atheris harness of ``fuzz/`` as a plain module (atheris is not needed to import it):
    the hypothesis fuzzers start from the same seed files the coverage-guided ones do."""
    import importlib
    import sys

    folder = str(Path(__file__).resolve().parents[2] / "fuzz")
    sys.path.insert(0, folder)
    try:
        return importlib.import_module(name)
    finally:
        sys.path.remove(folder)

# SEEKNAV_FUZZ_EXAMPLES=N: a deeper, randomized local run (N inputs per fuzzer and new ones each run)
DEEP = int(os.environ.get("SEEKNAV_FUZZ_EXAMPLES", "0"))
EXAMPLES = DEEP or 200
FUZZ = settings(max_examples=EXAMPLES, deadline=10_000, derandomize=not DEEP,  # deadline: no hang
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.function_scoped_fixture])

# ------------------------------------------------------------------------------------ bookkeeping
TRIED: dict[str, Counter] = defaultdict(Counter)


@pytest.fixture(scope="module", autouse=True)
def _fuzz_report():
    yield
    target = os.environ.get("SEEKNAV_FUZZ_REPORT")
    if target:
        Path(target).write_text(json.dumps({k: dict(v) for k, v in sorted(TRIED.items())}, indent=2) + "\n")


def outcome(name: str, load, *, errors: tuple[type[BaseException], ...] = (BadInput,), source=None) -> str:
    """Run ``load()``; it must return or raise one of ``errors`` with a one-line message
    naming ``source``. Any other exception fails the test. Returns what happened."""
    try:
        load()
    except errors as exc:
        text = exc.one_line() if isinstance(exc, BadInput) else str(exc)
        assert len(text.splitlines()) == 1, text
        if source is not None and isinstance(exc, BadInput):
            assert exc.source is not None and str(source) in text, text
        TRIED[name][type(exc).__name__] += 1
        return type(exc).__name__
    TRIED[name]["loaded"] += 1
    return "loaded"


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


# ------------------------------------------------------------------------------------ mutations
NASTY_NUMBERS = ["nan", "NaN", "inf", "-inf", "-1", "-0.5", "1e308", "1e999", "-1e999", "0", "",
                 "abc", "1,5", "0x10", "1e", "--1", "\x00", "9" * 400, "True", "[]"]
nasty_token = st.one_of(st.sampled_from(NASTY_NUMBERS),
                        st.text(st.characters(blacklist_categories=("Cs",)), max_size=6))


@st.composite
def mutated_lines(draw, text: str) -> str:
    """``text`` (whitespace-separated tokens per line) with one mutation."""
    lines = text.splitlines()
    kind = draw(st.sampled_from(["token", "delete", "insert", "truncate", "drop_line", "dup_line", "swap"]))
    i = draw(st.integers(0, len(lines) - 1))
    tokens = lines[i].split()
    if kind == "token" and tokens:
        j = draw(st.integers(0, len(tokens) - 1))
        tokens[j] = draw(nasty_token)
        lines[i] = " ".join(tokens)
    elif kind == "delete" and tokens:
        j = draw(st.integers(0, len(tokens) - 1))
        del tokens[j]
        lines[i] = " ".join(tokens)
    elif kind == "insert":
        j = draw(st.integers(0, len(tokens)))
        tokens.insert(j, draw(nasty_token))
        lines[i] = " ".join(tokens)
    elif kind == "truncate":
        cut = draw(st.integers(0, len(text)))
        return text[:cut]
    elif kind == "drop_line":
        del lines[i]
    elif kind == "dup_line":
        lines.insert(i, lines[i])
    elif kind == "swap" and len(lines) > 1:
        k = draw(st.integers(0, len(lines) - 1))
        lines[i], lines[k] = lines[k], lines[i]
    return "\n".join(lines) + "\n"


def file_bytes(valid: bytes | str):
    """Bytes for a file: empty, random, the valid file cut short, or with a byte flipped."""
    data = valid.encode() if isinstance(valid, str) else valid
    return st.one_of(
        st.just(b""),
        st.binary(max_size=512),
        st.integers(0, len(data)).map(lambda n: data[:n]),
        st.tuples(st.integers(0, max(len(data) - 1, 0)), st.integers(0, 255)).map(
            lambda t: data[: t[0]] + bytes([t[1]]) + data[t[0] + 1 :]),
    )


def write(path: Path, data: bytes | str) -> Path:
    path.write_bytes(data.encode("utf-8", "surrogatepass") if isinstance(data, str) else data)
    return path


# ------------------------------------------------------------------------------------ scenarios
from seeknav.sim.scenario import parse_scenario, scenario_path  # noqa: E402

SCENARIO_TEXT = scenario_path("lab-five-goals").read_text()
SCENARIO_DATA = yaml.safe_load(SCENARIO_TEXT)
YAML_NASTY = [float("nan"), float("inf"), -1.0, -1e9, 1e300, 0, "x", "", None, True, [], {}, [1, "a"],
              {"x": 1}, [1.0, float("nan")], 10**30]


def _leaf_paths(data, prefix=()):
    if isinstance(data, dict):
        for k, v in data.items():
            yield prefix + (k,)
            yield from _leaf_paths(v, prefix + (k,))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            yield prefix + (i,)
            yield from _leaf_paths(v, prefix + (i,))


SCENARIO_PATHS = list(_leaf_paths(SCENARIO_DATA))


@st.composite
def mutated_scenario(draw) -> str:
    import copy

    data = copy.deepcopy(SCENARIO_DATA)
    path = draw(st.sampled_from(SCENARIO_PATHS))
    parent = data
    for key in path[:-1]:
        parent = parent[key]
    if draw(st.booleans()) and isinstance(parent, dict):
        del parent[path[-1]]
    else:
        parent[path[-1]] = draw(st.sampled_from(YAML_NASTY))
    return yaml.safe_dump(data, sort_keys=False)


scenario_texts = st.one_of(
    mutated_scenario(),
    st.integers(0, len(SCENARIO_TEXT)).map(lambda n: SCENARIO_TEXT[:n]),
    st.text(max_size=200),
    st.text(st.sampled_from("[]{}:-,&*!|>'\"#?\n ab1."), max_size=80),
    st.sampled_from(["name: !!int x\n", "a: &a [*a]\n", "[" * 3000, "name: 2001-02-30\n", "? [1]\n: 2\n",
                     "name: !!binary '%%%'\n", "name: !custom x\n", "- 1\n"]),
)


@FUZZ
@given(text=scenario_texts)
def test_fuzz_scenario_yaml(text):
    outcome("scenario YAML (parse_scenario)", lambda: parse_scenario(text, source="fuzz.yaml"),
            errors=(ConfigError,), source="fuzz.yaml")


@settings(FUZZ, max_examples=DEEP or 50)
@given(path=st.sampled_from([p for p in SCENARIO_PATHS if isinstance(p[-1], str)]))
def test_a_missing_or_nan_scenario_field_names_its_field(path):
    """Setting any number of the scenario to NaN is rejected, and the message names that field."""
    import copy

    data = copy.deepcopy(SCENARIO_DATA)
    parent = data
    for key in path[:-1]:
        parent = parent[key]
    value = parent[path[-1]]
    assume(isinstance(value, (int, float)) and not isinstance(value, bool) and path[-1] != "seed")
    parent[path[-1]] = float("nan")
    with pytest.raises(ConfigError) as info:
        parse_scenario(yaml.safe_dump(data, sort_keys=False), source="s.yaml")
    field = "".join(f"[{k}]" if isinstance(k, int) else f".{k}" for k in path).lstrip(".")
    assert info.value.field == field and info.value.line is not None
    TRIED["scenario YAML (NaN field named)"]["ConfigError"] += 1


# ------------------------------------------------------------------------------------ CARMEN
from seeknav.io.carmen import read_carmen  # noqa: E402
from seeknav.io.laserlog import read_laser_log  # noqa: E402


CARMEN = _fuzz_harness("fuzz_carmen").carmen_text()


_read_all = _fuzz_harness("_common").read_all


@FUZZ
@given(text=mutated_lines(CARMEN))
def test_fuzz_carmen_mutated_fields(work, text):
    path = write(work / "fuzz.log", text)
    outcome("CARMEN (read_carmen)", lambda: _read_all(read_carmen(path)), source=path)
    # skipping never raises for a line-level error, and accounts for every line it left out
    log = read_carmen(path, on_error="skip")
    outcome("CARMEN (read_carmen, skip)", lambda: _read_all(log), source=path)


@FUZZ
@given(data=file_bytes(CARMEN), gz=st.booleans())
def test_fuzz_carmen_bytes(work, data, gz):
    if gz:  # a gzip stream of the bytes, possibly cut short
        data = gzip.compress(data)[: max(1, len(data) // 2 + 10)]
    path = write(work / "bytes.log", data)
    outcome("CARMEN/Mines/bag detection (read_laser_log, bytes)", lambda: _read_all(read_laser_log(path)),
            source=path)


@settings(FUZZ, max_examples=DEEP or 100)
@given(beam=st.integers(0, 179), bad=st.sampled_from(["nan", "-0.5", "-1e9", "x"]))
def test_a_bad_range_is_named_by_line_and_beam(work, beam, bad):
    lines = CARMEN.splitlines()
    k = next(i for i, line in enumerate(lines) if line.startswith("FLASER"))
    tokens = lines[k].split()
    tokens[2 + beam] = bad
    lines[k] = " ".join(tokens)
    path = write(work / "bad-range.log", "\n".join(lines) + "\n")
    with pytest.raises(BadInput) as info:
        _read_all(read_carmen(path))
    assert info.value.line == k + 1 and info.value.field == f"ranges[{beam}]"
    TRIED["CARMEN (bad range named)"]["BadInput"] += 1


def _head(path: Path, n: int) -> str:
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt") as fh:
        return "".join(next(fh) for _ in range(n))


@pytest.fixture(scope="module")
def intel_head(data_dir) -> str:
    """The PARAM lines and the first three FLASER lines of the Intel log, each with the ODOM before it."""
    kept, last_odom = [], None
    with gzip.open(data_dir / "laser" / "radish_corrected" / "intel-corrected.log.gz", "rt") as fh:
        for line in fh:
            kind = line.split(" ", 1)[0]
            if kind == "PARAM":
                kept.append(line)
            elif kind == "ODOM":
                last_odom = line
            elif kind == "FLASER":
                kept += [last_odom] if last_odom else []
                kept.append(line)
                if sum(k.startswith("FLASER") for k in kept) == 3:
                    break
    return "".join(kept)


@settings(FUZZ, max_examples=DEEP or 100)
@given(data=st.data())
def test_fuzz_carmen_real_seed(work, intel_head, data):
    text = data.draw(mutated_lines(intel_head))
    path = write(work / "intel.log", text)
    outcome("CARMEN (real seed: intel)", lambda: _read_all(read_laser_log(path)), source=path)


# ------------------------------------------------------------------------------------ Mines
from seeknav.io.mines import read_mines  # noqa: E402


MINES = _fuzz_harness("fuzz_mines").mines_text()


@FUZZ
@given(text=mutated_lines(MINES))
def test_fuzz_mines_mutated_fields(work, text):
    path = write(work / "fuzz.dat", text)
    outcome("Mines URG .dat (read_mines)", lambda: _read_all(read_mines(path)), source=path)


@FUZZ
@given(data=file_bytes(MINES))
def test_fuzz_mines_bytes(work, data):
    path = write(work / "bytes.dat", data)
    outcome("Mines URG .dat (read_mines, bytes)", lambda: _read_all(read_mines(path)), source=path)


@settings(FUZZ, max_examples=DEEP or 60)
@given(data=st.data())
def test_fuzz_mines_real_seed(work, data_dir, data):
    head = _head(data_dir / "laser" / "urg04lx_mines" / "exp2.dat", 2)
    text = data.draw(mutated_lines(head))
    path = write(work / "exp2.dat", text)
    outcome("Mines URG .dat (real seed: exp2)", lambda: _read_all(read_laser_log(path)), source=path)


# ------------------------------------------------------------------------------------ TUM
from seeknav.io.tum import format_tum, read_tum  # noqa: E402

TUM = format_tum([0.0, 0.1, 0.2], [Pose2(0, 0, 0), Pose2(1, 2, 0.5), Pose2(-1, 0.5, -3.0)])


@FUZZ
@given(text=st.one_of(mutated_lines(TUM), file_bytes(TUM)))
def test_fuzz_tum(work, text):
    path = write(work / "fuzz.tum", text)
    outcome("TUM trajectory (read_tum)", lambda: read_tum(path), source=path)


@settings(FUZZ, max_examples=DEEP or 100)
@given(poses=st.lists(st.tuples(st.floats(-1e6, 1e6), st.floats(-1e3, 1e3), st.floats(-1e3, 1e3),
                                st.floats(-math.pi + 1e-6, math.pi - 1e-6)), min_size=1, max_size=8))
def test_tum_round_trip(work, poses):
    stamps = [p[0] for p in poses]
    path = write(work / "rt.tum", format_tum(stamps, [Pose2(x, y, th) for _, x, y, th in poses]))
    t, back = read_tum(path)
    np.testing.assert_allclose(t, stamps, atol=1e-6)
    for (_, x, y, th), p in zip(poses, back):
        assert abs(p.x - x) < 1e-5 and abs(p.y - y) < 1e-5
        assert abs(math.remainder(p.theta - th, 2 * math.pi)) < 1e-6
    TRIED["TUM round trip"]["loaded"] += 1


# ------------------------------------------------------------------------------------ g2o
from seeknav.io.g2o import read_g2o  # noqa: E402

G2O = ("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nVERTEX_SE2 2 2 0 0.1\n"
       "EDGE_SE2 0 1 1 0 0 500 0 0 500 0 5000\nEDGE_SE2 1 2 1 0 0.1 500 0 0 500 0 5000\n"
       "EDGE_SE2 0 2 2 0 0.1 100 0 0 100 0 1000\n")


@FUZZ
@given(text=st.one_of(mutated_lines(G2O), file_bytes(G2O)))
def test_fuzz_g2o(work, text):
    path = write(work / "fuzz.g2o", text)
    outcome("g2o pose graph (read_g2o)", lambda: read_g2o(path), source=path)


@settings(FUZZ, max_examples=DEEP or 60)
@given(data=st.data())
def test_fuzz_g2o_real_seed(work, data_dir, data):
    lines = (data_dir / "laser" / "posegraph_g2o" / "intel.g2o").read_text().splitlines()
    head = "\n".join([v for v in lines if v.startswith("VERTEX_SE2")][:4]
                     + [e for e in lines if e.startswith("EDGE_SE2")][:3]) + "\n"
    text = data.draw(mutated_lines(head))
    path = write(work / "intel.g2o", text)
    outcome("g2o pose graph (real seed: intel)", lambda: read_g2o(path), source=path)


# ------------------------------------------------------------------------------------ map_server
from seeknav.io.map_server import read_map, write_map  # noqa: E402
from seeknav.slam.grid import OccupancyGrid  # noqa: E402


@pytest.fixture(scope="module")
def map_seed(work) -> tuple[str, bytes]:
    values = np.full((6, 8), -1, np.int8)
    values[1:5, 1:7] = 0
    values[0] = 100
    grid = OccupancyGrid.from_occupancy(values, resolution=0.1, origin=(-0.4, -0.3))
    folder = work / "map-seed"
    write_map(grid, folder / "map.yaml")
    return (folder / "map.yaml").read_text(), (folder / "map.pgm").read_bytes()


MAP_NASTY = YAML_NASTY + ["map.pgm", "missing.pgm", "../x.pgm", "a\x00b", [0, 0], [0, 0, 0, 0]]


@FUZZ
@given(data=st.data())
def test_fuzz_map_server(work, map_seed, data):
    text, pgm = map_seed
    meta = yaml.safe_load(text)
    kind = data.draw(st.sampled_from(["field", "missing", "yaml_text", "image"]))
    if kind == "field":
        meta[data.draw(st.sampled_from(sorted(meta)))] = data.draw(st.sampled_from(MAP_NASTY))
        text = yaml.safe_dump(meta)
    elif kind == "missing":
        del meta[data.draw(st.sampled_from(sorted(meta)))]
        text = yaml.safe_dump(meta)
    elif kind == "yaml_text":
        text = data.draw(st.one_of(mutated_lines(text), st.text(max_size=120)))
    else:
        pgm = data.draw(file_bytes(pgm))
    folder = work / "map"
    folder.mkdir(exist_ok=True)
    write(folder / "map.pgm", pgm)
    path = write(folder / "map.yaml", text)
    outcome("map_server YAML + PGM (read_map)", lambda: read_map(path), source=path)


# ------------------------------------------------------------------------------------ keypoints
from seeknav.io.keypoints import format_keypoints, parse_keypoints, read_keypoints  # noqa: E402
from seeknav.vision.features import Features  # noqa: E402


def _features(n: int, dim: int, binary: bool, seed: int = 0) -> Features:
    rng = np.random.default_rng(seed)
    desc = rng.integers(0, 256, (n, dim)).astype(np.uint8) if binary else rng.normal(size=(n, dim)).astype(np.float32)
    if not binary and n:
        desc /= np.linalg.norm(desc, axis=1, keepdims=True)
    return Features(rng.uniform(0, 100, (n, 2)), rng.uniform(1, 5, n), rng.uniform(-3, 3, n), np.zeros(n), desc,
                    "orb" if binary else "harris-sift", binary)


KEYPOINTS = format_keypoints(_features(3, 8, False))
KEYPOINTS_BIN = format_keypoints(_features(2, 4, True))


@FUZZ
@given(text=st.one_of(mutated_lines(KEYPOINTS), mutated_lines(KEYPOINTS_BIN), file_bytes(KEYPOINTS)))
def test_fuzz_keypoints(work, text):
    path = write(work / "fuzz.kp", text)
    outcome("keypoint text (read_keypoints)", lambda: read_keypoints(path), source=path)


@settings(FUZZ, max_examples=DEEP or 50)
@given(n=st.integers(0, 6), dim=st.integers(1, 16), binary=st.booleans(), seed=st.integers(0, 100))
def test_keypoints_round_trip(n, dim, binary, seed):
    f = _features(n, dim, binary, seed)
    back = parse_keypoints(format_keypoints(f), source="rt.kp")
    np.testing.assert_array_equal(back.points, f.points)
    np.testing.assert_array_equal(back.descriptors, f.descriptors)
    assert back.binary == binary and back.descriptors.dtype == f.descriptors.dtype
    TRIED["keypoint text round trip"]["loaded"] += 1


# ------------------------------------------------------------------------------------ object models
from seeknav.io.object_model import load_object_model, save_object_model  # noqa: E402


@pytest.fixture(scope="module")
def model_seed(work) -> Path:
    from seeknav.vision.recognition import train_object_model

    rng = np.random.default_rng(0)
    img = (rng.random((80, 80)) * 255).astype(np.uint8)
    img[20:60, 20:60] = 255
    img[30:50, 30:50] = 0
    model = train_object_model([img], method="orb", rng=rng, name="box")
    return save_object_model(work / "model.npz", model)


ARRAY_NASTY = [np.zeros(0), np.zeros((3, 3)), np.full(4, np.nan), np.array(["a", "b"]), np.zeros((2, 2, 2)),
               np.array(1.0), np.ones(7, np.int8) * -1, np.array([1e308, -1e308])]
META_NASTY = ["{}", "[]", "not json", '{"format": "seeknav-object-model", "version": 1}', "null", "1e999"]


@FUZZ
@given(data=st.data())
def test_fuzz_object_model(work, model_seed, data):
    with np.load(model_seed, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    kind = data.draw(st.sampled_from(["bytes", "array", "drop", "meta_text", "meta_field"]))
    path = work / "fuzz.npz"
    if kind == "bytes":
        write(path, data.draw(file_bytes(model_seed.read_bytes())))
    else:
        if kind == "array":
            arrays[data.draw(st.sampled_from(sorted(arrays)))] = data.draw(st.sampled_from(ARRAY_NASTY))
        elif kind == "drop":
            del arrays[data.draw(st.sampled_from(sorted(arrays)))]
        elif kind == "meta_text":
            arrays["meta"] = np.array(data.draw(st.sampled_from(META_NASTY)))
        else:
            meta = json.loads(str(arrays["meta"]))
            key = data.draw(st.sampled_from(sorted(meta)))
            if data.draw(st.booleans()):
                del meta[key]
            else:
                meta[key] = data.draw(st.sampled_from([None, -1, 1e9, "x", [], {}, [1], [1, 2, 3], [-5, 10**12]]))
            arrays["meta"] = np.array(json.dumps(meta))
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        write(path, buf.getvalue())
    outcome("object model .npz (load_object_model)", lambda: load_object_model(path), source=path)


def test_an_object_model_with_a_pickled_array_is_refused(work, model_seed):
    """A file that needs unpickling is not loaded (allow_pickle=False), and says so in one line."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        arr = io.BytesIO()
        np.save(arr, np.array([{"a": 1}], dtype=object), allow_pickle=True)
        zf.writestr("meta.npy", arr.getvalue())
    path = write(work / "pickle.npz", buf.getvalue())
    with pytest.raises(BadInput) as info:
        load_object_model(path)
    assert str(path) in info.value.one_line()


# ------------------------------------------------------------------------------------ images
from seeknav.io.images import read_color, read_gray  # noqa: E402


def _png() -> bytes:
    import cv2

    img = np.tile(np.arange(32, dtype=np.uint8) * 8, (24, 1))
    return cv2.imencode(".png", img)[1].tobytes()


PNG = _png()


@FUZZ
@given(data=file_bytes(PNG), color=st.booleans())
def test_fuzz_images(work, data, color):
    path = write(work / "fuzz.png", data)

    def load():
        img = (read_color if color else read_gray)(path)
        assert img.dtype == np.uint8 and img.size > 0 and img.ndim == (3 if color else 2)

    outcome("images (read_gray / read_color)", load, source=path)


# ------------------------------------------------------------------------------------ SCIP frames
_ECHO = b"GD0044072501"
_GOOD_FRAME = scip.encode_distance(_ECHO, "00", 1234, np.arange(682) * 5 + 20, encoding=3).rstrip(b"\n")


_decode_frame = _fuzz_harness("fuzz_scip").decode


@settings(FUZZ, max_examples=DEEP or 400)
@given(frame=st.one_of(file_bytes(_GOOD_FRAME), st.binary(max_size=200),
                       st.lists(st.sampled_from([b"GD0044072501", b"VV", b"MD0044072501001", b"00P", b"99b",
                                                 b"0", b"1Dh", b"PROT:SCIP 2.0;N", b"\x00\xff", b""]),
                                max_size=6).map(b"\n".join)))
def test_fuzz_scip_frames(frame):
    outcome("SCIP 2.0 frames (parse_response, decode_distance)", lambda: _decode_frame(frame),
            errors=(ScipError,))


@settings(FUZZ, max_examples=DEEP or 100)
@given(values=st.lists(st.integers(0, 4095), min_size=1, max_size=700), encoding=st.sampled_from([2, 3]),
       stamp=st.integers(0, (1 << 24) - 1))
def test_scip_distance_round_trip(values, encoding, stamp):
    frame = scip.encode_distance(b"GD0000068101" if encoding == 3 else b"GS0000068101", "00", stamp, values,
                                 encoding=encoding)
    data = scip.decode_distance(scip.parse_response(frame.rstrip(b"\n")), encoding=encoding, expected=len(values))
    assert data.timestamp_ms == stamp and data.values.tolist() == values
    TRIED["SCIP distance round trip"]["loaded"] += 1


# ------------------------------------------------------------------------------------ ROS 2 bags
from seeknav.io.ros2bag import Ros2BagReader, Ros2BagWriter  # noqa: E402


@pytest.fixture(scope="module")
def bag_seed(work) -> Path:
    bag = work / "seed-bag"
    with Ros2BagWriter(bag) as w:
        w.write_tf_static(0.0, "base_link", "laser", Pose2(0.1, 0, 0))
        for k in range(2):
            w.write_scan("/scan", HOKUYO_URG04LX.scan(np.full(682, 1.0 + k), stamp=1.0 + k))
            w.write_odometry("/odom", Odometry(stamp=1.0 + k, odom_T_base=Pose2(0.1 * k, 0, 0), v=0.1, w=0))
    return bag


def _read_bag(path: Path) -> int:
    return sum(1 for _ in Ros2BagReader(path).messages(tf=True, poses=True))


@settings(FUZZ, max_examples=DEEP or 150)
@given(data=st.data())
def test_fuzz_ros2_bag(work, bag_seed, data):
    bag = work / "fuzz-bag"
    shutil.rmtree(bag, ignore_errors=True)
    shutil.copytree(bag_seed, bag)
    db = next(bag.glob("*.db3"))
    kind = data.draw(st.sampled_from(["db_bytes", "metadata_text", "metadata_field", "no_db"]))
    if kind == "db_bytes":
        write(db, data.draw(file_bytes(db.read_bytes())))
    elif kind == "metadata_text":
        write(bag / "metadata.yaml", data.draw(st.one_of(mutated_lines((bag / "metadata.yaml").read_text()),
                                                         st.binary(max_size=100))))
    elif kind == "metadata_field":
        meta = yaml.safe_load((bag / "metadata.yaml").read_text())
        info = meta["rosbag2_bagfile_information"]
        key = data.draw(st.sampled_from(sorted(info)))
        info[key] = data.draw(st.sampled_from(YAML_NASTY))
        write(bag / "metadata.yaml", yaml.safe_dump(meta))
    else:
        db.unlink()
    outcome("ROS 2 bag (Ros2BagReader)", lambda: _read_bag(bag), source=bag)
    outcome("ROS 2 bag (read_laser_log)", lambda: _read_all(read_laser_log(bag)), source=bag)
