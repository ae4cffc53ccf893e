"""How a camera films a dance: its cuts against the music, and whether the dancer stays on screen.

Cuts: a cut is a pair of camera keys on adjacent frames (MMD jumps there instead of moving); a run of
adjacent pairs (keys on frames 10, 11, 12) counts once, at its second key. Shots run from one cut to the
next (the first from the first key, the last to the last key). A cut is on a beat when it lies within
2 frames of a beat of the grid (motion frame = audio time * 30 + audio_start_frame); the chance rate is the
share of all frames of the camera's span that lie that close to a beat, what cuts placed at random would score.

``in_frame``: the share of frames in which at least one of the head (頭), the upper and lower body (上半身,
下半身), the wrists and the ankles projects inside a 16:9 image of MMD's camera at that frame (target,
rotation, distance and vertical field of view, with their interpolation curves:
:func:`gpchoreo.body.camera.camera_at`). ``head_in_frame`` is the same for the head alone.
"""

from __future__ import annotations

import numpy as np

from ..body.camera import VMD_FPS, camera_at, camera_keys_sorted, inside, project

__all__ = ["CAMERA_METRICS", "IN_FRAME_BONES", "camera_statistics", "cut_frames", "in_frame", "format_camera"]

IN_FRAME_BONES = ("頭", "上半身", "下半身", "左手首", "右手首", "左足首", "右足首")
NEAR_BEAT = 2  # frames

CAMERA_METRICS = {
    "keys": "camera keys",
    "cuts": "cuts (pairs of keys on adjacent frames; a run counts once)",
    "shot_median_s": "median shot, seconds",
    "shot_median_bars": "median shot, bars",
    "shot_p10_s": "10th percentile shot, seconds",
    "shot_p90_s": "90th percentile shot, seconds",
    "cuts_on_beat": "share of cuts within 2 frames of a beat",
    "cuts_on_beat_chance": "the same for a frame drawn at random",
    "cuts_on_downbeat": "share of cuts within 2 frames of a downbeat",
    "cuts_on_downbeat_chance": "the same for a frame drawn at random",
    "fov_min": "smallest field of view, degrees",
    "fov_max": "largest field of view, degrees",
    "in_frame": "share of frames with the head, body, a wrist or an ankle on screen (16:9)",
    "head_in_frame": "share of frames with the head on screen",
}


def cut_frames(keys) -> np.ndarray:
    """Frames (n_cuts,) at which the camera cuts: the second key of each run of adjacent-frame keys."""
    f = camera_keys_sorted(keys)["frame"].astype(np.int64)
    adjacent = np.diff(f) == 1
    starts = adjacent & ~np.concatenate([[False], adjacent[:-1]])
    return f[1:][starts]


def _near(frames, targets, tol: int) -> np.ndarray:
    if len(targets) == 0:
        return np.zeros(len(frames), dtype=bool)
    t = np.sort(np.asarray(targets))
    i = np.clip(np.searchsorted(t, frames), 1, len(t) - 1) if len(t) > 1 else np.zeros(len(frames), int)
    d = np.minimum(np.abs(frames - t[i]), np.abs(frames - t[np.maximum(i - 1, 0)]))
    return d <= tol


def _near_share(lo: int, hi: int, targets, tol: int) -> float:
    """Share of the frames lo..hi within ``tol`` of a target, from the intervals' union (no per-frame array: a
    hostile camera may put a key at frame 4e9)."""
    t = np.sort(np.asarray(targets, dtype=np.int64))
    a, b = np.maximum(t - tol, lo), np.minimum(t + tol, hi)
    ok = a <= b
    a, b = a[ok], b[ok]
    if a.size == 0:
        return 0.0
    covered = int(np.sum(b - a + 1)) - int(np.sum(np.maximum(b[:-1] - a[1:] + 1, 0)))
    return covered / float(hi - lo + 1)


def in_frame(keys, world, names, aspect: float = 16 / 9) -> tuple[float, float]:
    """``(in_frame, head_in_frame)`` of a camera over a posed dance.

    Parameters
    ----------
    keys : structured ndarray of CAMERA_DTYPE
    world : ndarray, shape (n_frames, n_bones, 3)
        World positions (MMD space) of ``names`` at frames 0..n_frames-1.
    names : sequence of str
        Bone names of ``world``'s second axis; the :data:`IN_FRAME_BONES` among them are checked.
    """
    idx = [i for i, n in enumerate(names) if n in IN_FRAME_BONES]
    if not idx:
        return float("nan"), float("nan")
    cam = camera_at(keys, np.arange(world.shape[0]) / VMD_FPS)
    xy, depth = project(cam, world[:, idx], aspect)
    seen = inside(xy, depth)
    head = [k for k, i in enumerate(idx) if names[i] == "頭"]
    head_share = float(seen[:, head[0]].mean()) if head else float("nan")
    return float(seen.any(axis=1).mean()), head_share


def camera_statistics(keys, grid=None, audio_start_frame: int = 0, world=None, names=()) -> dict:
    """The shot statistics of a camera (see the module notes), and in_frame when ``world`` is given.

    Parameters
    ----------
    keys : structured ndarray of CAMERA_DTYPE
    grid : BeatGrid, optional
        The song's beats (audio seconds); without it the beat shares are NaN.
    audio_start_frame : int
        The motion frame at which the song starts.
    world, names
        As :func:`in_frame`.

    Returns
    -------
    dict
        The keys of :data:`CAMERA_METRICS`.
    """
    k = camera_keys_sorted(keys)
    frames = k["frame"].astype(np.int64)
    cuts = cut_frames(k)
    bounds = np.concatenate([[frames[0]], cuts, [frames[-1]]])
    shots = np.diff(bounds)
    shots = shots[shots > 0] / VMD_FPS
    out = {"keys": int(len(keys)), "cuts": int(len(cuts))}
    nan = float("nan")
    bar = nan
    beat_f = down_f = np.zeros(0, dtype=np.int64)
    if grid is not None and len(grid) > 1:
        beat_f = np.rint(np.asarray(grid.times) * VMD_FPS).astype(np.int64) + int(audio_start_frame)
        down_f = np.rint(np.asarray(grid.downbeats) * VMD_FPS).astype(np.int64) + int(audio_start_frame)
        bars = np.diff(np.asarray(grid.bars), axis=1).reshape(-1)
        bar = float(np.median(bars)) if bars.size else grid.period * grid.meter
    med = float(np.median(shots)) if shots.size else nan
    out.update(shot_median_s=med, shot_median_bars=med / bar if np.isfinite(bar) else nan,
               shot_p10_s=float(np.percentile(shots, 10)) if shots.size else nan,
               shot_p90_s=float(np.percentile(shots, 90)) if shots.size else nan)
    for name, targets in (("cuts_on_beat", beat_f), ("cuts_on_downbeat", down_f)):
        if grid is None:
            out[name] = out[name + "_chance"] = nan
            continue
        out[name] = float(_near(cuts, targets, NEAR_BEAT).mean()) if len(cuts) else nan
        out[name + "_chance"] = _near_share(int(frames[0]), int(frames[-1]), targets, NEAR_BEAT)
    out["fov_min"] = int(k["view_angle"].min())
    out["fov_max"] = int(k["view_angle"].max())
    if world is not None:
        out["in_frame"], out["head_in_frame"] = in_frame(k, world, list(names))
    return out


def format_camera(stats: dict) -> str:
    """The statistics as aligned lines: name, value, what it means."""
    lines = []
    for name, desc in CAMERA_METRICS.items():
        if name not in stats:
            continue
        v = stats[name]
        text = f"{v:d}" if isinstance(v, (int, np.integer)) else f"{v:.3f}"
        lines.append(f"{name:<24}{text:>10}  {desc}")
    return "\n".join(lines)
