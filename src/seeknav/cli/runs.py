"""Long runs that Ctrl-C stops cleanly: what ``slam``, ``demo`` and ``nav-trial`` share.

A long command wraps its work in :class:`InterruptibleRun`. While the run is open, the first
SIGINT (Ctrl-C) does not raise in the middle of an update: it only asks the run to stop, and
the command's loops look at :func:`stop_requested` at their safe points (between two scans,
two ticks, two goals). The command then writes what it has so far (every output is written
atomically, see :mod:`seeknav.io.atomic`), calls :meth:`InterruptibleRun.finish` on its report,
which records ``"status": "interrupted"`` and what was done, and exits with
:data:`EXIT_INTERRUPTED` (130, 128 + SIGINT, what a shell expects). A second Ctrl-C raises
``KeyboardInterrupt`` at once; atomic writes still leave every file whole (the new version
or the previous one).

When the run opens it writes ``report.json`` (or the command's report file) with
``"status": "running"``, so a reader of ``--out`` can tell a run in progress (or one killed
outright) from a finished one; the final report replaces it.

Example
-------
>>> import tempfile, pathlib
>>> out = pathlib.Path(tempfile.mkdtemp())
>>> with InterruptibleRun(out / "report.json", command="slam") as run:
...     done = 0
...     for k in range(3):
...         if run.stop_requested:
...             break
...         done += 1
...     report = run.finish({"scans": done}, done={"scans": done})
>>> report["status"], exit_status(report, 0)
('completed', 0)
"""

from __future__ import annotations

import signal
import threading
import time
from pathlib import Path
from types import FrameType
from typing import Any

__all__ = ["EXIT_INTERRUPTED", "InterruptibleRun", "Terminated", "exit_status", "signal_cause", "stop_requested",
           "terminate_on_sigterm"]

EXIT_INTERRUPTED = 130
"""Exit status of a command stopped by SIGINT (128 + 2)."""

_active: list["InterruptibleRun"] = []


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where Ctrl-C's ``KeyboardInterrupt`` would be: the same clean-up runs
    (temporaries removed, nothing half-written), and the command exits with 143."""


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    raise Terminated


def terminate_on_sigterm() -> Any:
    """Make SIGTERM raise :class:`Terminated` (in the main thread; returns the previous
    handler, or ``None`` where no handler can be set)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _raise_terminated)


def signal_cause(exc: BaseException) -> KeyboardInterrupt | None:
    """The Ctrl-C or :class:`Terminated` behind ``exc``: a signal that arrives while compiled code
    (numba, a C extension) runs surfaces as a ``SystemError`` whose cause is the interrupt."""
    seen: set[int] = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__  # type: ignore[assignment]
    return None


def stop_requested() -> bool:
    """Whether the innermost open :class:`InterruptibleRun` has been asked to stop (False when
    none is open). For loops deep inside a command that are not handed the run."""
    return bool(_active) and _active[-1].stop_requested


class InterruptibleRun:
    """A command's run that turns the first Ctrl-C into a request to stop and finish.

    Parameters
    ----------
    report_path
        The run's report file (JSON). ``None`` writes no "running" report on entry (a command
        that checks its input first calls :meth:`start` once nothing can be refused any more).
    command
        The subcommand's name, recorded in the "running" report.
    signals
        The signals that ask the run to stop (default SIGINT and SIGTERM: a service manager's
        stop is handled as Ctrl-C is).

    Attributes
    ----------
    stop_requested : bool
        A stop was asked for (Ctrl-C) since the run opened.
    status : str or None
        ``"completed"`` or ``"interrupted"`` once :meth:`finish` recorded it.
    """

    def __init__(self, report_path: str | Path | None, *, command: str = "",
                 signals: tuple[int, ...] = (signal.SIGINT, signal.SIGTERM)) -> None:
        self.report_path = None if report_path is None else Path(report_path)
        self.command = command
        self.signals = signals
        self.stop_requested = False
        self.requested_after_s: float | None = None
        self.status: str | None = None
        self.signal: int = signal.SIGINT
        self._started = 0.0
        self._previous: dict[int, Any] = {}
        self._finished: dict[str, Any] | None = None

    # ------------------------------------------------------------------ lifecycle
    def __enter__(self) -> "InterruptibleRun":
        self._started = time.perf_counter()
        if threading.current_thread() is threading.main_thread():  # signal handlers live in the main thread
            for sig in self.signals:
                self._previous[sig] = signal.signal(sig, self._on_signal)
        _active.append(self)
        if self.report_path is not None:
            self.start(self.report_path)
        return self

    def start(self, report_path: str | Path) -> None:
        """Write ``report_path`` with ``"status": "running"`` (atomically)."""
        from seeknav.io.atomic import write_json_atomic

        self.report_path = Path(report_path)
        write_json_atomic(self.report_path, {"command": self.command, "status": "running",
                                             "started_unix_s": round(time.time(), 3)})

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: object) -> bool:
        if exc is not None and self.report_path is not None:  # also after finish(): writing the outputs failed
            self._record_failure(exc)
        if self in _active:
            _active.remove(self)
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()
        return False

    def _record_failure(self, exc: BaseException) -> None:
        """Replace the "running" report with what ended the run (a second Ctrl-C, SIGTERM, a
        full disk, an error), so that it never says "running" forever, even on a full disk
        (:func:`~seeknav.io.atomic.write_json_last_word`)."""
        from seeknav.io.atomic import write_json_last_word

        # what finish() recorded stays (the work was done; its outputs were being written), less
        # the list of outputs, which did not all get written
        report: dict[str, Any] = {"command": self.command}
        if self._finished is not None:
            report.update((k, v) for k, v in self._finished.items() if k != "outputs")
        exc = signal_cause(exc) or exc
        if isinstance(exc, KeyboardInterrupt):
            name = "SIGTERM" if isinstance(exc, Terminated) else "SIGINT"
            report.update(status="interrupted",
                          interrupted={"after_s": round(time.perf_counter() - self._started, 3), "signal": name,
                                       "done": (report.get("interrupted") or {}).get("done", {})})
        else:
            report.update(status="failed", error=" ".join(f"{type(exc).__name__}: {exc}".split())[:2000])
        write_json_last_word(self.report_path, report)  # type: ignore[arg-type]

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        if self.stop_requested:  # the second Ctrl-C: stop now
            raise Terminated if signum == signal.SIGTERM else KeyboardInterrupt
        self.stop_requested = True
        self.signal = signum
        self.requested_after_s = round(time.perf_counter() - self._started, 3)

    def request_stop(self) -> None:
        """Ask the run to stop, as Ctrl-C does (for tests and embedding code)."""
        self._on_signal(signal.SIGINT, None)

    # ------------------------------------------------------------------ the result
    def finish(self, report: dict[str, Any], *, done: dict[str, Any] | None = None) -> dict[str, Any]:
        """Record the run's outcome in ``report`` (changed in place and returned).

        Sets ``report["status"]`` to ``"interrupted"`` when a stop was asked for, else keeps a
        status the command set itself (the demo's ``succeeded``/``failed``) or sets
        ``"completed"``. An interrupted report also gets ``"interrupted"``: seconds after the
        start when Ctrl-C came, and ``done``, what was finished by then. The outcome is fixed
        here: a Ctrl-C while the outputs are being written no longer changes it.
        """
        if self.stop_requested:
            self.status = "interrupted"
            report["status"] = "interrupted"
            report["interrupted"] = {"after_s": self.requested_after_s, "signal": signal.Signals(self.signal).name,
                                     "done": dict(done or {})}
        else:
            self.status = "completed"
            report.setdefault("status", "completed")
        self._finished = report
        return report



def exit_status(report: dict[str, Any], code: int) -> int:
    """The command's exit status: 128 + the signal when ``report`` says the run was interrupted
    (:data:`EXIT_INTERRUPTED` for SIGINT, 143 for SIGTERM; see :meth:`InterruptibleRun.finish`),
    else ``code``."""
    if report.get("status") != "interrupted":
        return code
    name = (report.get("interrupted") or {}).get("signal", "SIGINT")
    return 128 + int(getattr(signal, str(name), signal.SIGINT))
