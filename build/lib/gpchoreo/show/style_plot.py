"""A picture of what a style learned: one row of stick figures per cluster."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..body.skeleton import standard_skeleton
from ..learn.style import Style, cluster_poses
from .sheet import plot_pose_strips


def plot_style_clusters(style: Style, out, name: str = "style", n_phases: int = 8, inputs=()) -> None:
    """Write a PNG with one row per cluster and ``n_phases`` front-view stick figures across its bar.

    Parameters
    ----------
    style : Style
    out : str or PathLike
        The PNG to write (atomically; never one of ``inputs``).
    name : str
        Shown in the title (usually the style file's name).
    n_phases : int
        Stick figures per row, at phases 0, 1/n_phases, ... of the bar.
    inputs : iterable of paths
        Files the caller read.
    """
    sk = standard_skeleton()
    support = style.cluster_support()
    phases = np.arange(n_phases) / n_phases
    rows = [cluster_poses(style, k, phases, skeleton=sk) for k in range(style.n_clusters)]
    labels = [f"cluster {k} ({support[k]} bars)" for k in range(style.n_clusters)]
    plot_pose_strips(rows, sk.parents, out, row_labels=labels, bone_names=sk.names,
                     title=f"{Path(name).name}: the move of each cluster (as rendered by default) across one bar",
                     phase_labels=[f"{p:.3g}" for p in phases], inputs=list(inputs))
