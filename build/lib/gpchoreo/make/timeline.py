"""The dance's timeline: where every output frame sits in the song's bars (bar, beat phase, blend progress).

The song's grid is cut to the bars the song covers (:func:`fit_grid_to_song`), then every frame gets its bar,
its (optionally speed-warped) phase in that bar and its progress through the blend into the next move
(:func:`plan_frames`). Planning (:mod:`gpchoreo.make.plan`) and every output rendered from the plan read this.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..music.beatgrid import BeatGrid


def speed_warp(u: np.ndarray, zip_amount: float) -> np.ndarray:
    """Warp the progress ``u`` in [0, 1) through one beat: slower right after the beat, faster before.

    ``u' = (1 - z) u + z u²`` has speed ``1 - z`` just after the beat and ``1 + z`` just before the
    next one (the paper's "zippier" dances); ``z = 0`` is constant speed. Monotone for 0 <= z <= 1.
    """
    if not 0.0 <= zip_amount <= 1.0:
        raise ParameterError(f"--zip must be between 0 and 1, got {zip_amount}")
    return (1.0 - zip_amount) * u + zip_amount * u * u


@dataclass
class FramePlan:
    """Where each output frame sits in the song's bars.

    Attributes
    ----------
    bar : ndarray of int, shape (n_frames,)
        Bar index of each frame; -1 before the first bar, n_bars after the last.
    phase : ndarray, shape (n_frames,)
        Bar phase in [0, 1) (warped), continuing past the edges for lead-in/out.
    blend : ndarray, shape (n_frames,)
        Progress in [0, 1] through the blend into the *next* model (the following bar's, or the
        neutral pose at the edges); :func:`blend_weight` turns it into a weight.
    next_phase : ndarray, shape (n_frames,), optional
        Phase at which the next bar's move plays while blending in; it reaches 1 (its own downbeat
        pose) on the next downbeat. None: ``phase - 1`` (bars with the models' beat count).
    """

    bar: np.ndarray
    phase: np.ndarray
    blend: np.ndarray
    next_phase: np.ndarray | None = None


#: Beats per bar of the bar models: training cuts the corpus dances (all 4/4) into 4-beat bars.
MODEL_BEATS = 4


def plan_frames(grid: BeatGrid, times: np.ndarray, zip_amount: float = 0.0,
                blend_beats: float = 1.0, model_beats: int | None = None) -> FramePlan:
    """Bar, phase and blend progress of every output frame.

    Parameters
    ----------
    grid : BeatGrid
        The song's beats in audio seconds.
    times : ndarray, shape (n_frames,)
        Audio time of each output frame, seconds.
    zip_amount : float
        Speed warp (:func:`speed_warp`).
    blend_beats : float
        How many beats at the end of each bar blend into the next move (1 = the paper's last
        beat; at most the bar's length minus one beat, so the downbeat stays the bar's own).
    model_beats : int, optional
        Beats per bar of the bar models (the style's dances: 4). A bar with another number of
        beats (a waltz's 3) then plays the models beat by beat: its beat ``i`` is the models' beat
        ``i`` (phase ``(i + u) / model_beats``), and the next move blends in over the bar's last beat
        at the phases of the models' last beat, so that every hit of a move lands on a beat of
        the song. Without it (the paper) the bar's beats are spread evenly over the model's
        cycle, which puts a 4-beat move's hits between a waltz's beats.
    """
    bars = np.asarray(grid.bars)
    n_bars = len(bars)
    beats = np.asarray(grid.times)
    n = len(times)
    bar_of = np.full(n, -1, dtype=np.int64)
    phase = np.zeros(n)
    blend = np.zeros(n)
    next_phase = None
    for k, (s, e) in enumerate(bars):
        sel = (times >= s) & (times < e)
        if not sel.any():
            continue
        inside = beats[(beats >= s - 1e-9) & (beats < e - 1e-9)]
        knots = np.concatenate([inside, [e]]) if len(inside) and abs(inside[0] - s) < 1e-6 else np.array([s, e])
        m = len(knots) - 1
        t = times[sel]
        i = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, m - 1)
        u = (t - knots[i]) / (knots[i + 1] - knots[i])
        warped = speed_warp(u, zip_amount)
        phase[sel] = (i + warped) / m
        if model_beats is not None and m != model_beats:
            M = int(model_beats)
            if next_phase is None:
                next_phase = phase - 1.0  # frames already planned keep the plain mapping
            phase[sel] = (i + warped) / M
            # the next move plays its own last beat while it blends in, ending on its downbeat
            next_phase[sel] = np.where(i == m - 1, (M - 1 + warped) / M - 1.0, phase[sel] - 1.0)
        elif next_phase is not None:
            next_phase[sel] = phase[sel] - 1.0
        bar_of[sel] = k
        # Blend into the next move during the bar's last beat(s) (the paper's "fourth beat").
        nb = float(np.clip(blend_beats, 1e-3, max(1.0, m - 1.0)))
        pos = i + u                                   # beats since the downbeat
        into = pos >= m - nb
        blend[np.nonzero(sel)[0][into]] = (pos[into] - (m - nb)) / nb
    # Before the first bar: the neutral pose, then one beat of lead-in where the first move fades in.
    s0, e0 = bars[0]
    beat0 = (e0 - s0) / max(1, grid.meter)
    pre = times < s0
    bar_of[pre] = -1
    phase[pre] = np.mod((times[pre] - s0) / (e0 - s0), 1.0)
    blend[pre] = np.clip((times[pre] - (s0 - beat0)) / beat0, 0.0, 1.0)
    # After the last bar: the last move carries on for one beat while fading to the neutral pose.
    sl, el = bars[-1]
    beatl = (el - sl) / max(1, grid.meter)
    post = times >= el
    bar_of[post] = n_bars
    phase[post] = np.mod((times[post] - el) / (el - sl), 1.0)
    blend[post] = np.clip((times[post] - el) / beatl, 0.0, 1.0)
    if next_phase is not None:
        outside = (bar_of < 0) | (bar_of >= n_bars)
        next_phase[outside] = phase[outside] - 1.0
    return FramePlan(bar_of, phase, blend, next_phase)


def output_times(duration: float, audio_start_frame: int, fps: float) -> np.ndarray:
    """Audio time of every output frame of a dance, seconds, shape (n_frames,): frame ``audio_start_frame`` plays
    at audio time 0 and the frames run one past the song's end. Every output of a dance (body, face) has these."""
    n_frames = int(audio_start_frame + np.ceil(duration * fps)) + 1
    return (np.arange(n_frames) - audio_start_frame) / fps


def fit_grid_to_song(grid: BeatGrid, start: float, duration: float) -> BeatGrid:
    """The grid cut to the bars that the song (and the motion's frames) cover.

    A bar may run past the end of the audio by half a beat (songs often end on a downbeat
    a little after the file's last sample would allow); later bars are dropped.

    Parameters
    ----------
    grid : BeatGrid
        Audio seconds.
    start : float
        Audio time of the motion's first frame (``-audio_start_frame / fps``).
    duration : float
        Song length, seconds.

    Raises
    ------
    ParameterError
        When no full bar fits: the song is shorter than one bar.
    """
    bars = np.asarray(grid.bars).reshape(-1, 2)
    half_beat = 0.5 * grid.period if len(grid.times) > 1 else 0.0
    ok = (bars[:, 0] >= start - 1e-9) & (bars[:, 1] <= duration + half_beat)
    if not ok.any():
        raise ParameterError(f"the song ({duration:.1f} s) is shorter than one bar: no full bar in its beat grid")
    if ok.all():
        return grid
    first, last = bars[ok][0, 0], bars[ok][-1, 1]
    keep = (grid.times >= first - 1e-9) & (grid.times <= last + 1e-9)
    times, numbers = grid.times[keep], grid.beat_numbers[keep]
    if times[-1] < last - 1e-9:   # the last bar's end was extrapolated: keep it as a closing downbeat
        times = np.append(times, last)
        numbers = np.append(numbers, 1)
    return BeatGrid(times, numbers)
