"""What the robustness tests share: running the CLI in-process."""

from __future__ import annotations

from typing import Callable

import pytest

from seeknav.cli.main import main


@pytest.fixture()
def cli(capsys) -> Callable[[list[str]], tuple[int, str, str]]:
    """``cli(argv)``: run ``seeknav argv`` in-process; ``(exit code, stdout, stderr)``."""

    def run(argv: list[str]) -> tuple[int, str, str]:
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse's usage errors
            code = exc.code
        captured = capsys.readouterr()
        return code, captured.out, captured.err

    return run
