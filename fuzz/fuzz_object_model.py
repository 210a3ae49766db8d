"""atheris harness: object models (``load_object_model``, a ``.npz`` of arrays and JSON meta).

The first byte picks what the rest is: the whole ``.npz`` file (0); the JSON ``meta`` text,
the seed model's arrays around it (1); or the raw ``.npy`` bytes of one of the seed model's
arrays, the second byte picking which (2). Modes 1 and 2 write a zip with correct CRCs, so the
fuzzer gets past the zip layer to the fields (raw bytes mostly stop at the CRC check)."""

from __future__ import annotations

import _common

with _common.instrumented(__name__):
    from seeknav.io.object_model import load_object_model

_SEED: dict[str, bytes] | None = None


def _seed_members() -> dict[str, bytes]:
    """The ``.npy`` members of the seed model's file, by name (made once)."""
    global _SEED
    if _SEED is None:
        import io
        import zipfile

        with zipfile.ZipFile(io.BytesIO(seed_model())) as zf:
            _SEED = {name: zf.read(name) for name in sorted(zf.namelist())}
    return _SEED


def _npz(members: dict[str, bytes]) -> bytes:
    import io
    import zipfile

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return buf.getvalue()


PARSER = 'object model `.npz` (`load_object_model`)'
"""What this harness fuzzes (for the results table)."""

def TestOneInput(data: bytes) -> None:
    if not data:
        return
    mode = data[0] % 3
    if mode == 0:
        body = data[1:]
    elif mode == 1:
        import io

        import numpy as np

        npy = io.BytesIO()
        np.save(npy, np.array(data[1:].decode("utf-8", "replace")), allow_pickle=False)
        body = _npz({**_seed_members(), "meta.npy": npy.getvalue()})
    else:
        members = dict(_seed_members())
        if len(data) < 2:
            return
        names = sorted(members)
        members[names[data[1] % len(names)]] = data[2:]
        body = _npz(members)
    path = _common.put("fuzz.npz", body)
    _common.expect(lambda: load_object_model(path), source=path)


def seed_model() -> bytes:
    """A small ORB model of a synthetic box, as ``save_object_model`` writes it."""
    import tempfile
    from pathlib import Path

    import numpy as np

    from seeknav.io.object_model import save_object_model
    from seeknav.vision.recognition import train_object_model

    rng = np.random.default_rng(0)
    img = (rng.random((120, 120)) * 255).astype(np.uint8)  # ORB finds 8 keypoints on it
    img[30:90, 30:90] = 255
    img[45:75, 45:75] = 0
    model = train_object_model([img], method="orb", rng=rng, name="box")
    with tempfile.TemporaryDirectory() as tmp:
        return save_object_model(Path(tmp) / "model.npz", model).read_bytes()


def seeds() -> dict[str, bytes]:
    import io

    import numpy as np

    good = seed_model()
    members = _seed_members()
    meta = np.load(io.BytesIO(members["meta.npy"]), allow_pickle=False)
    out = {"file": b"\x00" + good, "file-stored": b"\x00" + _npz(members), "meta": b"\x01" + str(meta).encode()}
    for i, name in enumerate(sorted(members)):
        out[f"member-{name}"] = b"\x02" + bytes([i]) + members[name]
    return out


if __name__ == "__main__":
    _common.main(TestOneInput)
