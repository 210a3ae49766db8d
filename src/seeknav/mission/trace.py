"""What every mission shares: its state, a tick-by-tick trace, and the lines it says."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

from seeknav.mission.speech import TextSpeaker
from seeknav.robot import Robot

__all__ = ["TraceEvent", "TracedMission"]


@dataclass(frozen=True, slots=True)
class TraceEvent:
    """One line of a mission's tick-by-tick trace."""

    stamp: float
    state: str
    event: str
    detail: str = ""

    def as_dict(self) -> dict:
        return {"t": round(self.stamp, 3), "state": self.state, "event": self.event,
                **({"detail": self.detail} if self.detail else {})}


class TracedMission:
    """A mixin for missions: ``robot``, ``speaker``, ``state`` and ``trace`` attributes, the
    lines a mission says by key (``LINES``), and the three helpers that keep the trace."""

    LINES: Mapping[str, str] = {}
    robot: Robot
    speaker: TextSpeaker
    state: str
    trace: list[TraceEvent]

    def _say(self, key: str) -> None:
        """Say the line ``LINES[key]`` and trace it."""
        self.speaker.say(self.LINES[key], stamp=self.robot.now())
        self._log("say", self.LINES[key])

    def _log(self, event: str, detail: str = "") -> None:
        self.trace.append(TraceEvent(self.robot.now(), self.state, event, detail))

    def _enter(self, state: str) -> None:
        self.state = state
        self._log("enter")
