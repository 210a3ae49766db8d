"""Pictures of trajectory accuracy: histograms of relation errors."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from numpy.typing import ArrayLike  # noqa: E402

__all__ = ["relation_errors_figure"]


def relation_errors_figure(translation_m: ArrayLike, rotation_deg: ArrayLike, *, title: str = "") -> Figure:
    """Histograms of per-relation translational (m) and rotational (deg) errors, on log axes.

    Most relations of a good trajectory err by a centimetre or two, a few by far more: the
    counts are on a log scale so that those few show, and the mean and the 95th percentile are
    marked.
    """
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), dpi=100)
    for ax, values, unit, floor in ((axes[0], translation_m, "m", 1e-4), (axes[1], rotation_deg, "deg", 1e-3)):
        v = np.asarray(values, dtype=float)
        v = v[np.isfinite(v)]
        if v.size == 0:
            ax.text(0.5, 0.5, "no relation evaluated", ha="center", va="center", transform=ax.transAxes)
            continue
        hi = max(float(v.max()), floor * 10)
        bins = np.logspace(np.log10(floor), np.log10(hi), 50)
        ax.hist(np.clip(v, floor, None), bins=bins, color="tab:blue")
        ax.set_xscale("log")
        ax.set_yscale("log")
        mean, p95 = float(v.mean()), float(np.percentile(v, 95))
        ax.axvline(mean, color="tab:red", lw=1.2, label=f"mean {mean:.4g} {unit}")
        ax.axvline(p95, color="tab:orange", lw=1.2, ls="--", label=f"95 % {p95:.4g} {unit}")
        ax.set_xlabel(f"error [{unit}]")
        ax.set_ylabel("relations")
        ax.legend(loc="upper right", fontsize=8)
    axes[0].set_title("translation")
    axes[1].set_title("rotation")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig
