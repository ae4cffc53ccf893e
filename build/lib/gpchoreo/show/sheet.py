"""Still stick figures on one PNG: a dance's contact sheet (evenly spaced frames, every view) and the pose
strips of a style's clusters (a row per cluster, a few phases across)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ParameterError
from ..io.atomic import atomic_path, check_output_path
from .labels import beat_text
from .mux import make_readable
from .stick import (BACKGROUND, FLOOR_COLOR, StickArtists, figure_height, figure_spec, head_centers, style_axes,
                    view_limits)
from .text import displayable, text_family as _text_family


def render_sheet(ctx, out_path, inputs, n_cells: int, width: int):
    """A contact sheet: a grid of evenly spaced frames, every view of each, labelled."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    n_cells = int(max(1, n_cells))
    spec, clip, views = ctx["spec"], ctx["clip"], ctx["views"]
    n = clip.shape[0]
    picks = np.unique(np.linspace(0, n - 1, min(n_cells, n)).round().astype(np.int64))
    nc = len(picks)
    cols = min(4 if len(views) > 1 else 6, nc)
    rows = int(np.ceil(nc / cols))
    panel_w, panel_h = 230.0, 240.0
    label_h = 34.0
    title_h = 40.0 if ctx["title"] else 10.0
    fig_w = cols * len(views) * panel_w + (cols + 1) * 14.0
    fig_h = rows * (panel_h + label_h) + title_h
    dpi = 100.0
    fig = Figure(figsize=(fig_w / dpi, fig_h / dpi), dpi=dpi, facecolor=BACKGROUND)
    FigureCanvasAgg(fig)
    radius = 0.075 * figure_height(clip, spec)
    heads = head_centers(clip, spec, radius)
    limits, scale = view_limits(clip, views, heads, radius, panel_w - 6, panel_h - 6)
    if ctx["title"]:
        fig.text(0.5, 1 - (title_h / 2) / fig_h, displayable(ctx["title"]), ha="center", va="center",
                 fontfamily=_text_family(),
                 fontsize=13)
    for c, fi in enumerate(picks):
        r, k = divmod(c, cols)
        x0 = 14.0 + k * (len(views) * panel_w + 14.0)
        y_top = fig_h - title_h - r * (panel_h + label_h)
        for vi, v in enumerate(views):
            rect = [(x0 + vi * panel_w + 3) / fig_w, (y_top - label_h - panel_h + 3) / fig_h,
                    (panel_w - 6) / fig_w, (panel_h - 6) / fig_h]
            ax = fig.add_axes(rect)
            style_axes(ax, v, limits[vi], show_title=(r == 0), fontsize=7, inside=True)
            st = StickArtists(ax, spec, v, radius / scale, lw=2.0, joint_size=2.5)
            for a in st.artists():
                a.set_animated(False)
            st.update(clip[fi], None if heads is None else heads[fi])
        beat, bar, _, nb = (a[fi] for a in ctx["labels"])
        text = f"frame {int(ctx['frames'][fi])}  {ctx['times'][fi]:.2f} s"
        if ctx["show_song"]:
            text += f"  (song {ctx['audio_times'][fi]:.2f} s)"
        bl = beat_text(beat, bar, 0, ctx["bar_numbers"])
        if bl:
            text += f"\n{bl}"
        fig.text((x0 + len(views) * panel_w / 2) / fig_w, (y_top - label_h / 2) / fig_h, text,
                 ha="center", va="center", fontsize=8.5, color="#202020")
    with atomic_path(out_path, inputs) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi, facecolor=BACKGROUND)
        make_readable(tmp)
    fig.clear()


def plot_pose_strips(rows, parents, out_path, row_labels=None, title: str = "", bone_names=None,
                     phase_labels=None, inputs=()):
    """Strips of small front-view stick figures: one row per cluster, a few phases across.

    Parameters
    ----------
    rows : list of array_like, each shape (n_phases, n_bones, 3)
        World positions (MMD units) of the poses of each row, e.g. a cluster's model at phases
        0, 1/8, ..., 7/8 of its bar. Rows may have different phase counts.
    parents : array_like of int, shape (n_bones,)
        Parent of each bone, -1 for roots.
    out_path : str or PathLike
        A .png file.
    row_labels : list of str, optional
        One label per row (e.g. ``"cluster 3 (41 bars)"``), drawn at the left.
    title : str
        Drawn at the top.
    bone_names : list of str, optional
        MMD bone names, for the body bones and the left/right colours.
    phase_labels : list of str, optional
        Labels of the columns (default: the phase k / n_phases of the longest row).
    inputs : iterable of paths
        Files that must not be overwritten.

    Returns
    -------
    Path
        ``out_path``.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if Path(out_path).suffix.lower() != ".png":
        raise ParameterError(f"{out_path}: pose strips are written as .png")
    if len(rows) == 0:
        raise ParameterError("plot_pose_strips needs at least one row")
    arrs = []
    for r, a in enumerate(rows):
        a = np.asarray(a, dtype=np.float64)
        if a.ndim != 3 or a.shape[2] != 3 or a.shape[0] < 1:
            raise ParameterError(f"row {r}: poses must have shape (n_phases, n_bones, 3), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ParameterError(f"row {r}: poses contain NaN or inf")
        arrs.append(a)
    n_bones = arrs[0].shape[1]
    if any(a.shape[1] != n_bones for a in arrs):
        raise ParameterError("all rows must have the same number of bones")
    parents = np.asarray(parents, dtype=np.int64).reshape(-1)
    if parents.shape[0] != n_bones:
        raise ParameterError(f"{parents.shape[0]} parents for {n_bones} bones")
    if row_labels is not None and len(row_labels) != len(arrs):
        raise ParameterError(f"{len(row_labels)} row labels for {len(arrs)} rows")
    check_output_path(out_path, inputs)
    spec = figure_spec(parents, bone_names, arrs[0][0])
    allp = np.concatenate(arrs, axis=0)
    radius = 0.075 * figure_height(allp, spec)
    n_cols = max(a.shape[0] for a in arrs)
    # Each row's figures are centred on the row's mean horizontal position, so sideways travel within a
    # move still shows; the spacing fits the widest figure of all.
    centred = [a - np.array([a[:, spec.joints, 0].mean(), 0.0, 0.0]) for a in arrs]
    half_w = max(float(np.abs(c[:, spec.joints, 0]).max()) for c in centred) + radius
    spacing = 2 * half_w * 1.15
    ylo = min(0.0, float(allp[..., 1].min()) - radius) - 0.05 * radius
    heads_all = [head_centers(c, spec, radius) for c in centred]
    yhi = max(float(c[..., 1].max()) for c in centred) + radius
    if heads_all[0] is not None:
        yhi = max(yhi, max(float(hh[:, 1].max()) for hh in heads_all) + radius)
    yhi += 0.05 * (yhi - ylo)
    cell_px = 110.0
    px_per_unit = (cell_px * 1.6) / (yhi - ylo)
    row_h = cell_px * 1.6
    label_w = 150.0 if row_labels is not None else 10.0
    strip_w = n_cols * spacing * px_per_unit
    head_h = 50.0 if title else 26.0
    fig_w = label_w + strip_w + 20
    fig_h = head_h + len(arrs) * (row_h + 8) + 10
    dpi = 100.0
    fig = Figure(figsize=(fig_w / dpi, fig_h / dpi), dpi=dpi, facecolor=BACKGROUND)
    FigureCanvasAgg(fig)
    if title:
        fig.text(0.5, 1 - 18 / fig_h, displayable(title), ha="center", va="center", fontsize=12,
                 fontfamily=_text_family())
    if phase_labels is None:
        phase_labels = [f"phase {k / n_cols:.2f}" for k in range(n_cols)]
    for k, lab in enumerate(phase_labels[:n_cols]):
        fig.text((label_w + (k + 0.5) * spacing * px_per_unit) / fig_w, 1 - (head_h - 10) / fig_h, lab,
                 ha="center", va="center", fontsize=8, color="#505050")
    for r, (c, hh) in enumerate(zip(centred, heads_all)):
        y0 = fig_h - head_h - (r + 1) * (row_h + 8)
        ax = fig.add_axes([label_w / fig_w, y0 / fig_h, strip_w / fig_w, row_h / fig_h])
        ax.set_xlim(0, n_cols * spacing)
        ax.set_ylim(ylo, yhi)
        ax.set_xticks([])
        ax.set_yticks([])
        for s in ax.spines.values():
            s.set_color("#e0e0e0")
        ax.axhline(0.0, color=FLOOR_COLOR, linewidth=1.0, zorder=1)
        for k in range(c.shape[0]):
            off = np.array([(k + 0.5) * spacing, 0.0, 0.0])
            st = StickArtists(ax, spec, "front", radius * px_per_unit, lw=1.8, joint_size=2.0)
            for a in st.artists():
                a.set_animated(False)
            st.update(c[k] + off, None if hh is None else hh[k] + off)
        if row_labels is not None:
            fig.text(8 / fig_w, (y0 + row_h / 2) / fig_h, displayable(str(row_labels[r])), ha="left",
                     va="center", fontfamily=_text_family(),
                     fontsize=9)
    with atomic_path(out_path, inputs) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi, facecolor=BACKGROUND)
        make_readable(tmp)
    fig.clear()
    return Path(out_path)


