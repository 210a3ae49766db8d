"""Shared fixtures. Tests that need the shared data folder use the ``data_dir`` fixture:
they are skipped when it is missing, except under CI=true, where a missing folder fails."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from seeknav.data import data_root


@pytest.fixture(scope="session")
def data_dir() -> Path:
    root = data_root()
    if root is None:
        if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
            pytest.fail("the shared data folder is missing under CI: set SEEKNAV_DATA")
        pytest.skip("the shared data folder is missing (set SEEKNAV_DATA)")
    return root


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if "data_dir" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.data)
