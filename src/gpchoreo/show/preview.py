"""Stick-figure previews of dances: video (.mp4, .gif), contact sheets (.png) and pose strips.

Input is always world bone positions in MMD space (Y up, left-handed, the model faces -Z), as
:func:`gpchoreo.body.skeleton.forward_kinematics` returns them, plus each bone's parent index. Views:

- ``"front"``: the camera stands in front of the model (at -Z) looking at it. Horizontal = +X to the
  right, vertical = +Y. MMD is left-handed, so the model's *left* side (bones named 左...) appears on the
  viewer's *right*, as in MMD's front camera.
- ``"side"``: the camera stands at the model's left (+X) looking towards -X. Horizontal = +Z to the
  right, so the model faces the viewer's left.
- ``"top"``: the camera looks down. Horizontal = +X, vertical = +Z (the model's front is at the bottom).

Video frames are drawn with matplotlib's Agg backend on ONE figure: the static parts (axes, floor, labels)
are drawn once, and each frame restores that background and redraws only the moving artists (blitting).
Raw RGB frames are piped into the ffmpeg binary that ships with ``imageio-ffmpeg``, which encodes H.264
(and muxes the song) or a GIF. Every output goes to a temporary file that is renamed only on success.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..io.atomic import atomic_path, check_output_path
from .text import displayable, text_family as _text_family
from ..body.bones import ALIASES
from ..errors import GpchoreoError, InvalidFileError, ParameterError
from ..io.progress import progress

#: Output formats by file extension.
VIDEO_EXTENSIONS = (".mp4", ".gif")
SHEET_EXTENSIONS = (".png",)
EXTENSIONS = VIDEO_EXTENSIONS + SHEET_EXTENSIONS

#: Colours: the model's left side, its right side, the centre line (spine, head), the floor.
LEFT_COLOR = "#1f77d4"
RIGHT_COLOR = "#e0402a"
CENTER_COLOR = "#303030"
FLOOR_COLOR = "#8a8a8a"
BACKGROUND = "#ffffff"
FLASH_COLOR = "#ffd84a"
DOWNBEAT_FLASH_COLOR = "#ff9d2e"

# (horizontal axis, vertical axis, sign of horizontal) of each view, in MMD world coordinates.
_VIEWS = {
    "front": (0, 1, 1.0),
    "side": (2, 1, 1.0),
    "top": (0, 2, 1.0),
}
_VIEW_TITLES = {
    "front": "front (X-Y)",
    "side": "side (Z-Y), from the model's left",
    "top": "top (X-Z)",
}

# Bones that are handles, not body parts: drawing them would add lines that no person has.
_CONTROL_BONES = {"全ての親", "センター", "グルーブ", "腰", "操作中心", "両目", "左目", "右目"}

_LEFT_RE = re.compile(r"(^左)|(_l$)|(\.l$)|(^left)|(left$)|(_left)", re.IGNORECASE)
_RIGHT_RE = re.compile(r"(^右)|(_r$)|(\.r$)|(^right)|(right$)|(_right)", re.IGNORECASE)


# ----------------------------------------------------------------------------------------------- skeleton
@dataclass
class FigureSpec:
    """Which segments of a skeleton a stick figure draws.

    Attributes
    ----------
    segments : ndarray of int, shape (n_segments, 2)
        (bone, drawn ancestor) index pairs.
    sides : ndarray of int, shape (n_segments,)
        0 = centre, 1 = the model's left, 2 = its right.
    joints : ndarray of int, shape (n_joints,)
        Bones drawn as dots.
    head : int or None
        The head bone (a circle is drawn above it), and ``neck`` the bone it points away from.
    neck : int or None
    """

    segments: np.ndarray
    sides: np.ndarray
    joints: np.ndarray
    head: int | None
    neck: int | None


def _side_of_name(name: str) -> int:
    al = ALIASES.get(name, name)
    for candidate in (name, al):
        if _LEFT_RE.search(candidate):
            return 1
        if _RIGHT_RE.search(candidate):
            return 2
    return 0


def figure_spec(parents, bone_names=None, rest=None) -> FigureSpec:
    """Choose the segments of a stick figure.

    Parameters
    ----------
    parents : array_like of int, shape (n_bones,)
        Parent index of each bone, -1 for roots.
    bone_names : list of str, optional
        MMD bone names. With names, only the standard body bones are drawn (no IK handles, no
        センター / 全ての親, no hair or skirt bones), each joined to its nearest drawn ancestor, and
        sides come from the names (左 / 右). Without names every parent-child link is drawn.
    rest : ndarray, shape (n_bones, 3), optional
        One pose in world coordinates; without names, bones at +X of the root are taken as the
        model's left (MMD's convention) and bones at -X as its right.

    Returns
    -------
    FigureSpec
    """
    parents = np.asarray(parents, dtype=np.int64).reshape(-1)
    n = parents.shape[0]
    if np.any(parents >= n) or np.any(parents < -1):
        raise ParameterError(f"parents must be in [-1, {n - 1}]")
    head = neck = None
    if bone_names is not None:
        if len(bone_names) != n:
            raise ParameterError(f"{len(bone_names)} bone names for {n} bones")
        names = list(bone_names)
        drawn = np.array([(nm in ALIASES and nm not in _CONTROL_BONES and "ＩＫ" not in nm
                           and "IK" not in nm.upper()) for nm in names])
        if drawn.sum() < 4:
            # Not a standard MMD skeleton: draw every link but the IK handles.
            drawn = np.array(["ＩＫ" not in nm and "IK" not in nm.upper() for nm in names])
        sides_b = np.array([_side_of_name(nm) for nm in names], dtype=np.int64)
        if "頭" in names:
            head = names.index("頭")
            neck = names.index("首") if "首" in names else (int(parents[head]) if parents[head] >= 0 else None)
    else:
        drawn = np.ones(n, dtype=bool)
        sides_b = np.zeros(n, dtype=np.int64)
        if rest is not None:
            rest = np.asarray(rest, dtype=np.float64).reshape(n, 3)
            root = int(np.flatnonzero(parents < 0)[0]) if np.any(parents < 0) else 0
            height = max(float(np.ptp(rest[:, 1])), 1e-9)
            dx = rest[:, 0] - rest[root, 0]
            sides_b[dx > 0.04 * height] = 1
            sides_b[dx < -0.04 * height] = 2
    names_or_empty = list(bone_names) if bone_names is not None else [""] * n
    neck_i = names_or_empty.index("首") if "首" in names_or_empty else None
    segs, seg_sides = [], []
    for b in range(n):
        if not drawn[b]:
            continue
        a = int(parents[b])
        guard = 0
        while a >= 0 and not drawn[a] and guard <= n:
            a = int(parents[a])
            guard += 1
        if a < 0 or guard > n:
            continue
        if neck_i is not None and "肩" in names_or_empty[b] and names_or_empty[a] in ("上半身", "上半身2"):
            # MMD puts 上半身 at the waist: a shoulder hung from it would draw a V-shaped torso.
            a = neck_i
        segs.append((b, a))
        # A segment belongs to a side when its child bone does (the shoulder link is the left's).
        seg_sides.append(int(sides_b[b]))
    segments = np.array(segs, dtype=np.int64).reshape(-1, 2)
    joints = np.unique(segments.reshape(-1)) if segments.size else np.flatnonzero(drawn)
    return FigureSpec(segments, np.array(seg_sides, dtype=np.int64), joints, head, neck)


def _head_centers(world: np.ndarray, spec: FigureSpec, radius: float) -> np.ndarray | None:
    """Centre of the head circle per frame, shape (n_frames, 3): ``radius`` above 頭 along 首 -> 頭."""
    if spec.head is None or spec.neck is None:
        return None
    d = world[:, spec.head] - world[:, spec.neck]
    norm = np.linalg.norm(d, axis=-1, keepdims=True)
    up = np.array([0.0, 1.0, 0.0])
    u = np.where(norm > 1e-9, d / np.maximum(norm, 1e-9), up)
    return world[:, spec.head] + u * radius


def _figure_height(world: np.ndarray, spec: FigureSpec) -> float:
    pts = world[:, spec.joints, 1] if spec.joints.size else world[..., 1]
    h = float(np.median(np.ptp(pts, axis=1))) if pts.size else 1.0
    return h if h > 1e-9 else 1.0


# ----------------------------------------------------------------------------------------------- beats
def beat_labels(times, beat_times=None, downbeat_times=None):
    """The beat and bar under each time.

    Parameters
    ----------
    times : array_like, shape (n,)
        Audio times in seconds.
    beat_times, downbeat_times : array_like, shape (n_beats,) / (n_downbeats,), optional
        Beat and downbeat times in seconds (audio time).

    Returns
    -------
    beat_in_bar : ndarray of int, shape (n,)
        1-based position of the last beat at or before the time in its bar (counted from the last
        downbeat; from the first beat when there are no downbeats); 0 before the first beat.
    bar : ndarray of int, shape (n,)
        1-based bar number (bar 1 starts at the first downbeat); 0 before it or without downbeats.
    since_beat : ndarray, shape (n,)
        Seconds since that beat (inf before the first beat).
    beats_in_bar : ndarray of int, shape (n,)
        How many beats the current bar has (from the downbeat grid; 0 when unknown).
    """
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    n = t.shape[0]
    beat_in_bar = np.zeros(n, dtype=np.int64)
    bar = np.zeros(n, dtype=np.int64)
    since = np.full(n, np.inf)
    beats_in_bar = np.zeros(n, dtype=np.int64)
    if beat_times is None or len(beat_times) == 0:
        return beat_in_bar, bar, since, beats_in_bar
    bt = np.sort(np.asarray(beat_times, dtype=np.float64).reshape(-1))
    eps = 1e-6
    k = np.searchsorted(bt, t + eps, side="right") - 1
    ok = k >= 0
    since[ok] = t[ok] - bt[k[ok]]
    if downbeat_times is not None and len(downbeat_times) > 0:
        db = np.sort(np.asarray(downbeat_times, dtype=np.float64).reshape(-1))
        # Beats per bar: the beats between consecutive downbeats (the last bar repeats the one before).
        first_beat_of_db = np.searchsorted(bt, db - eps, side="left")
        counts = np.diff(np.append(first_beat_of_db, len(bt)))
        if len(db) > 1:
            # The grid may stop inside the last bar: take its length from the bar before.
            counts[-1] = counts[-2]
        j = np.searchsorted(db, bt[np.maximum(k, 0)] + eps, side="right") - 1
        has_bar = ok & (j >= 0)
        bar[has_bar] = j[has_bar] + 1
        beat_in_bar[has_bar] = k[has_bar] - first_beat_of_db[j[has_bar]] + 1
        beats_in_bar[has_bar] = counts[j[has_bar]]
        pickup = ok & (j < 0)
        # A pickup beat before the first downbeat counts back from the downbeat (e.g. beats 3, 4).
        if np.any(pickup):
            meter = int(round(np.median(counts))) if counts.size else 4
            to_db = first_beat_of_db[0] - k[pickup]
            beat_in_bar[pickup] = np.maximum(meter - to_db + 1, 1)
            beats_in_bar[pickup] = meter
    else:
        beat_in_bar[ok] = k[ok] + 1
    return beat_in_bar, bar, since, beats_in_bar


# ----------------------------------------------------------------------------------------------- layout
def _view_limits(world: np.ndarray, views, heads: np.ndarray | None, radius: float, px_w: float, px_h: float):
    """Fixed axis limits for every view, one scale (units per pixel) for all, over the whole clip."""
    pts = world if heads is None else np.concatenate([world, heads[:, None, :]], axis=1)
    lo = np.nanmin(pts, axis=(0, 1))
    hi = np.nanmax(pts, axis=(0, 1))
    lo = lo - radius
    hi = hi + radius
    lo[1] = min(lo[1] + radius, 0.0)  # the feet need no head room; the floor is always in view
    hi[1] = max(hi[1], 0.0)
    span = np.maximum(hi - lo, 1e-6)
    margin = 0.06
    scale = 0.0
    for v in views:
        h, vv, _ = _VIEWS[v]
        scale = max(scale, span[h] * (1 + 2 * margin) / px_w, span[vv] * (1 + 2 * margin) / px_h)
    limits = []
    for v in views:
        h, vv, _ = _VIEWS[v]
        ch, cv = (lo[h] + hi[h]) / 2, (lo[vv] + hi[vv]) / 2
        if vv == 1:
            # Stand the figure on the bottom of the view: spare room goes to the sky, not under the floor.
            v0 = lo[1] - margin * span[1]
            vlim = (v0, v0 + scale * px_h)
        else:
            vlim = (cv - scale * px_h / 2, cv + scale * px_h / 2)
        limits.append(((ch - scale * px_w / 2, ch + scale * px_w / 2), vlim))
    return limits, scale


class _StickArtists:
    """The moving artists of one stick figure in one axes: three line collections, joints, head."""

    def __init__(self, ax, spec: FigureSpec, view: str, head_px: float, lw: float = 2.6, joint_size: float = 3.0):
        from matplotlib.collections import LineCollection

        self.ax = ax
        self.spec = spec
        self.h, self.v, self.sign = _VIEWS[view]
        self.collections = []
        # Draw order: in the side view (camera at +X) the model's left limbs are nearer, so on top.
        order = (2, 0, 1) if view == "side" else (0, 2, 1)
        colors = {0: CENTER_COLOR, 1: LEFT_COLOR, 2: RIGHT_COLOR}
        for z, side in enumerate(order):
            mask = spec.sides == side
            if not np.any(mask):
                continue
            lc = LineCollection([], colors=colors[side], linewidths=lw, capstyle="round",
                                joinstyle="round", zorder=3 + z, animated=True)
            ax.add_collection(lc)
            self.collections.append((lc, spec.segments[mask]))
        (self.joints,) = ax.plot([], [], "o", color=CENTER_COLOR, markersize=joint_size, zorder=7,
                                 animated=True)
        self.head = None
        if spec.head is not None and head_px > 0:
            ms = 2 * head_px * 72.0 / ax.figure.dpi
            (self.head,) = ax.plot([], [], "o", markersize=ms, markerfacecolor="#f4f4f4",
                                   markeredgecolor=CENTER_COLOR, markeredgewidth=lw * 0.8, zorder=8,
                                   animated=True)

    def artists(self):
        out = [lc for lc, _ in self.collections] + [self.joints]
        if self.head is not None:
            out.append(self.head)
        return out

    def update(self, pose: np.ndarray, head_center: np.ndarray | None):
        """Set the artists to one pose, shape (n_bones, 3) world coordinates."""
        xy = np.stack([self.sign * pose[:, self.h], pose[:, self.v]], axis=-1)
        for lc, segs in self.collections:
            lc.set_segments(xy[segs])
        j = xy[self.spec.joints]
        self.joints.set_data(j[:, 0], j[:, 1])
        if self.head is not None and head_center is not None:
            self.head.set_data([self.sign * head_center[self.h]], [head_center[self.v]])


def _style_axes(ax, view: str, limits, show_title: bool = True, fontsize: float = 9, inside: bool = False):
    (x0, x1), (y0, y1) = limits
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_autoscale_on(False)
    ax.set_facecolor(BACKGROUND)
    ax.set_xticks([])
    ax.set_yticks([])
    for s in ax.spines.values():
        s.set_color("#d0d0d0")
    if _VIEWS[view][1] == 1:
        ax.axhline(0.0, color=FLOOR_COLOR, linewidth=1.5, zorder=1)
        ax.axhspan(y0, 0.0, color="#f1f1f1", zorder=0)
    if show_title and inside:
        ax.text(0.5, 0.985, _VIEW_TITLES[view], transform=ax.transAxes, ha="center", va="top",
                fontsize=fontsize, color="#707070")
    elif show_title:
        ax.set_title(_VIEW_TITLES[view], fontsize=fontsize, color="#505050", pad=3)


# ----------------------------------------------------------------------------------------------- checks
def _check_inputs(world_positions, parents, fps, bone_names):
    world = np.asarray(world_positions, dtype=np.float64)
    if world.ndim != 3 or world.shape[2] != 3 or world.shape[0] < 1:
        raise ParameterError(f"world_positions must have shape (n_frames, n_bones, 3), got {world.shape}")
    parents = np.asarray(parents).reshape(-1)
    if parents.shape[0] != world.shape[1]:
        raise ParameterError(f"{parents.shape[0]} parents for {world.shape[1]} bones")
    if not np.all(np.isfinite(world)):
        raise ParameterError("world_positions contain NaN or inf")
    if not (np.isfinite(fps) and fps > 0):
        raise ParameterError(f"fps must be positive, got {fps}")
    if bone_names is not None and len(bone_names) != world.shape[1]:
        raise ParameterError(f"{len(bone_names)} bone names for {world.shape[1]} bones")
    return world, parents.astype(np.int64)


def output_kind(out_path) -> str:
    """``"mp4"``, ``"gif"`` or ``"png"`` from the extension; ParameterError for anything else."""
    ext = Path(out_path).suffix.lower()
    if ext not in EXTENSIONS:
        raise ParameterError(f"{out_path}: unsupported output type {ext or '(none)'!r}; "
                             f"use one of {', '.join(EXTENSIONS)}")
    return ext[1:]


def _even(n: float) -> int:
    return max(2, int(round(n / 2.0)) * 2)


def _clip_frames(n_frames: int, fps: float, start, end, out_fps: float):
    """Source frame index of every output frame and the output frames' times on the motion timeline."""
    duration = n_frames / fps
    t0 = 0.0 if start is None else float(start)
    t1 = duration if end is None else min(float(end), duration)
    if not np.isfinite(t0) or not np.isfinite(t1) or t0 < 0:
        raise ParameterError(f"start/end must be finite seconds >= 0, got start={start}, end={end}")
    if t0 >= duration:
        raise ParameterError(f"start {t0:.2f} s is past the end of the motion ({duration:.2f} s)")
    if t1 <= t0:
        raise ParameterError(f"end {t1:.2f} s must be after start {t0:.2f} s")
    n_out = max(1, int(np.floor((t1 - t0) * out_fps + 1e-9)))
    t = t0 + np.arange(n_out) / out_fps
    idx = np.clip(np.round(t * fps).astype(np.int64), 0, n_frames - 1)
    return idx, t


# ----------------------------------------------------------------------------------------------- render
def render(world_positions, parents, out_path, fps: float = 30.0, audio_path=None, audio_offset: float = 0.0,
           beat_times=None, downbeat_times=None, bar_numbers: bool = True, title: str = "",
           size=(960, 540), views=("front", "side"), start=None, end=None, bone_names=None,
           out_fps: float | None = None, n_sheet_frames: int = 12, first_frame: int = 0, inputs=(),
           quiet: bool | None = None):
    """Render a stick-figure preview of a dance.

    Parameters
    ----------
    world_positions : array_like, shape (n_frames, n_bones, 3)
        World bone positions in MMD units (Y up, the model faces -Z), sampled at ``fps``.
    parents : array_like of int, shape (n_bones,)
        Parent of each bone, -1 for roots.
    out_path : str or PathLike
        ``.mp4`` (H.264, with the song when ``audio_path`` is given), ``.gif`` or ``.png`` (a contact
        sheet of ``n_sheet_frames`` evenly spaced frames).
    fps : float
        Frame rate of ``world_positions`` (VMD: 30).
    audio_path : str or PathLike, optional
        The song, muxed into an .mp4 so that motion frame 0 plays with audio time ``audio_offset``.
    audio_offset : float
        Audio time in seconds of motion frame 0 (``-audio_start_frame / 30`` for a VMD made to start
        ``audio_start_frame`` frames before the song).
    beat_times, downbeat_times : array_like, shape (n_beats,) / (n_downbeats,), optional
        Beats and downbeats in audio time (seconds): drive the beat flash, the beat-in-bar counter and
        the bar number.
    bar_numbers : bool
        Show the bar number.
    title : str
        Shown at the top left.
    size : (int, int)
        Video frame size in pixels (rounded to even numbers for H.264).
    views : tuple of str
        Any of ``"front"``, ``"side"``, ``"top"``, drawn side by side.
    start, end : float, optional
        The clip, in seconds on the motion's timeline (motion frame f is at f / fps).
    first_frame : int
        The motion frame number of ``world_positions[0]`` (when a caller passes only part of a motion);
        labels, ``start``/``end`` and audio times stay on the whole motion's timeline.
    bone_names : list of str, optional
        MMD bone names of the bones: picks the body bones and the left/right colours.
    out_fps : float, optional
        Frame rate of the video (default ``fps``); e.g. 15 for a quicker preview.
    n_sheet_frames : int
        Frames on a .png contact sheet.
    inputs : iterable of paths
        Files that must not be overwritten (the motion, the song).
    quiet : bool, optional
        Suppress the progress bar.

    Returns
    -------
    Path
        ``out_path``.
    """
    kind = output_kind(out_path)
    world, parents = _check_inputs(world_positions, parents, fps, bone_names)
    views, (w, h), out_fps = check_options(views, size, fps if out_fps is None else out_fps)
    if audio_path is not None:
        ap = Path(audio_path)
        if not ap.is_file():
            raise InvalidFileError(ap, "audio file not found" if not ap.exists() else "not a file")
    all_inputs = list(inputs) + ([audio_path] if audio_path is not None else [])
    check_output_path(out_path, all_inputs)
    t_first = int(first_frame) / fps
    idx, t = _clip_frames(world.shape[0], fps, None if start is None else max(start - t_first, 0.0),
                          None if end is None else end - t_first, out_fps if kind != "png" else fps)
    t = t + t_first
    spec = figure_spec(parents, bone_names, world[idx[0]])
    if spec.segments.shape[0] == 0:
        raise ParameterError("the skeleton has no bone links to draw")
    clip = world[idx]
    audio_t = audio_offset + t
    labels = beat_labels(audio_t, beat_times, downbeat_times)
    ctx = dict(spec=spec, clip=clip, frames=idx + int(first_frame), times=t, audio_times=audio_t, labels=labels,
               bar_numbers=bar_numbers, title=title, views=views, fps=fps,
               show_song=audio_path is not None or audio_offset != 0.0)
    try:
        if kind == "png":
            _render_sheet(ctx, out_path, all_inputs, n_sheet_frames, w)
        else:
            _render_video(ctx, out_path, all_inputs, kind, (w, h), out_fps, audio_path, audio_offset + t[0],
                          quiet)
    except OSError as exc:
        if isinstance(exc, BrokenPipeError):
            raise
        raise ParameterError(f"{out_path}: cannot write: {exc.strerror or exc}") from None
    return Path(out_path)


def check_options(views=("front", "side"), size=(960, 540), out_fps: float = 30.0):
    """Validate the view list, frame size and frame rate of :func:`render`.

    Returns
    -------
    views : tuple of str
    size : (int, int)
        Rounded to even numbers (H.264 with 4:2:0 chroma needs them).
    out_fps : float
    """
    views = tuple(views)
    if not views or any(v not in _VIEWS for v in views):
        raise ParameterError(f"views must be some of {', '.join(_VIEWS)}, got {', '.join(views) or 'none'}")
    out_fps = float(out_fps)
    if not (np.isfinite(out_fps) and 0 < out_fps <= 120):
        raise ParameterError(f"frame rate must be in (0, 120] fps, got {out_fps}")
    w, h = _even(size[0]), _even(size[1])
    if not (64 <= w <= 7680 and 64 <= h <= 4320):
        raise ParameterError(f"size must be between 64x64 and 7680x4320 pixels, got {size[0]}x{size[1]}")
    return views, (w, h), out_fps


class _FrameDrawer:
    """One matplotlib figure that draws video frames by blitting the moving artists onto a background."""

    def __init__(self, ctx, size):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.lines import Line2D
        from matplotlib.patches import Rectangle

        self.ctx = ctx
        w, h = size
        dpi = 100.0
        self.fig = Figure(figsize=(w / dpi, h / dpi), dpi=dpi, facecolor=BACKGROUND)
        self.canvas = FigureCanvasAgg(self.fig)
        views = ctx["views"]
        nv = len(views)
        top, bottom, gap, side_m = 0.86, 0.03, 0.015, 0.01
        aw = (1 - 2 * side_m - gap * (nv - 1)) / nv
        self.axes = [self.fig.add_axes([side_m + i * (aw + gap), bottom, aw, top - bottom]) for i in range(nv)]
        px_w, px_h = aw * w, (top - bottom) * h
        spec, clip = ctx["spec"], ctx["clip"]
        self.radius = 0.075 * _figure_height(clip, spec)
        self.heads = _head_centers(clip, spec, self.radius)
        limits, scale = _view_limits(clip, views, self.heads, self.radius, px_w, px_h)
        fs = max(7.0, h / 54.0)
        for ax, v, lim in zip(self.axes, views, limits):
            _style_axes(ax, v, lim, fontsize=fs * 0.85)
        lw = max(1.5, h / 200.0)
        self.sticks = [_StickArtists(ax, spec, v, self.radius / scale, lw=lw, joint_size=lw * 1.2)
                       for ax, v in zip(self.axes, views)]
        # Legend of the side colours, in the first axes (static).
        handles = [Line2D([], [], color=LEFT_COLOR, lw=lw), Line2D([], [], color=RIGHT_COLOR, lw=lw)]
        self.axes[0].legend(handles, ["model's left", "model's right"], loc="upper left", fontsize=fs * 0.75,
                            frameon=False)
        # Header: title (static), time stamp, beat flash and counter (animated).
        title = displayable(ctx["title"])
        title = title if len(title) <= 36 else title[:35] + "…"
        self.fig.text(0.012, 0.93, title, fontsize=fs * 1.15, ha="left", va="center",
                      fontfamily=_text_family(),
                      color="#202020")
        # The flash lights a box behind the beat counter only, so it never hides static text.
        self.flash = Rectangle((0.30, 0.888), 0.32, 0.084, transform=self.fig.transFigure, color=FLASH_COLOR,
                               alpha=0.0, zorder=0, animated=True)
        self.fig.add_artist(self.flash)
        self.time_text = self.fig.text(0.988, 0.93, "", fontsize=fs, ha="right", va="center",
                                       color="#202020", family="monospace", animated=True)
        self.beat_text = self.fig.text(0.46, 0.93, "", fontsize=fs * 1.15, ha="center", va="center",
                                       color="#202020", weight="bold", animated=True)
        self.animated = [self.flash, self.time_text, self.beat_text]
        self.canvas.draw()
        self.background = self.canvas.copy_from_bbox(self.fig.bbox)
        self.size = self.canvas.get_width_height()

    def frame(self, i: int) -> np.ndarray:
        """RGB pixels of output frame ``i``, shape (h, w, 3) uint8 (a view of :meth:`frame_rgba`)."""
        return self.frame_rgba(i)[..., :3]

    def frame_rgba(self, i: int) -> np.ndarray:
        """RGBA pixels of output frame ``i``, shape (h, w, 4) uint8, valid until the next call."""
        ctx = self.ctx
        pose = ctx["clip"][i]
        head = None if self.heads is None else self.heads[i]
        self.canvas.restore_region(self.background)
        beat, bar, since, nb = (a[i] for a in ctx["labels"])
        if np.isfinite(since):
            strength = float(np.exp(-since / 0.12))
            self.flash.set_alpha(0.85 * strength if strength > 0.02 else 0.0)
            self.flash.set_color(DOWNBEAT_FLASH_COLOR if beat == 1 and bar > 0 else FLASH_COLOR)
            self.fig.draw_artist(self.flash)
        self.time_text.set_text(_time_label(ctx, i))
        self.fig.draw_artist(self.time_text)
        self.beat_text.set_text(_beat_label(beat, bar, nb, ctx["bar_numbers"]))
        self.fig.draw_artist(self.beat_text)
        for ax, st in zip(self.axes, self.sticks):
            st.update(pose, head)
            for a in st.artists():
                ax.draw_artist(a)
        return np.asarray(self.canvas.buffer_rgba())

    def close(self):
        self.fig.clear()


def _time_label(ctx, i: int) -> str:
    s = f"frame {int(ctx['frames'][i]):5d}  {ctx['times'][i]:7.2f} s"
    if ctx["show_song"]:
        s += f"  song {ctx['audio_times'][i]:7.2f} s"
    return s


def _beat_label(beat: int, bar: int, n_beats: int, bar_numbers: bool) -> str:
    if beat <= 0:
        return ""
    dots = ""
    if n_beats > 0:
        n = min(max(int(n_beats), int(beat)), 8)
        dots = "  " + " ".join("●" if k + 1 == beat else "○" for k in range(n))
    if bar > 0 and bar_numbers:
        return f"bar {bar}  beat {beat}{dots}"
    return f"beat {beat}{dots}"


def _ffmpeg_exe() -> str:
    try:
        import imageio_ffmpeg
    except ImportError as exc:  # pragma: no cover - a declared dependency
        raise GpchoreoError("video output needs the imageio-ffmpeg package") from exc
    return imageio_ffmpeg.get_ffmpeg_exe()


def _audio_args(audio_path, audio_start: float, duration: float):
    """ffmpeg input and filter arguments that put audio time ``audio_start`` at video time 0."""
    if audio_path is None:
        return [], []
    if audio_start >= 0:
        inp = ["-ss", f"{audio_start:.6f}", "-i", os.fspath(audio_path)]
        filt = "apad"
    else:
        # The motion starts before the song: delay the song by silence.
        ms = int(round(-audio_start * 1000.0))
        inp = ["-i", os.fspath(audio_path)]
        filt = f"adelay=delays={ms}:all=1,apad"
    out = ["-map", "0:v:0", "-map", "1:a:0", "-af", filt, "-c:a", "aac", "-b:a", "160k"]
    return inp, out


def _gif_palette(drawer: _FrameDrawer, n_frames: int, tmpdir: str, exe: str) -> str:
    """A 256-colour palette from a few sample frames (palettegen on the whole stream would buffer it all)."""
    ctx = drawer.ctx
    since = ctx["labels"][2]
    picks = list(np.linspace(0, n_frames - 1, min(6, n_frames)).round().astype(int))
    flashing = np.flatnonzero(since < 0.02)
    if flashing.size:
        picks.append(int(flashing[0]))
    sample = np.concatenate([drawer.frame(i).copy() for i in picks], axis=0)
    raw = os.path.join(tmpdir, "sample.rgb")
    pal = os.path.join(tmpdir, "palette.png")
    sample.tofile(raw)
    h, w = sample.shape[:2]
    cmd = [exe, "-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24",
           "-s", f"{w}x{h}", "-i", raw, "-vf", "palettegen=max_colors=256:reserve_transparent=0",
           "-frames:v", "1", pal]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        raise GpchoreoError(f"ffmpeg could not make a GIF palette: {_last_line(res.stderr)}")
    return pal


def _readable(path) -> None:
    """Give a finished temporary output the usual file mode (mkstemp makes it owner-only)."""
    umask = os.umask(0)
    os.umask(umask)
    with contextlib.suppress(OSError):
        os.chmod(path, 0o666 & ~umask)


def _last_line(text: str) -> str:
    lines = [ln.strip() for ln in (text or "").splitlines() if ln.strip()]
    return lines[-1] if lines else "no message"


def pipe_frames(cmd, frames, out_path, log_dir) -> None:
    """Run ffmpeg ``cmd`` (reading ``pipe:0``) and write each bytes-like of ``frames`` to it.

    Raises GpchoreoError naming ``out_path`` with ffmpeg's last message line when it fails; its log goes
    to a file in ``log_dir`` (a pipe could fill up and stall it).
    """
    with open(os.path.join(log_dir, "ffmpeg.log"), "w+") as err:
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=err)
        try:
            for chunk in frames:
                proc.stdin.write(chunk)
            proc.stdin.close()
            rc = proc.wait()
        except BrokenPipeError:
            rc = proc.wait()
        except BaseException:
            proc.kill()
            proc.wait()
            raise
        if rc != 0:
            err.seek(0)
            raise GpchoreoError(f"{out_path}: ffmpeg failed: {_last_line(err.read())}")


def _render_video(ctx, out_path, inputs, kind, size, out_fps, audio_path, audio_start, quiet):
    exe = _ffmpeg_exe()
    drawer = _FrameDrawer(ctx, size)
    w, h = drawer.size
    n = len(ctx["frames"])
    duration = n / out_fps
    with contextlib.ExitStack() as stack:
        tmpdir = stack.enter_context(tempfile.TemporaryDirectory(prefix="gpchoreo-preview-"))
        tmp = stack.enter_context(atomic_path(out_path, inputs))
        # RGBA straight from Agg's buffer: no per-frame copy to drop the alpha channel.
        cmd = [exe, "-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgba",
               "-s", f"{w}x{h}", "-framerate", f"{out_fps:.6f}", "-i", "pipe:0"]
        if kind == "mp4":
            a_in, a_out = _audio_args(audio_path, audio_start, duration)
            cmd += a_in + a_out
            cmd += ["-c:v", "libx264", "-preset", "veryfast", "-crf", "23", "-pix_fmt", "yuv420p",
                    "-movflags", "+faststart", "-t", f"{duration:.6f}", "-f", "mp4", os.fspath(tmp)]
        else:
            pal = _gif_palette(drawer, n, tmpdir, exe)
            cmd += ["-i", pal, "-lavfi", "[0:v][1:v]paletteuse=dither=bayer:bayer_scale=4", "-loop", "0",
                    "-f", "gif", os.fspath(tmp)]
        try:
            frames = (drawer.frame_rgba(i).data
                      for i in progress(range(n), total=n, desc="preview", unit="frame", quiet=quiet))
            pipe_frames(cmd, frames, out_path, tmpdir)
        finally:
            drawer.close()
        _readable(tmp)


def _render_sheet(ctx, out_path, inputs, n_cells: int, width: int):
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
    radius = 0.075 * _figure_height(clip, spec)
    heads = _head_centers(clip, spec, radius)
    limits, scale = _view_limits(clip, views, heads, radius, panel_w - 6, panel_h - 6)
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
            _style_axes(ax, v, limits[vi], show_title=(r == 0), fontsize=7, inside=True)
            st = _StickArtists(ax, spec, v, radius / scale, lw=2.0, joint_size=2.5)
            for a in st.artists():
                a.set_animated(False)
            st.update(clip[fi], None if heads is None else heads[fi])
        beat, bar, _, nb = (a[fi] for a in ctx["labels"])
        text = f"frame {int(ctx['frames'][fi])}  {ctx['times'][fi]:.2f} s"
        if ctx["show_song"]:
            text += f"  (song {ctx['audio_times'][fi]:.2f} s)"
        bl = _beat_label(beat, bar, 0, ctx["bar_numbers"])
        if bl:
            text += f"\n{bl}"
        fig.text((x0 + len(views) * panel_w / 2) / fig_w, (y_top - label_h / 2) / fig_h, text,
                 ha="center", va="center", fontsize=8.5, color="#202020")
    with atomic_path(out_path, inputs) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi, facecolor=BACKGROUND)
        _readable(tmp)
    fig.clear()


# ----------------------------------------------------------------------------------------------- strips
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
    radius = 0.075 * _figure_height(allp, spec)
    n_cols = max(a.shape[0] for a in arrs)
    # Each row's figures are centred on the row's mean horizontal position, so sideways travel within a
    # move still shows; the spacing fits the widest figure of all.
    centred = [a - np.array([a[:, spec.joints, 0].mean(), 0.0, 0.0]) for a in arrs]
    half_w = max(float(np.abs(c[:, spec.joints, 0]).max()) for c in centred) + radius
    spacing = 2 * half_w * 1.15
    ylo = min(0.0, float(allp[..., 1].min()) - radius) - 0.05 * radius
    heads_all = [_head_centers(c, spec, radius) for c in centred]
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
            st = _StickArtists(ax, spec, "front", radius * px_per_unit, lw=1.8, joint_size=2.0)
            for a in st.artists():
                a.set_animated(False)
            st.update(c[k] + off, None if hh is None else hh[k] + off)
        if row_labels is not None:
            fig.text(8 / fig_w, (y0 + row_h / 2) / fig_h, displayable(str(row_labels[r])), ha="left",
                     va="center", fontfamily=_text_family(),
                     fontsize=9)
    with atomic_path(out_path, inputs) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi, facecolor=BACKGROUND)
        _readable(tmp)
    fig.clear()
    return Path(out_path)


# ----------------------------------------------------------------------------------------------- motions
def render_dance_preview(motion, out_path, audio_path=None, audio_start_frame: int = 0, grid=None,
                         model_path=None, skeleton=None, start=None, end=None, out_fps=None, size=(960, 540),
                         views=("front", "side"), title=None, ik: bool = True, n_sheet_frames: int = 12,
                         inputs=(), quiet: bool | None = None):
    """Preview a :class:`~gpchoreo.body.motion.Motion`: forward kinematics (with leg IK), then :func:`render`.

    Parameters
    ----------
    motion : Motion
        The dance (VMD semantics, 30 fps).
    out_path : str or PathLike
        ``.mp4``, ``.gif`` or ``.png``.
    audio_path : str or PathLike, optional
        The song, muxed into an .mp4.
    audio_start_frame : int
        The motion frame at which the song starts: motion frame f plays at audio time
        ``(f - audio_start_frame) / fps``.
    grid : BeatGrid, optional
        Beats in audio time (seconds) for the beat counter and bar numbers.
    model_path : str or PathLike, optional
        A .pmx/.pmd model for the skeleton; ``skeleton`` gives one directly; default: the standard
        skeleton.
    start, end : float, optional
        The clip in seconds on the motion's timeline; kinematics are solved for the clip only.
    out_fps, size, views, n_sheet_frames, quiet
        As in :func:`render`.
    title : str, optional
        Default: the model's file name, if any.
    ik : bool
        Solve leg IK.
    inputs : iterable of paths
        Files that must not be overwritten.

    Returns
    -------
    Path
    """
    from ..body.skeleton import forward_kinematics, standard_skeleton

    output_kind(out_path)
    views, size, fr = check_options(views, size, motion.fps if out_fps is None else out_fps)
    all_inputs = list(inputs) + [p for p in (audio_path, model_path) if p is not None]
    check_output_path(out_path, all_inputs)
    if skeleton is None:
        if model_path is not None:
            from ..body.skeleton import load_skeleton

            skeleton = load_skeleton(model_path)
        else:
            skeleton = standard_skeleton()
    n = motion.n_frames
    if n < 1:
        raise ParameterError("the motion has no frames")
    for name, value in (("--start", start), ("--end", end)):
        if value is not None and not (math.isfinite(value) and value >= 0):
            raise ParameterError(f"{name} must be finite seconds >= 0, got {value}")
    f0 = 0 if start is None else int(np.floor(max(0.0, float(start)) * motion.fps))
    f1 = n if end is None else int(min(n, np.ceil(float(end) * motion.fps) + 1))
    if f0 >= n:
        raise ParameterError(f"start {start} s is past the end of the motion ({motion.duration:.2f} s)")
    if f1 <= f0:
        raise ParameterError(f"end {end} s must be after start {start} s")
    # Solve the kinematics of the clip only: IK is the slow part of a long dance.
    world, _ = forward_kinematics(motion.frames(f0, f1), skeleton, ik=ik)
    if title is None:
        title = f"{Path(model_path).name}" if model_path is not None else ""
    return render(world, skeleton.parents, out_path, fps=motion.fps, audio_path=audio_path,
                  audio_offset=-audio_start_frame / motion.fps,
                  beat_times=None if grid is None else grid.times,
                  downbeat_times=None if grid is None else grid.downbeats, title=title, size=size,
                  views=views, start=start, end=end, bone_names=list(skeleton.names), out_fps=fr,
                  n_sheet_frames=n_sheet_frames, first_frame=f0, inputs=inputs, quiet=quiet)
