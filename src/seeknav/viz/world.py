"""Pictures of a simulated world and of what the robot did in it."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from seeknav.geometry import Pose2  # noqa: E402
from seeknav.io.atomic import atomic_path  # noqa: E402
from seeknav.sim.world import World  # noqa: E402

__all__ = ["draw_world", "draw_trajectory", "world_figure", "save_figure"]

ROLE_COLORS = {"forward": "tab:green", "back": "tab:purple", "target": "tab:red", "decor": "tab:olive"}


def draw_world(ax: Axes, world: World, *, goals: Sequence[Sequence[float]] = ()) -> None:
    """Draw walls (glass dashed), boxes, posters with their facing, and goals on ``ax``."""
    for w in world.walls:
        (x0, y0), (x1, y1) = w.start, w.end
        if w.glass:
            ax.plot([x0, x1], [y0, y1], color="tab:cyan", lw=2.5, ls="--", label="_glass")
        else:
            ax.plot([x0, x1], [y0, y1], color="black", lw=2.0)
    for b in world.boxes:
        ax.add_patch(Polygon(b.corners(), closed=True, facecolor="0.75", edgecolor="0.3", lw=1.0))
    for p in world.posters:
        color = ROLE_COLORS.get(p.role, "tab:gray")
        (x0, y0), (x1, y1) = p.start, p.end
        ax.plot([x0, x1], [y0, y1], color=color, lw=4.0, solid_capstyle="butt")
        c, n = p.center[:2], p.normal * 0.25
        ax.annotate("", xy=(c[0] + n[0], c[1] + n[1]), xytext=(c[0], c[1]),
                    arrowprops=dict(arrowstyle="->", color=color, lw=1.2))
        ax.text(c[0] + n[0] * 1.6, c[1] + n[1] * 1.6, f"{p.name}\n({p.role})", color=color,
                fontsize=7, ha="center", va="center")
    for i, g in enumerate(goals):
        ax.plot(g[0], g[1], marker="*", color="tab:orange", ms=12, mec="black", mew=0.5)
        ax.text(g[0] + 0.12, g[1] + 0.12, f"G{i + 1}", fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, lw=0.3, alpha=0.5)


def draw_trajectory(
    ax: Axes, poses: Sequence[Pose2], *, label: str, color: str, ls: str = "-", heading_every: int = 0
) -> None:
    """Draw a trajectory; with ``heading_every > 0`` an arrow every that many poses."""
    if not poses:
        return
    xy = np.array([[p.x, p.y] for p in poses])
    ax.plot(xy[:, 0], xy[:, 1], color=color, ls=ls, lw=1.5, label=label)
    ax.plot(xy[0, 0], xy[0, 1], "o", color=color, ms=6)
    if heading_every > 0:
        for p in poses[::heading_every]:
            ax.arrow(p.x, p.y, 0.2 * np.cos(p.theta), 0.2 * np.sin(p.theta), color=color, width=0.01,
                     head_width=0.07, length_includes_head=True)


def world_figure(
    world: World,
    *,
    title: str = "",
    goals: Sequence[Sequence[float]] = (),
    truth: Sequence[Pose2] = (),
    odometry: Sequence[Pose2] = (),
    scan_points: np.ndarray | None = None,
) -> Figure:
    """A figure of the world with the true and odometry trajectories and one scan's points."""
    fig, ax = plt.subplots(figsize=(8, 6.5), dpi=110)
    draw_world(ax, world, goals=goals)
    draw_trajectory(ax, list(truth), label="true path", color="tab:blue", heading_every=max(1, len(truth) // 12))
    draw_trajectory(ax, list(odometry), label="odometry", color="tab:orange", ls="--")
    if scan_points is not None and len(scan_points):
        ax.plot(scan_points[:, 0], scan_points[:, 1], ".", color="tab:red", ms=2, label="last scan")
    if truth or odometry or scan_points is not None:
        ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    return fig


def save_figure(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` as PNG atomically and close it."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
    return path
