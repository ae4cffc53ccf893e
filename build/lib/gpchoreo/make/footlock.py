"""Keeping planted feet still: a post-process on the foot IK targets of a generated motion.

A generated bar blends moves of different dancers, so a foot that should stand on the floor
drifts a little (foot skating). A foot touches the floor at two points: the heel (the ankle, at
the 足ＩＫ target) and the toe (つま先, which the target's rotation swings around the ankle). Where
either point is near the floor and hardly moving vertically the foot is planted, and the point
on the floor is held where it touched down:

- heel down (flat or heel only): the target stops moving horizontally; with the toe down too
  (a flat foot) its turn about the vertical is held as well, since a flat foot cannot twist
  without sliding one of its ends;
- toe only (heel raised): the toe is held and the ankle pivots around it, as a dancer turns on
  the ball of the foot.

Heights are left alone: planted generated heels stand 0.01 units (1 mm) above the floor in the
median and 0.2 units at the 90th percentile, so snapping them down changed nothing measurable.

Each correction is handed back smoothly while the foot is in the air, reaching zero at the
next touch-down, so the move still puts the next step where it wants it; a lift too short to
hand it all back at a foot's speed carries the rest on, and no correction grows beyond a foot's
length. Without the toe lock (before issue 11, round 4) the ankle was held but the toe still
slid: ``benchmarks/studies/feet.py`` shows the split.
"""

from __future__ import annotations

import math

import numpy as np

from ..body.motion import Motion
from ..body.quat import from_axis_angle, multiply, normalize, rotate

FOOT_IK = ("左足ＩＫ", "右足ＩＫ")

#: Contact test of one foot point, the same as :func:`gpchoreo.measure.motion_metrics.foot_contact`'s:
#: within this height of its standing height (units; 0.5 ~ 4 cm) ...
CONTACT_HEIGHT = 0.5
#: ... and moving up or down slower than this (units/s).
VERTICAL_SPEED = 2.0
#: The lock holds a foot at most one foot's length (ankle to toe of the standard skeleton, 2.8
#: units ~ 22 cm; at the heel or the toe) from where the move puts it; beyond, the foot follows
#: the move. A generated foot that skims the floor through a whole step would otherwise be held
#: back by the step's length (the lock before issue 11, round 4: 4.5 units at the 99th percentile).
MAX_OFFSET = 2.8
#: The correction is handed back in the air no faster than this (units/s at the toe, peak of the
#: smoothstep): about a real foot's median horizontal speed in the air (7.7 units/s on the tuning
#: dances galaxias, magic_of_xyz, kimiiro, kiss_me_aishiteru). What a short lift cannot hand back
#: is carried into the next contact.
HANDBACK_SPEED = 8.0


def planted_mask(height: np.ndarray, fps: float, contact_height: float = CONTACT_HEIGHT,
                 vertical_speed: float = VERTICAL_SPEED) -> np.ndarray:
    """Frames where a foot point is on the floor, shape (n_frames,) bool.

    Parameters
    ----------
    height : ndarray, shape (n_frames,)
        Height of the point above its standing height, MMD units.
    fps : float
    contact_height : float
        Planted only within this height of the floor (units).
    vertical_speed : float
        ... and while moving up or down slower than this (units/s).
    """
    height = np.asarray(height, dtype=np.float64)
    vy = np.gradient(height) * fps if len(height) > 1 else np.zeros_like(height)
    return (height < contact_height) & (np.abs(vy) < vertical_speed)


def mask_runs(mask: np.ndarray, min_frames: int = 3) -> list[tuple[int, int]]:
    """Runs ``[start, stop)`` of True in ``mask`` that are at least ``min_frames`` long."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], np.asarray(mask).astype(np.int8), [0]])))
    return [(int(a), int(b)) for a, b in zip(edges[0::2], edges[1::2]) if b - a >= min_frames]


def contact_runs(height: np.ndarray, fps: float, contact_height: float = CONTACT_HEIGHT,
                 vertical_speed: float = VERTICAL_SPEED, min_frames: int = 3) -> list[tuple[int, int]]:
    """Runs of frames ``[start, stop)`` where a foot point is planted.

    Parameters
    ----------
    height : ndarray, shape (n_frames,)
        Height of the point (e.g. the foot IK target) above its standing height, MMD units.
    fps : float
    contact_height, vertical_speed : float
        See :func:`planted_mask`.
    min_frames : int
        Shorter runs are touches, not steps, and are left alone.
    """
    return mask_runs(planted_mask(height, fps, contact_height, vertical_speed), min_frames)


def _toe_geometry(name: str):
    """Rest height of the ankle (= 足ＩＫ target) and the toe's offset from it, standard skeleton."""
    from ..body.skeleton import standard_skeleton

    sk = standard_skeleton()
    ik = sk.index(name)
    toe = sk.index(name.replace("足ＩＫ", "つま先ＩＫ"))
    return float(sk.rest_positions[ik, 1]), sk.rest_positions[toe] - sk.rest_positions[ik]


def _yaw(v: np.ndarray) -> np.ndarray:
    """Heading about the vertical of horizontal directions ``v`` (..., 3), radians; +angle as
    :func:`gpchoreo.body.quat.from_axis_angle` about +Y turns it."""
    return np.arctan2(v[..., 0], v[..., 2])


def _contact_weight(length: int, edge_frames: int) -> np.ndarray:
    """Contact weight over a run of ``length`` frames, shape (length,): 1 inside, ramping over
    ``edge_frames`` frames (at most half the run) at both ends, never 0."""
    k = max(1, min(edge_frames, length // 2))
    c = np.ones(length)
    ramp = np.arange(1, k + 1) / (k + 1)
    c[:k] = ramp
    c[length - k:] = np.minimum(c[length - k:], ramp[::-1])
    return c


def _hand_back(end: np.ndarray, gap: int, fps: float, toe_len: float, speed: float | None):
    """Offsets (x, z, turn) over the ``gap - 1`` frames in the air after a contact that ended
    with ``end`` (3,), shape (gap - 1, 3), and what is still held at the next touch-down (3,).

    A smoothstep from ``end`` towards zero; with ``speed`` only the share of ``end`` whose
    smoothstep peaks at most at ``speed`` (units/s, at the heel or the toe) is handed back.
    """
    share = 1.0
    size = math.hypot(end[0], end[1]) + abs(end[2]) * toe_len        # largest shift of heel or toe
    if speed is not None and size > 0:
        # the smoothstep's peak speed is 1.5 x (distance / time)
        share = min(1.0, speed * gap / (1.5 * fps * size))
    u = np.arange(1, gap) / gap
    s = u * u * (3.0 - 2.0 * u)
    return end - (share * s)[:, None] * end, (1.0 - share) * end


def lock_feet(motion: Motion, edge_frames: int = 1, min_frames: int = 3, toe: bool = True,
              handback_speed: float | None = HANDBACK_SPEED,
              max_offset: float | None = MAX_OFFSET, **contact) -> Motion:
    """Stop each planted foot from sliding (in place), returning ``motion``.

    Works on velocities, so the foot's speed stays continuous: inside a contact run the
    horizontal velocity of the point on the floor (heel or toe, see the module) is scaled by
    ``1 - c``, where the contact weight ``c`` ramps from 0 to 1 over the run's first
    ``edge_frames`` frames and back over its last ones (a foot slows down as it lands and speeds
    up as it lifts); with both points down the foot's turn about the vertical is damped alike.
    The horizontal and turn offsets are handed back with a smoothstep while the foot is in the
    air, reaching zero at the next touch-down (as much of them as ``handback_speed`` allows in
    the time; the rest is carried on); after the last contact they stay.

    Parameters
    ----------
    motion : Motion
        Foot IK targets: positions are offsets from rest (height 0 = standing), rotations turn
        the toe around the ankle (standard skeleton proportions).
    edge_frames : int
        Frames over which the contact weight ramps at each end of a run.
    min_frames : int
        Shorter contacts are touches, not steps, and are left alone.
    toe : bool
        Lock the toe too (heel-only contacts, no turn damping with ``False``: the lock before
        issue 11, round 4, kept for comparison in ``benchmarks/studies/feet.py``, with the two limits
        below None).
    handback_speed : float or None
        Peak speed (units/s, at the toe) of the hand-back in the air; None = no limit (a lift of
        one frame hands back the whole offset in that frame).
    max_offset : float or None
        Largest correction (units, at the heel or the toe); None = no limit.
    **contact
        ``contact_height`` / ``vertical_speed`` of :func:`planted_mask`.
    """
    n = motion.n_frames
    fps = motion.fps
    up = np.array([0.0, 1.0, 0.0])
    for name in FOOT_IK:
        i = motion.bone_index(name)
        if i is None or n < 2:
            continue
        rest_y, toe_offset = _toe_geometry(name)
        pos = motion.positions[:, i].copy()
        toe_vec = rotate(motion.quaternions[:, i], toe_offset)          # (n, 3): ankle -> toe
        heel_h = pos[:, 1]
        toe_h = rest_y + pos[:, 1] + toe_vec[:, 1]
        toe_len = float(np.linalg.norm(toe_offset))
        heel_down = planted_mask(heel_h, fps, **contact)
        toe_down = planted_mask(toe_h, fps, **contact) if toe else np.zeros(n, dtype=bool)
        runs = mask_runs(heel_down | toe_down, min_frames)
        if not runs:
            continue
        yaw = np.unwrap(_yaw(toe_vec))
        radius = np.linalg.norm(toe_vec[:, [0, 2]], axis=1)            # horizontal ankle-toe distance
        off = np.zeros((n, 3))                                           # x, z, turn (radians)
        carry = np.zeros(3)                                              # offset still held at touch-down
        for (a, b), nxt in zip(runs, runs[1:] + [None]):
            c = _contact_weight(b - a, edge_frames)
            ox, oz, turn = carry                                         # zero unless a lift was too short
            off[a] = carry
            for f in range(a + 1, b):
                w = 0.5 * (c[f - a - 1] + c[f - a])
                flat = heel_down[f - 1] and heel_down[f] and toe_down[f - 1] and toe_down[f]
                prev_turn = turn
                if flat:
                    turn -= w * (yaw[f] - yaw[f - 1])
                if heel_down[f - 1] and heel_down[f]:
                    dx, dz = pos[f, 0] - pos[f - 1, 0], pos[f, 2] - pos[f - 1, 2]
                else:
                    # the toe, as the turned foot puts it, from the previous frame to this one
                    t1, t0 = yaw[f] + turn, yaw[f - 1] + prev_turn
                    dx = pos[f, 0] - pos[f - 1, 0] + radius[f] * math.sin(t1) - radius[f - 1] * math.sin(t0)
                    dz = pos[f, 2] - pos[f - 1, 2] + radius[f] * math.cos(t1) - radius[f - 1] * math.cos(t0)
                ox -= w * dx
                oz -= w * dz
                size = math.hypot(ox, oz) + abs(turn) * toe_len
                if max_offset is not None and size > max_offset:
                    shrink = max_offset / size
                    ox, oz, turn = ox * shrink, oz * shrink, turn * shrink
                off[f] = (ox, oz, turn)
            if nxt is None:
                off[b:] = off[b - 1]
                continue
            stop = nxt[0]                                                # > b: runs are apart
            off[b:stop], carry = _hand_back(off[b - 1], stop - (b - 1), fps, toe_len, handback_speed)
        motion.positions[:, i, 0] += off[:, 0]
        motion.positions[:, i, 2] += off[:, 1]
        if np.any(off[:, 2]):
            turn_q = from_axis_angle(up, off[:, 2])
            motion.quaternions[:, i] = normalize(multiply(turn_q, motion.quaternions[:, i]))
    return motion
