"""How each move is played: its phase shift (pauses on the beats) and its amplitude gain at the song's tempo."""

from __future__ import annotations

import numpy as np

from ..learn.style import Style
from .timeline import MODEL_BEATS


def move_phase_shifts(style: Style, moves, model, fps: float = 30.0) -> dict:
    """How far to play each move ahead or behind so that its pauses land on the beats.

    A move pauses where the real bars it was learned from paused, which can be a few frames off
    their beats (a dancer hitting early or late, a bar grid read a little off from the motion).
    Each move is rendered over one bar at 120 BPM (15 frames a beat) plus a beat either side,
    posed, and its kinematic beats (speed minima after the Beat Align Score's ``fps / 12``-frame
    smoothing, :func:`gpchoreo.music.motion_beats.pauses`) compared with its beats: the shift
    within :data:`MOVE_PHASE_SEARCH` of a beat with the highest Beat Align Score wins.

    Parameters
    ----------
    style : Style
    moves : iterable of int
        The moves to measure: clusters, or members when each bar plays a member.
    model : callable
        ``model(move, phases) -> poses`` (:meth:`Style.renderer` or :meth:`Style.member_renderer`).
    fps : float

    Returns
    -------
    dict of int -> float
        Move -> bar-phase shift (cycles; +0.05 = play the move 3 frames ahead at 120 BPM).
    """
    from ..music.motion_beats import joint_speed, pauses, world_joints

    beat = 15.0
    bar = beat * MODEL_BEATS
    frames = np.arange(-beat, bar + beat)
    encoder = style.encoder()
    out = {}
    keys = sorted({int(c) for c in moves})
    speeds = {}
    # One pose decoding and forward-kinematics pass for a batch of moves (frames are independent there;
    # the speed is taken per move), far cheaper than one pass per move.
    for c0 in range(0, len(keys), MOVE_BATCH):
        batch = keys[c0:c0 + MOVE_BATCH]
        poses = np.concatenate([model(k, frames / bar) for k in batch])
        joints = world_joints(encoder.inverse_transform(poses, fps=fps)).reshape(len(batch), len(frames), -1, 3)
        for k, p in zip(batch, joints):
            speeds[k] = joint_speed(p, fps)
    for k in keys:
        x = pauses(speeds[k], smoothing=fps / 12.0) - beat   # frames from the downbeat
        if x.size == 0:
            out[k] = 0.0
            continue
        # the Beat Align Score of the move's beats shifted by each candidate (sigma 0.05 s)
        cand = np.arange(-MOVE_PHASE_SEARCH * beat, MOVE_PHASE_SEARCH * beat + 1e-9, 0.25)
        beats = beat * np.arange(MODEL_BEATS)
        d = np.abs(x[None, None, :] - (beats[None, :, None] + cand[:, None, None])).min(axis=2)
        score = np.exp(-0.5 * (d / (0.05 * fps)) ** 2).mean(axis=1)
        best = np.flatnonzero(score >= score.max() - 1e-12)
        out[k] = float(cand[best[np.argmin(np.abs(cand[best]))]] / bar)
    return out


#: A move is played at most this share of a beat ahead or behind to put its pauses on the beats.
MOVE_PHASE_SEARCH = 0.4
#: Moves posed together in one forward-kinematics pass by :func:`move_phase_shifts` (bounds its memory).
MOVE_BATCH = 64


#: Largest amplitude gain for moves slowed down to a song's tempo (its inverse: the smallest, for sped-up moves).
#: 2: a move danced at 130 BPM keeps its speed down to a 65-BPM song. At 1.5 the generated energy fell with the
#: song's tempo below ~87 BPM while real dances' energy does not (docs/variety.md, "Energy across tempi").
#: ``DanceOptions.max_gain`` defaults to this value.
MAX_GAIN = 2.0


def tempo_gain(member_tempo: np.ndarray, song_tempo: float, amplitude: float,
               max_gain: float = MAX_GAIN) -> np.ndarray:
    """How much bigger each member plays at the song's tempo: ``(member / song tempo) ** amplitude``,
    clipped to [1 / max_gain, max_gain].

    A move slowed down to a slow song loses speed and a larger move gives it back; a move sped up
    to a fast song plays smaller, so each move keeps about the speed it was danced at.

    Parameters
    ----------
    member_tempo : ndarray, shape (N,)
        BPM at which each member was danced.
    song_tempo : float
        The song's tempo, BPM.
    amplitude : float
        Exponent; 0 = every gain 1.
    max_gain : float
        Largest gain (>= 1); its inverse is the smallest.

    Returns
    -------
    ndarray, shape (N,)
    """
    ratio = np.asarray(member_tempo, dtype=np.float64) / max(song_tempo, 1e-6)
    return np.clip(np.where(ratio > 0, ratio, 1.0) ** amplitude, 1.0 / max_gain, max_gain)
