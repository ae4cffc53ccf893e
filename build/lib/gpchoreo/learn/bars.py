"""Cutting an encoded motion into musical bars: frame phases and bar-normalised poses."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..music.beatgrid import BeatGrid


@dataclass
class Bar:
    """One full bar of a training motion.

    Attributes
    ----------
    index : int
        Bar number in the motion's grid (0-based).
    start, end : float
        Bar start and end, seconds of motion time.
    phases : ndarray, shape (n,)
        Bar phase of each frame in [0, 1).
    poses : ndarray, shape (n, n_dims)
        Encoded poses, horizontal positions relative to the bar's mean centre.
    change : ndarray, shape (n_dims,)
        Pose at the bar's end (the next downbeat) minus pose at its start, both interpolated
        at the exact bar-line times: how far the bar travels on its way into the next one.
    """

    index: int
    start: float
    end: float
    phases: np.ndarray
    poses: np.ndarray
    change: np.ndarray


def bar_phases(times: np.ndarray, beat_times: np.ndarray) -> np.ndarray:
    """Bar phase of each time, piecewise linear between the bar's beats.

    Beat i of an m-beat bar sits at phase i/m, so a tempo change inside the bar keeps the
    beats on their canonical phases.

    Parameters
    ----------
    times : ndarray, shape (n,)
        Seconds, inside [beat_times[0], beat_times[-1]).
    beat_times : ndarray, shape (m + 1,)
        The bar's beats followed by the next bar's downbeat, seconds.

    Returns
    -------
    ndarray, shape (n,)
        Phases in [0, 1).
    """
    m = len(beat_times) - 1
    knots = np.arange(m + 1) / m
    ph = np.interp(times, beat_times, knots)
    return np.clip(ph, 0.0, np.nextafter(1.0, 0.0))


def segment_bars(poses: np.ndarray, fps: float, grid: BeatGrid, normalise, min_motion: float = 1e-3,
                 start_time: float = 0.0) -> tuple[list[Bar], int]:
    """Cut poses into the grid's full bars and drop bars where nothing moves.

    Parameters
    ----------
    poses : ndarray, shape (n_frames, n_dims)
        Encoded poses of the whole motion, frame f at time ``start_time + f / fps``.
    fps : float
        Frames per second.
    grid : BeatGrid
        Beats in the motion's time (seconds).
    normalise : callable
        ``normalise(bar_poses) -> (relative_poses, offset)`` (``PoseEncoder.bar_normalise``).
    min_motion : float
        A bar whose poses' mean per-dimension standard deviation is below this is "still" and dropped.

    Returns
    -------
    bars : list of Bar
    n_still : int
        How many full bars were dropped for not moving.
    """
    n_frames = poses.shape[0]
    times = start_time + np.arange(n_frames) / fps
    bars: list[Bar] = []
    n_still = 0
    beat_t = np.asarray(grid.times)
    for i, (s, e) in enumerate(np.asarray(grid.bars)):
        if s < times[0] or e > times[-1] + 0.5 / fps:
            continue
        sel = np.nonzero((times >= s) & (times < e))[0]
        if len(sel) < 8:
            continue
        inside = beat_t[(beat_t >= s - 1e-9) & (beat_t < e - 1e-9)]
        knots = np.concatenate([inside, [e]])
        if len(knots) < 2 or abs(knots[0] - s) > 1e-6:
            knots = np.array([s, e])
        ph = bar_phases(times[sel], knots)
        rel, _ = normalise(poses[sel])
        if float(np.mean(np.std(rel, axis=0))) < min_motion:
            n_still += 1
            continue
        change = _pose_at(poses, fps, start_time, e) - _pose_at(poses, fps, start_time, s)
        bars.append(Bar(i, float(s), float(e), ph, rel, change))
    return bars, n_still


def _pose_at(poses: np.ndarray, fps: float, start_time: float, t: float) -> np.ndarray:
    """Poses linearly interpolated at time ``t`` (clamped to the motion), shape (n_dims,)."""
    x = (t - start_time) * fps
    i = int(np.clip(np.floor(x), 0, len(poses) - 1))
    j = min(i + 1, len(poses) - 1)
    a = float(np.clip(x - i, 0.0, 1.0))
    return (1.0 - a) * poses[i] + a * poses[j]
