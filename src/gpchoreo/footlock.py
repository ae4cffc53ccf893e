"""Keeping planted feet still: a post-process on the foot IK targets of a generated motion.

A generated bar blends moves of different dancers, so a foot that should stand on the floor
drifts a little (foot skating). Where a foot IK target is near the floor and hardly moving
vertically, it is locked where it touched down; the correction is handed back smoothly while
the foot is in the air, so the foot lands where the move wants the next step.
"""

from __future__ import annotations

import numpy as np

from .motion import Motion

FOOT_IK = ("左足ＩＫ", "右足ＩＫ")


def contact_runs(height: np.ndarray, fps: float, contact_height: float = 0.5,
                 vertical_speed: float = 2.0, min_frames: int = 3) -> list[tuple[int, int]]:
    """Runs of frames ``[start, stop)`` where a foot is planted.

    Parameters
    ----------
    height : ndarray, shape (n_frames,)
        Height of the foot IK target above its standing height, MMD units.
    fps : float
    contact_height : float
        Planted only within this height of the floor (units; 0.5 ~ 4 cm).
    vertical_speed : float
        ... and while moving up or down slower than this (units/s).
    min_frames : int
        Shorter runs are touches, not steps, and are left alone.
    """
    vy = np.gradient(height) * fps if len(height) > 1 else np.zeros_like(height)
    planted = (height < contact_height) & (np.abs(vy) < vertical_speed)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], planted.astype(np.int8), [0]])))
    runs = list(zip(edges[0::2], edges[1::2]))
    return [(int(a), int(b)) for a, b in runs if b - a >= min_frames]


def lock_feet(motion: Motion, **contact) -> Motion:
    """Lock each planted foot at its touch-down point (in place), returning ``motion``.

    Inside a contact run the horizontal (X, Z) position of the 足ＩＫ target is held at its
    value on the run's first frame. The offset this needs is zero at every touch-down and is
    eased back to zero (smoothstep) over the frames between runs, so nothing accumulates and
    the swing of the foot absorbs the correction.
    """
    n = motion.n_frames
    for name in FOOT_IK:
        i = motion.bone_index(name)
        if i is None or n < 2:
            continue
        pos = motion.positions[:, i]
        runs = contact_runs(pos[:, 1], motion.fps, **contact)
        if not runs:
            continue
        offset = np.zeros((n, 2))
        for a, b in runs:
            offset[a:b] = pos[a, [0, 2]] - pos[a:b][:, [0, 2]]
        # Between runs (and after the last), ease the offset from its last value back to zero
        # at the next touch-down (or hold it after the last run).
        for (a0, b0), nxt in zip(runs, runs[1:] + [None]):
            end = b0 - 1
            stop = nxt[0] if nxt is not None else n
            if stop <= b0:
                continue
            if nxt is None:
                offset[b0:stop] = offset[end]
                continue
            u = (np.arange(b0, stop) - end) / (stop - end)
            w = u * u * (3.0 - 2.0 * u)
            offset[b0:stop] = (1.0 - w)[:, None] * offset[end]
        motion.positions[:, i, 0] += offset[:, 0]
        motion.positions[:, i, 2] += offset[:, 1]
    return motion
