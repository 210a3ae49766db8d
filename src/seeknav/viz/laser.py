"""Pictures of laser results: trajectories of a log, line maps."""

from __future__ import annotations

from typing import TYPE_CHECKING, Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from seeknav.geometry import Pose2  # noqa: E402
from seeknav.laser.lines import LineSegment  # noqa: E402

__all__ = ["trajectories_figure", "line_map_figure"]

_COLORS = {"laser": "tab:blue", "wheel": "tab:orange", "reference": "black"}


if TYPE_CHECKING:
    from seeknav.sim.world import World


def trajectories_figure(trajectories: Mapping[str, Sequence[Pose2]], *, title: str = "",
                        points: np.ndarray | None = None) -> Figure:
    """Planar trajectories (name -> poses) on equal axes, with optional ``(N, 2)`` map points."""
    fig, ax = plt.subplots(figsize=(8, 8), dpi=100)
    if points is not None and len(points):
        ax.scatter(points[:, 0], points[:, 1], s=0.3, c="0.6", lw=0, label="scan points")
    for name, poses in trajectories.items():
        if not poses:
            continue
        xy = np.array([[p.x, p.y] for p in poses])
        ax.plot(xy[:, 0], xy[:, 1], lw=1.2, color=_COLORS.get(name), label=name,
                ls="--" if name == "reference" else "-")
        ax.plot(xy[0, 0], xy[0, 1], "o", color=_COLORS.get(name, "0.3"), ms=4)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, lw=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig


def line_map_figure(lines: Sequence[LineSegment], *, title: str = "", trajectory: Sequence[Pose2] = (),
                    world: "World | None" = None) -> Figure:
    """Line segments of a map (their end points) and the robot's path, over the true walls of a
    simulated ``world`` (drawn faintly) when one is given."""
    fig, ax = plt.subplots(figsize=(8, 8), dpi=100)
    if world is not None:
        from seeknav.viz.world import draw_world

        draw_world(ax, world)
        for artist in (*ax.lines, *ax.patches, *ax.texts):
            artist.set_alpha(0.25)
    for line in lines:
        ax.plot([line.start[0], line.end[0]], [line.start[1], line.end[1]],
                color="black" if world is None else "tab:red", lw=1.0 if world is None else 2.0)
    if trajectory:
        xy = np.array([[p.x, p.y] for p in trajectory])
        ax.plot(xy[:, 0], xy[:, 1], color="tab:blue", lw=0.8, alpha=0.7, label="robot path")
        ax.legend(loc="best", fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, lw=0.3)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig
