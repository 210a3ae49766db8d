"""atheris harness: scenario YAML files (``load_scenario``: decoding, YAML, every field)."""

from __future__ import annotations

import _common

with _common.instrumented(__name__):
    from seeknav.errors import ConfigError
    from seeknav.sim.scenario import load_scenario


PARSER = 'scenario YAML (`load_scenario`)'
"""What this harness fuzzes (for the results table)."""

def TestOneInput(data: bytes) -> None:
    path = _common.put("fuzz.yaml", data)
    _common.expect(lambda: load_scenario(path), errors=(ConfigError,), source=path)


def seeds() -> dict[str, bytes]:
    from seeknav.sim.scenario import scenario_names, scenario_path

    out = {name: scenario_path(name).read_bytes() for name in scenario_names()}
    out.update({"empty": b"", "alias": b"a: &a [*a]\n", "name-only": b"name: x\n"})
    return out


if __name__ == "__main__":
    _common.main(TestOneInput)
