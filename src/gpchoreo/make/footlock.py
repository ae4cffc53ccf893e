"""Keeping planted feet still: a post-process on the foot IK targets of a generated motion.

A generated bar blends moves of different dancers, so a foot that should stand on the floor
drifts a little (foot skating). Where a foot IK target is near the floor and hardly moving
vertically, it is locked where it touched down; the correction is handed back smoothly while
the foot is in the air, so the foot lands where the move wants the next step.
"""

from __future__ import annotations

import numpy as np

from ..body.motion import Motion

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


def lock_feet(motion: Motion, edge_frames: int = 1, **contact) -> Motion:
    """Stop each planted foot from sliding (in place), returning ``motion``.

    Works on velocities, so the foot's speed stays continuous: inside a contact run the
    horizontal (X, Z) velocity of the 足ＩＫ target is scaled by ``1 - c``, where the contact
    weight ``c`` ramps from 0 to 1 over the run's first ``edge_frames`` frames and back over its
    last ones (a foot slows down as it lands and speeds up as it lifts). The offset this builds
    up is handed back with a smoothstep while the foot is in the air, reaching zero at the next
    touch-down, so nothing accumulates and the move still puts the next step where it wants it.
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
        xz = pos[:, [0, 2]]
        step = np.diff(xz, axis=0)                     # (n - 1, 2): motion from frame f to f + 1
        offset = np.zeros((n, 2))
        prev_end = -1
        for (a, b), nxt in zip(runs, runs[1:] + [None]):
            length = b - a
            k = max(1, min(edge_frames, length // 2))
            c = np.ones(length)
            ramp = (np.arange(1, k + 1) / (k + 1))
            c[:k] = ramp
            c[length - k:] = np.minimum(c[length - k:], ramp[::-1])
            # the step f -> f + 1 (f in [a, b - 1)) is damped by the mean contact weight of its two frames
            damp = -(0.5 * (c[:-1] + c[1:])[:, None] * step[a:b - 1])
            # the hand-back of the previous run ends at zero on this touch-down (offset[a] = 0);
            # runs that follow each other directly carry their offset on
            offset[a] = offset[a - 1] if a > 0 and prev_end == a else 0.0
            offset[a + 1:b] = offset[a] + np.cumsum(damp, axis=0)
            prev_end = b
            stop = nxt[0] if nxt is not None else n
            if stop <= b:
                continue
            start_offset = offset[b - 1]
            if nxt is None:
                offset[b:] = start_offset
                continue
            u = (np.arange(b, stop) - (b - 1)) / (stop - (b - 1))
            w = u * u * (3.0 - 2.0 * u)
            offset[b:stop] = (1.0 - w)[:, None] * start_offset
        motion.positions[:, i, 0] += offset[:, 0]
        motion.positions[:, i, 2] += offset[:, 1]
    return motion
