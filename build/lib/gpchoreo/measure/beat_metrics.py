"""Beat metrics on world joint positions: kinematic beats (speed minima) and how well they fall on the music's beats.

The inputs and the errors are as in :mod:`.motion_metrics`: world joint positions ``(n_frames, n_joints, 3)``
(MMD units, Y up), ``fps`` and times in seconds; no silent NaN (an undefined metric raises
:class:`~gpchoreo.errors.ParameterError` or :class:`~gpchoreo.errors.NoBeatError`).

References
----------
- Li Siyao et al., "Bailando: 3D Dance Generation by Actor-Critic GPT with Choreographic
  Memory", CVPR 2022 (Beat Align Score).
- Li, Yang, Ross, Kanazawa, "AI Choreographer: Music Conditioned 3D Dance Generation with
  AIST++", ICCV 2021 (FACT; the other Beat Align Score variant).
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d

from ..errors import NoBeatError, ParameterError
from .motion_metrics import STILL_SPEED, _check_times, mean_joint_speed

#: Beat Align Score of the AIST++ ground-truth dances, Bailando variant (Bailando, Table 1).
AISTPP_GT_BEAT_ALIGN = 0.2374


def local_minima(signal: np.ndarray) -> np.ndarray:
    """Indices of the local minima of a 1-D signal, as floats.

    A sample lower than both neighbours is a minimum. A flat run of equal samples (equal
    to 1e-10 of the signal's range) lower than the samples on both sides (a held pose)
    counts once, at the run's centre (which can be a half index). The two ends never count, as in ``scipy.signal.argrelextrema``.
    """
    s = np.asarray(signal, dtype=np.float64)
    if s.size < 3:
        return np.zeros(0)
    # values equal up to rounding noise (1e-10 of the range) are ties, or a symmetric
    # minimum between two samples would land on either side of its centre by chance
    scale = np.max(np.abs(s))
    if scale > 0:
        s = np.round(s / scale * 1e10)
    # collapse runs of equal values, then find strict minima among the runs
    change = np.flatnonzero(np.diff(s) != 0) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [s.size]]) - 1
    v = s[starts]
    if v.size < 3:
        return np.zeros(0)
    is_min = (v[1:-1] < v[:-2]) & (v[1:-1] < v[2:])
    k = np.flatnonzero(is_min) + 1
    return (starts[k] + ends[k]) / 2.0


def _parabolic(s: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Sub-sample position of minima by fitting a parabola through 3 samples."""
    out = idx.astype(np.float64).copy()
    whole = (idx == np.round(idx)) & (idx >= 1) & (idx <= s.size - 2)
    i = idx[whole].astype(int)
    a, b, c = s[i - 1], s[i], s[i + 1]
    den = a - 2 * b + c
    off = np.where(den > 0, 0.5 * (a - c) / np.where(den > 0, den, 1.0), 0.0)
    out[whole] = i + np.clip(off, -0.5, 0.5)
    return out


def smoothed_speed(positions, fps: float, sigma_frames: float | None = None) -> np.ndarray:
    """Mean joint speed smoothed by a Gaussian, shape (n_frames - 1,), units per second.

    ``sigma_frames`` defaults to ``fps / 12`` (5 frames at 60 fps, as in Bailando's
    evaluation; 2.5 frames at 30 fps). Sample ``i`` sits at time ``(i + 0.5) / fps``.
    """
    speed = mean_joint_speed(positions, fps)
    if sigma_frames is None:
        sigma_frames = fps / 12.0
    if sigma_frames < 0:
        raise ParameterError(f"sigma_frames must be >= 0, got {sigma_frames}")
    return gaussian_filter1d(speed, sigma_frames) if sigma_frames > 0 else speed


# ----------------------------------------------------------------------------- beats

def kinematic_beats(positions, fps: float, sigma_frames: float | None = None,
                    refine: bool = False) -> np.ndarray:
    """Kinematic beats: times of the local minima of the smoothed mean joint speed.

    Definition (Bailando, CVPR 2022, and AIST++/FACT, ICCV 2021): the speed of every joint
    between consecutive frames, averaged over joints, smoothed with a Gaussian of
    ``sigma_frames`` frames; each local minimum is a kinematic beat (the dancer "hits" a beat
    by stopping). Held poses (flat minima) count once at their centre. A motion that never
    moves (peak speed below :data:`STILL_SPEED`) has no kinematic beats.

    Parameters
    ----------
    positions : ndarray, shape (n_frames, n_joints, 3)
        World joint positions, MMD units.
    fps : float
        Frames per second.
    sigma_frames : float, optional
        Gaussian smoothing width in frames; default ``fps / 12`` (5 frames at 60 fps).
    refine : bool
        Place each minimum between samples by a parabola through its neighbours (sub-frame
        times). The reference metric does not; :mod:`gpchoreo.music.motion_beats` does.

    Returns
    -------
    times : ndarray, shape (n_beats,)
        Seconds from frame 0, increasing; may be empty.
    """
    s = smoothed_speed(positions, fps, sigma_frames)
    if s.size == 0 or s.max() < STILL_SPEED:
        return np.zeros(0)
    idx = local_minima(s)
    if refine:
        idx = _parabolic(s, idx)
    return (idx + 0.5) / fps


def _align_inputs(music_beats, kinematic_beats, sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """Both beat lists of a Beat Align Score, checked: sorted finite seconds, music beats not empty."""
    if not sigma > 0:
        raise ParameterError(f"sigma must be positive, got {sigma}")
    m = _check_times(music_beats, "music beats")
    k = _check_times(kinematic_beats, "kinematic beats")
    if m.size == 0:
        raise NoBeatError("beat align score needs music beats, got none")
    return m, k


def _nearest_distance(from_times: np.ndarray, to_times: np.ndarray) -> np.ndarray:
    """For each of ``from_times`` the distance to the nearest of (sorted) ``to_times``."""
    j = np.searchsorted(to_times, from_times)
    left = to_times[np.clip(j - 1, 0, to_times.size - 1)]
    right = to_times[np.clip(j, 0, to_times.size - 1)]
    return np.minimum(np.abs(from_times - left), np.abs(from_times - right))


def beat_align_score(music_beats, kinematic_beats, sigma: float = 0.05) -> float:
    """Beat Align Score, Bailando variant: how well music beats are hit by the dance.

    Definition (Li Siyao et al., "Bailando", CVPR 2022, Eq. in Sec. 5): for every music beat,
    ``exp(-d**2 / (2 * sigma**2))`` with ``d`` the distance to the nearest kinematic beat;
    averaged over music beats. ``sigma`` = 3 frames at 60 fps = 0.05 s. The AIST++ ground
    truth dances score :data:`AISTPP_GT_BEAT_ALIGN` = 0.2374 (Bailando, Table 1). Only
    compare scores computed with the same beat extraction and smoothing.

    Parameters
    ----------
    music_beats : array_like, shape (n_music,)
        Music beat times, seconds (restrict them to the motion's span beforehand).
    kinematic_beats : array_like, shape (n_kin,)
        Kinematic beat times, seconds (see :func:`kinematic_beats`).
    sigma : float
        Tolerance in seconds.

    Returns
    -------
    float in [0, 1]. A dance with no kinematic beats (it never stops moving or never moves)
    scores 0.0: no music beat is hit.

    Raises
    ------
    NoBeatError
        When ``music_beats`` is empty.
    """
    m, k = _align_inputs(music_beats, kinematic_beats, sigma)
    if k.size == 0:
        return 0.0
    d = _nearest_distance(m, k)
    return float(np.mean(np.exp(-d ** 2 / (2 * sigma ** 2))))


def beat_align_score_fact(music_beats, kinematic_beats, sigma: float = 0.05) -> float:
    """Beat Align Score, FACT/AIST++ variant: how many of the dance's beats sit on music beats.

    Definition (Li et al., "AI Choreographer", ICCV 2021, Sec. 5.1): the same Gaussian of the
    distance as :func:`beat_align_score`, but from each *kinematic* beat to its nearest
    music beat, averaged over kinematic beats. Papers mix the two variants; say which one.

    Raises
    ------
    NoBeatError
        When either list is empty (the mean over kinematic beats is then undefined).
    """
    m, k = _align_inputs(music_beats, kinematic_beats, sigma)
    if k.size == 0:
        raise NoBeatError("the motion has no kinematic beats (it never pauses or never moves)")
    d = _nearest_distance(k, m)
    return float(np.mean(np.exp(-d ** 2 / (2 * sigma ** 2))))


def beat_lag(music_beats, kinematic_beats, fps: float, period: float | None = None,
             sigma: float = 0.05) -> tuple[int, float]:
    """How early or late a dance hits the music's beats: the best whole-frame shift and its score.

    Every shift ``s`` of the music beats by whole frames within half a beat (``|s| / fps <=
    period / 2``) is scored with :func:`beat_align_score` of ``music_beats + s / fps`` against
    ``kinematic_beats``; the shift with the highest score is the lag (ties go to the smallest
    ``|s|``, then to the negative one). **Negative lag = the dance hits before the music** (its
    kinematic beats come ``-lag`` frames ahead of the beats); positive = after. A dance on the beat
    has lag 0 and its best score equals the plain Beat Align Score.

    Parameters
    ----------
    music_beats : array_like, shape (n_music,)
        Music beat times, seconds (in motion time, restricted to the motion's span).
    kinematic_beats : array_like, shape (n_kin,)
        Kinematic beat times, seconds (:func:`kinematic_beats`).
    fps : float
        Frame rate: the lag is searched in steps of ``1 / fps``.
    period : float, optional
        Beat period in seconds; default the median interval of ``music_beats``.
    sigma : float
        Tolerance of the Beat Align Score, seconds.

    Returns
    -------
    lag : int
        Frames; 0 when the dance has no kinematic beats.
    best : float
        Beat Align Score at that lag, in [0, 1].

    Raises
    ------
    NoBeatError
        No music beats, or a single one and no ``period``.
    """
    if not (np.isfinite(fps) and fps > 0):
        raise ParameterError(f"fps must be positive, got {fps}")
    m = _check_times(music_beats, "music beats")
    k = _check_times(kinematic_beats, "kinematic beats")
    if m.size == 0:
        raise NoBeatError("the beat lag needs music beats, got none")
    if period is None:
        if m.size < 2:
            raise NoBeatError("the beat lag needs two music beats (or the beat period), got one")
        period = float(np.median(np.diff(m)))
    if not (np.isfinite(period) and period > 0):
        raise ParameterError(f"the beat period must be positive, got {period}")
    if k.size == 0:
        return 0, 0.0
    half = int(np.floor(period * fps / 2 + 1e-9))
    shifts = np.arange(-half, half + 1)
    # smallest |s| first, negative before positive: argmax keeps the first of equal scores
    shifts = shifts[np.lexsort((shifts, np.abs(shifts)))]
    scores = np.array([np.mean(np.exp(-_nearest_distance(m + s / fps, k) ** 2 / (2 * sigma ** 2)))
                       for s in shifts])
    i = int(np.argmax(scores))
    return int(shifts[i]), float(scores[i])

