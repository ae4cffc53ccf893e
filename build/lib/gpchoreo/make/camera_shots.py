"""Which shots a camera films, and when it cuts: the shot plan, from the beat grid, the density and the repeats.

Cuts fall on beats. A bar's density (its music and the dance's speed, ranked over the song) sets how often:
calm bars are held two to a shot, ordinary bars get one shot from their downbeat, dense bars two (a half-bar
cut, now and then a last-beat one), the densest now and then a burst of three; now and then a cut comes a beat
late for variety. A bar whose music
repeats an earlier bar (``music/structure.py``) is cut like that bar and filmed with the same kinds of shot,
varied: side views change side, orbits change direction, the angle moves a little.

Each shot has a kind (:data:`KINDS`: full body, knees up, waist up, face close-up, low and high angles, side
views, each framed on the bones that matter, with a field of view drawn from the kind's range) and a move
(follow, orbit, push in, pull out, zoom in); the framing and
the keys are made in ``make/camera.py``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

__all__ = ["KINDS", "Kind", "Shot", "plan_shots"]


@dataclass(frozen=True)
class Kind:
    """A kind of shot.

    Attributes
    ----------
    bones : tuple of str
        Framed whole in every frame: "head" is the head with its top, "feet" the ankles down to the floor;
        other names are bones.
    fov : (int, int)
        Range of the vertical field of view, degrees (wide angles come closer, long lenses stand back).
    elevation : (float, float)
        Range of the camera's height angle, degrees (positive: from above, looking down).
    yaw : (float, float)
        Range of |yaw| from the dancer's front, degrees (the side is drawn at random).
    margin : float
        Share of the half-image kept free around the framed points.
    """

    bones: tuple
    fov: tuple
    elevation: tuple
    yaw: tuple
    margin: float


KINDS = {
    "full": Kind(("head", "feet", "左手首", "右手首"), (24, 40), (2.0, 8.0), (0.0, 25.0), 0.08),
    "knees": Kind(("head", "左ひざ", "右ひざ"), (20, 34), (0.0, 6.0), (0.0, 30.0), 0.08),
    "waist": Kind(("head", "上半身", "下半身"), (16, 30), (0.0, 8.0), (0.0, 30.0), 0.12),
    "face": Kind(("head", "首"), (10, 22), (-2.0, 6.0), (0.0, 15.0), 0.25),
    "low": Kind(("head", "feet"), (36, 52), (-16.0, -9.0), (0.0, 30.0), 0.08),
    "high": Kind(("head", "feet"), (28, 40), (28.0, 40.0), (0.0, 30.0), 0.08),
    "side": Kind(("head", "feet"), (24, 36), (2.0, 8.0), (65.0, 95.0), 0.08),
}

#: Bars ranked this dense or denser get two shots, mostly; the densest now and then three.
DENSE = 0.8
BURST = 0.93

MOVES = ("follow", "orbit", "push", "pull", "zoom")

# Kind weights by shot length (beats <= a half bar, one bar, longer).
_WEIGHTS = {
    "short": {"face": 0.22, "waist": 0.24, "knees": 0.16, "low": 0.14, "side": 0.12, "full": 0.12},
    "bar": {"full": 0.2, "knees": 0.18, "waist": 0.18, "face": 0.14, "low": 0.1, "high": 0.1, "side": 0.1},
    "long": {"full": 0.33, "waist": 0.17, "high": 0.14, "side": 0.15, "knees": 0.15, "face": 0.06},
}
_MOVE_WEIGHTS = {"follow": 0.3, "orbit": 0.32, "push": 0.16, "pull": 0.1, "zoom": 0.12}


@dataclass(frozen=True)
class Shot:
    """One shot: frames [start, end) on the motion's timeline.

    Attributes
    ----------
    start, end : int
        Frames; the camera cuts to this shot at ``start``.
    kind : str
        A key of :data:`KINDS`.
    move : str
        follow (the target follows the dancer), orbit (the yaw turns by ``orbit``), push (in) or pull (out) by
        ``push``, zoom (the field of view narrows by ``zoom``).
    yaw : float
        Degrees from the dancer's front (positive: the camera to the dancer's left).
    elevation : float
        Degrees (positive: from above).
    orbit : float
        Yaw turned over the shot, degrees.
    push : float
        Distance at the end over the distance at the start.
    fov : int
        Vertical field of view at the start, degrees.
    zoom : float
        Field of view at the end over the field of view at the start.
    source : int or None
        The shot this one repeats (its index), for repeated music.
    """

    start: int
    end: int
    kind: str
    move: str = "follow"
    yaw: float = 0.0
    elevation: float = 5.0
    orbit: float = 0.0
    push: float = 1.0
    fov: int = 30
    zoom: float = 1.0
    source: int | None = None


def _bar_cuts(meter: int, rank: float, calm_second: bool, rng) -> list[int]:
    """Beat offsets (within the bar) where shots start."""
    if rank < 0.25 and calm_second:
        return []
    if rank < DENSE:
        cuts = [0] + ([meter // 2] if meter >= 4 and rng.random() < 0.1 else [])
    else:
        r = rng.random()
        if rank >= BURST and meter >= 4 and r < 0.35:   # a burst of quick cuts on the densest bars
            cuts = [0, meter // 2, meter - 1]
        elif r < 0.5 and meter >= 2:
            cuts = [0, max(1, meter // 2)]
        elif r < 0.7 and meter >= 3:
            cuts = [0, meter - 1]
        else:
            cuts = [0]
    if rng.random() < 0.12 and meter >= 3:   # a cut a beat late, now and then
        cuts[0] = 1 if 1 not in cuts else cuts[0]
    return sorted(set(cuts))


def _pick(weights: dict, rng, avoid=None) -> str:
    names = [k for k in weights if k != avoid]
    p = np.array([weights[k] for k in names])
    return names[int(rng.choice(len(names), p=p / p.sum()))]


def _new_shot(start, end, beats, meter, dense, rng, prev_kind) -> Shot:
    length = beats / max(meter, 1)
    table = _WEIGHTS["short" if length <= 0.5 else "bar" if length <= 1.01 else "long"]
    if dense:  # fast moves: fewer face close-ups
        table = {**table, "face": table.get("face", 0.0) * 0.4}
    kind = "full" if prev_kind is None else _pick(table, rng, avoid=prev_kind)
    k = KINDS[kind]
    move = _pick(_MOVE_WEIGHTS, rng) if prev_kind is not None else "push"
    yaw = float(rng.uniform(*k.yaw)) * (1 if rng.random() < 0.5 else -1)
    # an orbit turns towards the front and past it; a close-up's only a little (the face stays in view)
    swing = (5.0, 15.0) if kind == "face" else (15.0, 40.0)
    orbit = float(rng.uniform(*swing) * np.sign(-yaw or 1.0)) if move == "orbit" else 0.0
    push = {"push": float(rng.uniform(0.7, 0.85)), "pull": float(rng.uniform(1.15, 1.35))}.get(move, 1.0)
    zoom = float(rng.uniform(0.6, 0.8)) if move == "zoom" else 1.0
    fov = int(rng.integers(k.fov[0], k.fov[1] + 1))
    return Shot(int(start), int(end), kind, move, yaw, float(rng.uniform(*k.elevation)), orbit, push, fov, zoom)


def _vary(src: Shot, start: int, end: int, rng) -> Shot:
    """The shot of repeated music: the same kind and move, mirrored or nudged."""
    flip = -1.0 if src.kind == "side" or rng.random() < 0.5 else 1.0
    lo, hi = KINDS[src.kind].yaw
    yaw = float(np.clip(abs(src.yaw) + rng.uniform(-8.0, 8.0), lo, hi)) * np.sign(src.yaw or 1.0) * flip
    return replace(src, start=int(start), end=int(end), yaw=yaw, orbit=-src.orbit if flip < 0 else src.orbit)


def plan_shots(beat_frames, bar_starts, meter: int, bar_rank, n_frames: int, rng, repeats=None) -> list[Shot]:
    """The shots of a camera.

    Parameters
    ----------
    beat_frames : ndarray of int, shape (n_beats,)
        Every beat's frame on the motion's timeline, increasing.
    bar_starts : ndarray of int, shape (n_bars,)
        Index into ``beat_frames`` of every bar's downbeat.
    meter : int
        Beats per bar.
    bar_rank : ndarray, shape (n_bars,)
        Each bar's density ranked over the song, 0 (calmest) .. 1.
    n_frames : int
        Frames of the dance; the shots cover [0, n_frames).
    rng : numpy.random.Generator
    repeats : dict of int -> int, optional
        Bar j -> the earlier bar whose music it repeats.

    Returns
    -------
    list of Shot
        In time order, each starting where the last ends.
    """
    repeats = repeats or {}
    beat_frames = np.asarray(beat_frames, dtype=np.int64)
    n_bars = len(bar_starts)
    per_bar: list[list[int]] = []
    calm_second = False
    for b in range(n_bars):
        src = repeats.get(b)
        if src is not None and src < b:
            cuts = per_bar[src]
        else:
            cuts = _bar_cuts(meter, float(bar_rank[b]), calm_second, rng)
        calm_second = (bar_rank[b] < 0.25) and bool(cuts) and not calm_second
        per_bar.append(cuts)
    # cut frames and the bar (and cut slot) each comes from
    starts, origin = [0], [None]
    for b, cuts in enumerate(per_bar):
        end_beat = bar_starts[b + 1] if b + 1 < n_bars else len(beat_frames)
        for j, c in enumerate(cuts):
            i = bar_starts[b] + c
            if i < end_beat and 0 < beat_frames[i] < n_frames:
                starts.append(int(beat_frames[i]))
                origin.append((b, j))
    starts, origin = _drop_short(starts, origin, min_frames=8)
    bounds = starts + [int(n_frames)]
    period = float(np.median(np.diff(beat_frames))) if len(beat_frames) > 1 else 15.0
    shots: list[Shot] = []
    first_of: dict = {}
    rank_of = np.asarray(bar_rank, dtype=float)
    for s, (a, e, org) in enumerate(zip(bounds[:-1], bounds[1:], origin)):
        beats = (e - a) / period
        bar = org[0] if org else 0
        src_bar = repeats.get(bar) if org else None
        src = first_of.get((src_bar, org[1])) if src_bar is not None else None
        if src is not None:
            shot = replace(_vary(shots[src], a, e, rng), source=src)
        else:
            dense = bool(n_bars and rank_of[min(bar, n_bars - 1)] >= DENSE)
            shot = _new_shot(a, e, beats, meter, dense, rng, shots[-1].kind if shots else None)
        if org is not None:
            first_of.setdefault(org, s)
        shots.append(shot)
    return shots


def _drop_short(starts, origin, min_frames: int):
    keep_s, keep_o = [starts[0]], [origin[0]]
    for s, o in zip(starts[1:], origin[1:]):
        if s - keep_s[-1] >= min_frames:
            keep_s.append(s)
            keep_o.append(o)
    return keep_s, keep_o
