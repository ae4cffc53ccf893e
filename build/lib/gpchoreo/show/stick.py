"""The stick figure: which bones it draws, its left/right colours, the views and their fixed limits, and
the matplotlib artists that draw one pose (shared by the video, the contact sheet and the pose strips).

Input is always world bone positions in MMD space (Y up, left-handed, the model faces -Z), as
:func:`gpchoreo.body.kinematics.forward_kinematics` returns them, plus each bone's parent index. Views:

- ``"front"``: the camera stands in front of the model (at -Z) looking at it. Horizontal = +X to the
  right, vertical = +Y. MMD is left-handed, so the model's *left* side (bones named 左...) appears on the
  viewer's *right*, as in MMD's front camera.
- ``"side"``: the camera stands at the model's left (+X) looking towards -X. Horizontal = +Z to the
  right, so the model faces the viewer's left.
- ``"top"``: the camera looks down. Horizontal = +X, vertical = +Z (the model's front is at the bottom).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ..body.bones import ALIASES
from ..errors import ParameterError

#: Colours: the model's left side, its right side, the centre line (spine, head), the floor.
LEFT_COLOR = "#1f77d4"
RIGHT_COLOR = "#e0402a"
CENTER_COLOR = "#303030"
FLOOR_COLOR = "#8a8a8a"
BACKGROUND = "#ffffff"
FLASH_COLOR = "#ffd84a"
DOWNBEAT_FLASH_COLOR = "#ff9d2e"

# (horizontal axis, vertical axis, sign of horizontal) of each view, in MMD world coordinates.
VIEWS = {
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


# ----------------------------------------------------------------------------------------------- bones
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


def head_centers(world: np.ndarray, spec: FigureSpec, radius: float) -> np.ndarray | None:
    """Centre of the head circle per frame, shape (n_frames, 3): ``radius`` above 頭 along 首 -> 頭."""
    if spec.head is None or spec.neck is None:
        return None
    d = world[:, spec.head] - world[:, spec.neck]
    norm = np.linalg.norm(d, axis=-1, keepdims=True)
    up = np.array([0.0, 1.0, 0.0])
    u = np.where(norm > 1e-9, d / np.maximum(norm, 1e-9), up)
    return world[:, spec.head] + u * radius


def figure_height(world: np.ndarray, spec: FigureSpec) -> float:
    pts = world[:, spec.joints, 1] if spec.joints.size else world[..., 1]
    h = float(np.median(np.ptp(pts, axis=1))) if pts.size else 1.0
    return h if h > 1e-9 else 1.0


# ----------------------------------------------------------------------------------------------- layout
def view_limits(world: np.ndarray, views, heads: np.ndarray | None, radius: float, px_w: float, px_h: float):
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
        h, vv, _ = VIEWS[v]
        scale = max(scale, span[h] * (1 + 2 * margin) / px_w, span[vv] * (1 + 2 * margin) / px_h)
    limits = []
    for v in views:
        h, vv, _ = VIEWS[v]
        ch, cv = (lo[h] + hi[h]) / 2, (lo[vv] + hi[vv]) / 2
        if vv == 1:
            # Stand the figure on the bottom of the view: spare room goes to the sky, not under the floor.
            v0 = lo[1] - margin * span[1]
            vlim = (v0, v0 + scale * px_h)
        else:
            vlim = (cv - scale * px_h / 2, cv + scale * px_h / 2)
        limits.append(((ch - scale * px_w / 2, ch + scale * px_w / 2), vlim))
    return limits, scale


class StickArtists:
    """The moving artists of one stick figure in one axes: three line collections, joints, head."""

    def __init__(self, ax, spec: FigureSpec, view: str, head_px: float, lw: float = 2.6, joint_size: float = 3.0):
        from matplotlib.collections import LineCollection

        self.ax = ax
        self.spec = spec
        self.h, self.v, self.sign = VIEWS[view]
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


def style_axes(ax, view: str, limits, show_title: bool = True, fontsize: float = 9, inside: bool = False):
    (x0, x1), (y0, y1) = limits
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_autoscale_on(False)
    ax.set_facecolor(BACKGROUND)
    ax.set_xticks([])
    ax.set_yticks([])
    for s in ax.spines.values():
        s.set_color("#d0d0d0")
    if VIEWS[view][1] == 1:
        ax.axhline(0.0, color=FLOOR_COLOR, linewidth=1.5, zorder=1)
        ax.axhspan(y0, 0.0, color="#f1f1f1", zorder=0)
    if show_title and inside:
        ax.text(0.5, 0.985, _VIEW_TITLES[view], transform=ax.transAxes, ha="center", va="top",
                fontsize=fontsize, color="#707070")
    elif show_title:
        ax.set_title(_VIEW_TITLES[view], fontsize=fontsize, color="#505050", pad=3)

