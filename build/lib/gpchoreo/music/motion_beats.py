"""The beat grid of a dance from its motion alone.

Most consumer MMD dances come without their song, yet the method needs bar lines. Dance motion is
periodic at beat and bar level, so we read the grid from the motion:

1. **Speed.** World joint positions by forward kinematics on the standard skeleton; the mean
   speed of the body joints per frame.
2. **Hits.** MMD dancers are keyframed, and the motion slows into every key that lands on a beat:
   the speed signal has short dips ("hits") at the beats. The hit signal is how far the speed
   falls below its running median (a 0.3 s window), so a slow passage and a fast one weigh alike
   once normalised per second of dance.
3. **Where the dance is.** Intros and outros often stand still; the dancing span is where the
   speed's 1-second mean exceeds a share of its typical level.
4. **Tempo.** A comb over the hit signal's autocorrelation (mean of the autocorrelation at
   multiples of the candidate period, up to 4 s of lag), weighed by a broad tempo prior centred on
   130 BPM, gives the beat period to a frame; then the period is refined by maximising the
   periodogram of the hit signal (its first three harmonics) over ±3 % of it, which pins the tempo
   to a small fraction of a percent over a minute of dance. Dance songs are mostly made at a
   round tempo, so a multiple of 0.5 BPM within one beat of drift over the dance replaces it when
   the dance's pauses fit a grid at that tempo within one standard error as well
   (:func:`_round_period`). The phases of the fundamentals of
   the hits and of the body's height tell the beat from the off-beat; the beat then goes where
   the dance's pauses (speed minima, each counted once) gather within 0.4 beat of that. The
   fundamental alone put the beats 2-3 frames after most pauses (a mean over the cycle, pulled
   late by deep late dips and by a body that sinks after the hit), and styles trained on such
   grids danced 2-3 frames early.
5. **Downbeat.** For each of the ``meter`` possible beat-in-bar offsets, score how much the pose
   changes across a bar line at that offset (a checkerboard novelty on the beat-synchronous pose
   self-similarity: a dancer lands the first pose of a new move on beat 1) plus how strongly the dancer hits those beats. The
   offset with the highest score is beat 1, unless it beats the offset of the onset of movement
   by less than one standard error (paired over the distinct bars; a bar that repeats an earlier
   one is no new sample, so a tiled one-bar loop has no evidence at all): a dance starts its first
   move on a bar line, so when the movement starts on a beat, and the scores cannot tell, that
   beat is beat 1.
6. **Steadiness.** A motion that barely moves (mean joint speed below
   :data:`MIN_DANCE_SPEED`) or moves for less than 8 beats has no beat. Otherwise the share of hit energy phase-locked to the grid (the resultant length of the
   hits on the beat circle, per 8-beat window, averaged) is the confidence; below
   ``min_confidence`` the motion has no steady beat and :class:`~gpchoreo.errors.NoBeatError` is
   raised.

The grid covers the whole motion at a constant tempo (extrapolated over intro and outro): tempo
changes are rare in MMD dances. A walk cycle is periodic too and gets a (walking-pace) grid: the
steadiness check rejects motion without rhythm, not rhythm without dance.

Known limits (``python benchmarks/motion_beats.py``): the grid follows the dance, not the song.
WAVEFILE's motion tempo is 135.00 BPM, its song's 135.0 (madmom's beats on a line; the periodogram
alone read 135.4, because the dancer's bounce moves from the off-beat in the first 30 s to 2-3
frames after the beat, and before the round-tempo prior its grid drifted from 8 frames late to on
time). Its beats now keep one phase, +1.4 frames (median; wavefile_lat +1.3) after madmom's beats
of the song at offset 155 and +1.0 (+0.9) after gpchoreo's own tracker's: that is where the
dance's pauses and hits gather (the Beat Align Score of the real dance against madmom's grid peaks
0.5-1.0 frame late), so it is within one frame of the dance's own hits by the Beat Align Score's lag,
while the "within one frame of madmom's beats" target is missed by about half a frame (the real
dance itself hits a frame after madmom's beats at offset 155 by that lag; tests/test_motion_beats.py). Its bar phase matches madmom's downbeats in
every bar. The round-tempo prior moved the other real dances by 0.00-0.19 BPM onto round tempi
(two kept theirs: kiss_me_aishiteru L/R at 153.29 / 150.65, which the pauses do not let round).
On the dance loops 6 of 7 grids are within one frame of the beats, loop 04 within 2.1 frames. 5 of
the 7 loops are a move plus its left/right mirror two beats later (to within 2 % of their pose
change), so nothing in their periodic motion tells beat 1 from beat 3, and tiled one-bar loops
have no bar-to-bar novelty at all; the onset-of-movement prior puts beat 1 on the right beat in 7
of 7 (within one frame in 6; 1 of 7 before). On the real dances the downbeat scores are weak: the
two halves of a dance, analysed apart, put beat 1 on the same beat in only 7 of 22 (8 before the
onset prior; chance is about 6); the prior decides 4 of the 22 whole dances (kimiiro x2,
SpringShowerL, suki_yuki_maji_magic, whose scores tie at 0.6-0.8 standard errors), and where it
decided a half (galaxias, magic_of_xyz, SpringShowerL) the other half's scores put beat 1 half a
bar away: the mirror ambiguity of the loops, in real dances. The hit weight (0.5) was chosen when
a hand count gave 12 of 22 agreeing halves (against 8 with novelty alone or hits alone); the
benchmark's scripted count gives 8 for the same code.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import median_filter, uniform_filter1d
from numpy.lib.stride_tricks import sliding_window_view

from .beatgrid import BeatGrid
from ..errors import NoBeatError, ParameterError

#: Body bones whose world positions make the speed signal (those the skeleton has).
BODY_JOINTS = ("センター", "上半身", "首", "頭", "左肩", "左腕", "左ひじ", "左手首", "右肩", "右腕", "右ひじ",
               "右手首", "下半身", "左足", "左ひざ", "左足首", "左つま先", "右足", "右ひざ", "右足首", "右つま先")

#: Mean body-joint speed (MMD units/s) below which a motion is standing, not dancing. Idle
#: loops and standing poses of ../shared/data/non_dance move 0.07-0.35; the slowest real dance 1.5.
MIN_DANCE_SPEED = 1.0

#: Centre and spread (octaves) of the log-normal tempo prior used to pick the beat level.
PRIOR_BPM = 130.0
PRIOR_OCTAVES = 0.8
#: tempi a dance's beat is looked for in (BPM) unless the user hints at one (``--bpm-hint``)
BPM_RANGE = (70.0, 200.0)

#: Weight of the hit strength against the bar-line pose novelty in the downbeat score.
HIT_WEIGHT = 0.5

#: The downbeat scores decide against the onset-of-movement prior only when the best beats the
#: prior's offset by more than this many standard errors of their paired difference.
DOWNBEAT_TIE_SE = 1.0

#: The onset of movement counts as a bar line only within this share of a beat of a grid beat
#: (else the dance starts with a lead-in, off the grid, and says nothing about beat 1).
ONSET_ON_BEAT = 0.25


@dataclass(frozen=True)
class MotionBeats:
    """What :func:`analyze_motion` found.

    Attributes
    ----------
    grid : BeatGrid
        Beats over the whole motion (seconds from frame 0).
    tempo : float
        BPM: refined, or a round tempo (a multiple of :data:`ROUND_BPM_STEP`) when the dance's
        pauses fit that as well (see :func:`_round_period`).
    confidence : float
        Share of hit energy phase-locked to the grid, in [0, 1] (real dances: 0.13-0.42).
    downbeat_scores : ndarray, shape (meter,)
        Score of each beat-in-bar offset; the chosen one is the largest.
    downbeat_margin : float
        Best score minus the second best, in units of the scores' spread (larger = surer).
    active : tuple of float
        Start and end (seconds) of the span where the dancing happens.
    downbeat_from_start : bool
        True when the scores were a tie within their noise and beat 1 was put on the beat
        nearest the onset of movement (:func:`movement_onset`) instead of the best score.
    """

    grid: BeatGrid
    tempo: float
    confidence: float
    downbeat_scores: np.ndarray
    downbeat_margin: float
    active: tuple
    downbeat_from_start: bool = False


def world_joints(motion, skeleton=None, world_positions=None) -> np.ndarray:
    """World positions of the body joints, shape (n_frames, n_joints, 3).

    ``world_positions`` (n_frames, n_bones, 3), when given, is ``forward_kinematics(motion, skeleton)[0]``
    already computed (a training task reads it for the stage figures too).
    """
    from ..body.kinematics import forward_kinematics
    from ..body.skeleton import standard_skeleton
    sk = standard_skeleton() if skeleton is None else skeleton
    idx = [sk.names.index(j) for j in BODY_JOINTS if j in sk.names]
    if not idx:
        raise ParameterError("the skeleton has none of the standard body bones")
    pos = forward_kinematics(motion, sk)[0] if world_positions is None else world_positions
    return pos[:, idx]


def motion_speed(motion, skeleton=None) -> tuple[np.ndarray, float]:
    """Mean speed of the body joints in every frame.

    Parameters
    ----------
    motion : Motion
    skeleton : Skeleton, optional
        Default :func:`gpchoreo.body.skeleton.standard_skeleton`.

    Returns
    -------
    speed : ndarray, shape (n_frames,)
        MMD units per second, central differences (sample ``i`` at time ``i / fps``).
    fps : float
    """
    if motion.n_frames < 3:
        raise ParameterError(f"a motion of {motion.n_frames} frames is too short to have a speed")
    p = world_joints(motion, skeleton)
    return joint_speed(p, motion.fps), float(motion.fps)


def joint_speed(p: np.ndarray, fps: float) -> np.ndarray:
    """Mean speed of joints ``p`` (n_frames, n_joints, 3) in every frame, units/s (central differences), shape (n_frames,)."""
    return np.linalg.norm(np.gradient(p, axis=0), axis=2).mean(axis=1) * fps


def hit_signal(speed: np.ndarray, fps: float) -> np.ndarray:
    """How far the speed dips below its running median (0.3 s window), shape (n_frames,)."""
    w = max(3, int(round(0.3 * fps)) | 1)
    return np.maximum(0.0, median_filter(speed, size=w, mode="nearest") - speed)


def active_span(speed: np.ndarray, fps: float, share: float = 0.2) -> tuple[int, int]:
    """First and last+1 frame where the 1-second mean speed exceeds ``share`` of its 90th percentile."""
    env = uniform_filter1d(speed, max(1, int(round(fps))), mode="nearest")
    level = np.percentile(env, 90)
    if level <= 1e-6:
        return 0, 0
    on = np.flatnonzero(env > share * level)
    return int(on[0]), int(on[-1]) + 1


def _autocorr(x: np.ndarray) -> np.ndarray:
    x = x - x.mean()
    n = x.size
    f = np.fft.rfft(x, 2 * n)
    ac = np.fft.irfft(np.abs(f) ** 2)[:n]
    return ac / ac[0] if ac[0] > 0 else ac


def _coarse_period(hits: np.ndarray, fps: float, bpm_range) -> float:
    """Beat period in frames from a comb over the autocorrelation with a tempo prior."""
    ac = _autocorr(hits)
    lo, hi = 60.0 * fps / bpm_range[1], 60.0 * fps / bpm_range[0]
    max_lag = min(ac.size - 2, max(4.0 * fps, 2.5 * hi))
    periods = np.arange(lo, hi + 1e-9, 0.05)
    lags = np.arange(ac.size)
    score = np.empty(periods.size)
    for i, per in enumerate(periods):
        k = np.arange(1, int(max_lag // per) + 1) * per
        score[i] = np.interp(k, lags, ac).mean() if k.size else -np.inf
    bpm = 60.0 * fps / periods
    prior = np.exp(-0.5 * (np.log2(bpm / PRIOR_BPM) / PRIOR_OCTAVES) ** 2)
    # the comb score can be negative; shift so that the prior only weighs, never flips the sign
    s = score - score.min()
    return float(periods[np.argmax(s * prior)])


def _periodogram(hits: np.ndarray, t: np.ndarray, periods: np.ndarray, harmonics: int = 3) -> np.ndarray:
    """Power of ``hits`` at the first ``harmonics`` multiples of ``1 / periods``, shape (n_periods,).

    ``t`` (frames) is a run of consecutive frames, so ``exp(-2πi f t)`` factors into a phasor per
    block of :data:`_BLOCK` frames times one within the block: a few thousand complex exponentials
    per call instead of one per frame, period and harmonic (the cost of the direct sum).
    """
    x = hits - hits.mean()
    freq = (np.arange(1, harmonics + 1)[:, None] / periods[None, :]).ravel()     # (harmonics * n,)
    n = x.size
    if n > 1 and not np.all(np.diff(t) == 1.0):
        z = np.exp(-2j * np.pi * freq[:, None] * t[None, :]) @ x
    else:
        nb = -(-n // _BLOCK)
        xb = np.zeros(nb * _BLOCK)
        xb[:n] = x
        inner = np.exp(-2j * np.pi * freq[:, None] * np.arange(_BLOCK)[None, :])          # (F, B)
        outer = np.exp(-2j * np.pi * freq[:, None] * (t[0] + _BLOCK * np.arange(nb))[None, :])  # (F, nb)
        z = np.einsum("fk,fk->f", outer, inner @ xb.reshape(nb, _BLOCK).T)
    z = z.reshape(harmonics, periods.size)
    return np.sum(np.abs(z) ** 2 / np.arange(1, harmonics + 1)[:, None], axis=0)


#: Frames per block of the factored periodogram sum.
_BLOCK = 64


def _refine(hits: np.ndarray, frames: np.ndarray, period: float, span: float = 0.03) -> float:
    """Period (frames) maximising the periodogram near ``period``."""
    for width, n in ((span, 121), (span / 20, 121)):
        cand = period * np.linspace(1 - width, 1 + width, n)
        period = float(cand[np.argmax(_periodogram(hits, frames, cand))])
    return period


def _coherence(x: np.ndarray, frames: np.ndarray, period: float) -> complex:
    """Normalised Fourier coefficient of ``x`` at the beat frequency (|z| <= 1)."""
    x = x - x.mean()
    norm = np.sqrt(np.sum(x ** 2) * x.size)
    return complex(np.sum(x * np.exp(-2j * np.pi * frames / period)) / norm) if norm > 0 else 0j


def _coarse_phase(hits: np.ndarray, centre_y: np.ndarray, frames: np.ndarray, period: float) -> float:
    """Beat phase in frames from the fundamentals of the hits and of the body's height.

    Dancers often hit every half beat, which leaves the hits' fundamental weak and its phase
    uncertain; they also bounce down once per beat (the dance loops: down on the beat). The two
    normalised coefficients are added, so the stronger cue leads. This tells the beat from the
    off-beat, but not where in the beat the hits are: a fundamental is a mean over the cycle, and
    deep dips that come late, hits on the beat averaged with early off-beat hits, or a body that
    sinks after the hit (WAVEFILE: lowest 4-5 frames after its song's beats) pull it late.
    :func:`_phase` refines it.
    """
    z = _coherence(hits, frames, period) + _coherence(-centre_y, frames, period)
    # x ~ cos(2 pi (f - phase) / period) gives angle(z) = -2 pi phase / period
    return float((-np.angle(z) / (2 * np.pi) * period) % period)


#: Gaussian smoothing (frames) of the speed before its minima are taken as the dance's pauses:
#: just enough that a minimum between two nearly equal samples is not split by noise.
PAUSE_SMOOTHING = 0.75
#: Width (frames) of the kernel that counts pauses near a candidate beat phase.
PAUSE_KERNEL = 1.0
#: The phase is refined within this share of a beat either side of the coarse phase (less than
#: half, so that the refinement keeps the coarse phase's choice of beat over off-beat).
PHASE_SEARCH = 0.4


def _strict_minima(x: np.ndarray) -> np.ndarray:
    """Indices of samples below both neighbours (the ends never count), as ``scipy.signal.argrelmin(x)[0]``.

    Here in numpy because importing scipy.signal costs a second or more: the whole of a re-training
    that finds every other motion in the cache.
    """
    return np.flatnonzero((x[1:-1] < x[:-2]) & (x[1:-1] < x[2:])) + 1


def pauses(speed: np.ndarray, smoothing: float = PAUSE_SMOOTHING) -> np.ndarray:
    """Where the dance pauses: local minima of the smoothed speed, in (sub-)frames, shape (n,).

    ``smoothing`` is the Gaussian's width in frames (default :data:`PAUSE_SMOOTHING`; ``fps / 12``
    is the kinematic-beat definition of the Beat Align Score). A parabola through each minimum
    and its two neighbours places it between samples.
    """
    from scipy.ndimage import gaussian_filter1d

    s = gaussian_filter1d(np.asarray(speed, dtype=np.float64), smoothing)
    i = _strict_minima(s)
    i = i[(i > 0) & (i < s.size - 1)]
    a, b, c = s[i - 1], s[i], s[i + 1]
    den = a - 2 * b + c
    off = np.where(den > 0, 0.5 * (a - c) / np.where(den > 0, den, 1.0), 0.0)
    return i + np.clip(off, -0.5, 0.5)


def _phase(hits: np.ndarray, centre_y: np.ndarray, speed: np.ndarray, frames: np.ndarray, period: float) -> float:
    """Beat phase in frames: where the dance's pauses gather, near the coarse phase.

    Every pause (:func:`pauses`) counts once, however deep; among the phases within
    :data:`PHASE_SEARCH` of a beat around :func:`_coarse_phase`, the one with the most pauses
    within about :data:`PAUSE_KERNEL` frames wins. A style learns its moves on these beats, so
    its dances pause where the real dances paused most often: on the beat. The fundamental
    alone put the beats 2-3 frames after most pauses, and styles trained on such grids danced
    2-3 frames early (benchmarks/lag.py).
    """
    coarse = _coarse_phase(hits, centre_y, frames, period)
    x = pauses(speed) + frames[0]
    if x.size < 8:
        return coarse
    cand = coarse + np.arange(-PHASE_SEARCH * period, PHASE_SEARCH * period + 1e-9, 0.1)
    d = (x[None, :] - cand[:, None] + period / 2) % period - period / 2
    score = np.exp(-0.5 * (d / PAUSE_KERNEL) ** 2).sum(axis=1)
    return float(cand[int(np.argmax(score))] % period)


#: Round tempi considered by :func:`_round_period`: multiples of this many BPM.
ROUND_BPM_STEP = 0.5


def _pause_fit(x: np.ndarray, a: int, b: int, period: float, kernel: float = PAUSE_KERNEL) -> tuple[float, float]:
    """How well a grid of ``period`` frames lands on the pauses ``x`` (frames) in frames ``[a, b)``.

    For every phase (0.1-frame steps) each beat scores ``exp(-d² / 2 kernel²)``, ``d`` the
    distance to its nearest pause (the Beat Align Score's form, in frames); the best phase's mean
    is the fit. Returns the fit and its standard error (spread of the beats' scores over the
    square root of their number).
    """
    phases = np.arange(0.0, period, 0.1)
    k = np.arange(np.floor((a - period) / period), np.ceil(b / period) + 1)
    g = phases[:, None] + k[None, :] * period
    inside = (g >= a) & (g < b)
    j = np.clip(np.searchsorted(x, g), 1, x.size - 1)
    d = np.minimum(np.abs(g - x[j - 1]), np.abs(g - x[j]))
    v = np.where(inside, np.exp(-0.5 * (d / kernel) ** 2), 0.0)
    n = inside.sum(axis=1)
    mean = v.sum(axis=1) / np.maximum(n, 1)
    i = int(np.argmax(mean))
    sd = np.sqrt(np.sum(np.where(inside[i], (v[i] - mean[i]) ** 2, 0.0)) / max(n[i], 1))
    return float(mean[i]), float(sd / np.sqrt(max(n[i], 1)))


def _round_period(x: np.ndarray, a: int, b: int, period: float, fps: float) -> float:
    """The period of a round tempo when the pauses fit it as well as the periodogram's, else ``period``.

    Dance songs are mostly made in a DAW at a round tempo (an integer BPM, sometimes a half), so a
    round tempo is the prior. The candidates are the multiples of :data:`ROUND_BPM_STEP` BPM that
    drift less than one beat from the refined tempo over the dancing span (``60 / T`` BPM, the
    resolution of a tempo measured over ``T`` seconds). The best-fitting one (:func:`_pause_fit`)
    replaces the refined period if its fit is within one standard error of the refined period's:
    the data cannot tell them apart, and the prior can. The periodogram weighs every dip by its
    depth, and a dancer whose bounce moves across the beat (WAVEFILE: from the off-beat to 2-3
    frames late) pulls it off the song's tempo (135.4 BPM for a 135.0 song); the pauses, each
    counted once, do not reject 135.0.
    """
    if x.size < 8:
        return period
    bpm = 60.0 * fps / period
    lobe = 60.0 / ((b - a) / fps)
    cand = np.arange(np.ceil((bpm - lobe) / ROUND_BPM_STEP), np.floor((bpm + lobe) / ROUND_BPM_STEP) + 1) * ROUND_BPM_STEP
    cand = cand[cand > 0]
    if cand.size == 0:
        return period
    fit, se = _pause_fit(x, a, b, period)
    fits = [_pause_fit(x, a, b, 60.0 * fps / c)[0] for c in cand]
    i = int(np.argmax(fits))
    return 60.0 * fps / float(cand[i]) if fits[i] >= fit - se else period


def _confidence(hits: np.ndarray, frames: np.ndarray, period: float, phase: float) -> float:
    """Mean over 8-beat windows of the hits' resultant length on the beat circle, weighted by energy."""
    ang = 2 * np.pi * (frames - phase) / period
    win = int(round(8 * period))
    r, w = [], []
    for s in range(0, max(1, frames.size - win + 1), max(1, win // 2)):
        h = hits[s:s + win]
        tot = h.sum()
        if tot <= 0:
            continue
        r.append(np.abs(np.sum(h * np.exp(1j * ang[s:s + win]))) / tot)
        w.append(tot)
    if not w:
        return 0.0
    return float(np.average(r, weights=w))


def _downbeat_scores(p: np.ndarray, hits: np.ndarray, fps: float, beat_frames: np.ndarray,
                     meter: int) -> tuple[np.ndarray, np.ndarray]:
    """Score per beat-in-bar offset (pose novelty across bar lines plus hit strength), bar by bar.

    Returns
    -------
    scores : ndarray, shape (meter,)
        Standardised across the offsets; the largest is the downbeat's offset.
    per_bar : ndarray, shape (n_distinct_bars, meter)
        The beats' own scores bar by bar (their column means are about ``scores``), one row per
        distinct bar: a bar whose key poses repeat an earlier bar's (a copy-pasted move, a tiled
        loop) adds no evidence, so a one-bar loop is one sample however often it repeats.
    """
    n = p.shape[0]
    bf = beat_frames[(beat_frames >= 0) & (beat_frames <= n - 1)]
    # key poses at the beats, relative to the centre bone (the first body joint). A dancer
    # lands the first pose of a new move on beat 1, so the pose at the downbeat belongs to the
    # bar after it: the novelty at beat b compares beats b-meter..b-1 with b..b+meter-1
    rel = p - p[:, :1]
    pose = np.stack([rel[int(round(f))].ravel() for f in bf])
    nb = pose.shape[0]
    from scipy.spatial.distance import cdist   # here: 0.05 s to import, and a grid from a song never needs it
    d = cdist(pose, pose)   # (nb, nb) Euclidean, without an (nb, nb, dims) temporary
    nov = np.zeros(nb)
    L = meter
    if nb >= 2 * L:
        # every L x L block of d at once (a view, no copy); each block's mean as d[rows, cols].mean()
        blocks = sliding_window_view(d, (L, L))
        b = np.arange(L, nb - L + 1)
        cross = blocks[b - L, b].mean(axis=(1, 2))
        within = 0.5 * (blocks[b - L, b - L].mean(axis=(1, 2)) + blocks[b, b].mean(axis=(1, 2)))
        nov[b] = cross - within
    valid = np.zeros(nb, bool)
    valid[L:nb - L + 1] = True
    # hit strength near each beat (+-2 frames)
    strength = np.array([hits[max(0, int(round(f)) - 2):int(round(f)) + 3].max() for f in bf])
    offset = np.arange(nb) % meter

    def per_beat(x):
        """Each beat's value standardised as its offset's mean is (so that the offsets' means are z-scores)."""
        means = np.array([x[(offset == j) & valid].mean() for j in range(meter)])
        sd = means.std()
        return (x - means.mean()) / sd if sd > 0 else x * 0

    c = per_beat(nov) + HIT_WEIGHT * per_beat(strength)
    scores = np.array([c[(offset == j) & valid].mean() for j in range(meter)])
    # per bar (beats meter*i .. meter*i + meter-1, all valid), the beats' scores: the bars are the samples
    bars = [i for i in range(nb // meter) if valid[i * meter:(i + 1) * meter].all()]
    per_bar = np.array([c[i * meter:(i + 1) * meter] for i in bars]).reshape(-1, meter)
    # a bar whose key poses repeat an earlier bar's (a copy-pasted move, a tiled loop) is no new sample
    tiny = 0.01 * np.median(d[np.triu_indices(nb, 1)]) if nb > 1 else 0.0
    beats_of = np.asarray(bars, dtype=np.int64)[:, None] * meter + np.arange(meter)     # (n_bars, meter)
    same = np.all(d[beats_of[:, None, :], beats_of[None, :, :]] <= tiny, axis=2)         # (n_bars, n_bars)
    keep = []
    for n_i in range(len(bars)):
        if not same[n_i, keep].any():
            keep.append(n_i)
    return scores, per_bar[keep]


def _clearly_better(diff: np.ndarray) -> bool:
    """Whether per-bar score differences, shape (n_bars,), are positive beyond their noise.

    Their mean must exceed :data:`DOWNBEAT_TIE_SE` standard errors (paired over bars). Fewer than
    two distinct bars are no evidence: nothing tells a cue of the move from chance.
    """
    if diff.size < 2:
        return False
    return bool(diff.mean() > DOWNBEAT_TIE_SE * diff.std(ddof=1) / np.sqrt(diff.size))


def movement_onset(speed: np.ndarray) -> int:
    """First frame where the body moves at dancing speed (:data:`MIN_DANCE_SPEED`), or 0."""
    on = np.flatnonzero(np.asarray(speed) >= MIN_DANCE_SPEED)
    return int(on[0]) if on.size else 0


def _label(motion, name) -> str:
    """What to call the motion in messages: the caller's name (a file), else its model name.

    A VMD's model name is the model it was made for (often the same for many dances), so it is
    only a last resort and says so.
    """
    if name:
        return str(name)
    model = getattr(motion, "model_name", "")
    return f"the motion (made for model {model!r})" if model else "the motion"


def analyze_motion(motion, meter: int = 4, bpm: float | None = None, bpm_range=BPM_RANGE,
                   start: float | None = None, end: float | None = None, skeleton=None,
                   min_confidence: float = 0.1, name: str | None = None, world_positions=None) -> MotionBeats:
    """Tempo, beats and bar lines of a dance from its motion; see the module docstring.

    Parameters
    ----------
    motion : Motion
    meter : int
        Beats per bar.
    bpm : float, optional
        Known tempo: only phase and downbeat are estimated (the period is still refined
        within ±0.5 %).
    bpm_range : (float, float)
        Tempi to consider.
    start, end : float, optional
        Seconds: the span to analyse (default: the detected dancing span).
    skeleton : Skeleton, optional
        For forward kinematics (default: the standard skeleton).
    min_confidence : float
        Below this the motion has no steady beat (real dances here: 0.13-0.42; a walk 0.89).
    name : str, optional
        What to call the motion in messages: pass its file path. Without it the messages can only
        say which model the motion was made for.
    world_positions : ndarray, shape (n_frames, n_bones, 3), optional
        ``forward_kinematics(motion, skeleton)[0]``, when already computed.

    Raises
    ------
    NoBeatError
        The motion does not move, dances for less than 8 beats, or has no steady beat.
    ParameterError
        Bad arguments.
    """
    label = _label(motion, name)
    meter = int(meter)
    if meter < 1:
        raise ParameterError(f"meter must be >= 1, got {meter}")
    lo_bpm, hi_bpm = float(bpm_range[0]), float(bpm_range[1])
    if not (0 < lo_bpm < hi_bpm):
        raise ParameterError(f"bpm_range must be (low, high) with 0 < low < high, got {bpm_range}")
    if bpm is not None and not (np.isfinite(bpm) and bpm > 0):
        raise ParameterError(f"bpm must be a positive number, got {bpm}")
    fps = float(motion.fps)
    if motion.n_frames < 3:
        raise NoBeatError(f"no steady beat found in {label}: only {motion.n_frames} frames")
    p = world_joints(motion, skeleton, world_positions)
    speed = joint_speed(p, fps)
    hits = hit_signal(speed, fps)
    n = speed.size

    if start is None and end is None:
        a, b = active_span(speed, fps)
    else:
        a = 0 if start is None else int(np.clip(round(start * fps), 0, n))
        b = n if end is None else int(np.clip(round(end * fps), 0, n))
    if b <= a or speed[a:b].max(initial=0.0) <= 1e-6:
        raise NoBeatError(f"no steady beat found in {label}: it does not move")
    slow = 60.0 * fps / (bpm if bpm is not None else lo_bpm)
    if b - a < 8 * slow:
        raise NoBeatError(f"no steady beat found in {label}: it moves for only {(b - a) / fps:.1f} s "
                          f"(need 8 beats, {8 * slow / fps:.1f} s)")
    level = float(speed[a:b].mean())
    if level < MIN_DANCE_SPEED:
        raise NoBeatError(f"no steady beat found in {label}: it barely moves (mean joint speed "
                          f"{level:.2f} units/s < {MIN_DANCE_SPEED})")

    h = hits[a:b]
    frames = np.arange(a, b, dtype=np.float64)
    if h.sum() <= 0:
        raise NoBeatError(f"no steady beat found in {label}: its speed never dips")
    if bpm is None:
        period = _refine(h, frames, _coarse_period(h, fps, (lo_bpm, hi_bpm)))
        period = _round_period(pauses(speed[a:b]) + a, a, b, period, fps)
    else:
        period = _refine(h, frames, 60.0 * fps / bpm, span=0.005)
    phase = _phase(h, p[a:b, 0, 1], speed[a:b], frames, period)
    conf = _confidence(h, frames, period, phase)
    if conf < min_confidence:
        raise NoBeatError(f"no steady beat found in {label} (confidence {conf:.2f} < {min_confidence})")

    # beats over the whole motion, extrapolated at the steady tempo
    k0 = int(np.ceil((0 - phase) / period - 1e-9))
    k1 = int(np.floor((motion.n_frames - 1 - phase) / period + 1e-9))
    k = np.arange(k0, k1 + 1)
    beat_frames = phase + k * period
    inside = (beat_frames >= a) & (beat_frames < b)
    from_start = False
    if meter > 1 and inside.sum() >= 3 * meter:
        scores, per_bar = _downbeat_scores(p[a:b], h, fps, beat_frames[inside] - a, meter)
        # scores[j]: beats whose index (counted from the first inside beat) = j mod meter
        first = int(np.flatnonzero(inside)[0])
        j = int(np.argmax(scores))
        srt = np.sort(scores)
        spread = scores.std()
        margin = float((srt[-1] - srt[-2]) / spread) if spread > 0 else 0.0
        # a dance starts its first move on a bar line: when the onset of movement is on a beat
        # (and starts the span analysed, at most a bar before it), that beat is beat 1 unless the
        # scores tell another offset from it beyond their noise
        onset = movement_onset(speed)
        u = (onset - phase) / period
        prior = int((int(round(u)) - k[first]) % meter)
        starts = a - meter * period <= onset < b
        if starts and abs(u - round(u)) <= ONSET_ON_BEAT and prior != j and \
                not _clearly_better(per_bar[:, j] - per_bar[:, prior]):
            j, from_start = prior, True
        down_k = k[first] + j
    else:
        scores = np.zeros(max(meter, 1))
        margin = 0.0
        down_k = k[0]
    numbers = ((k - down_k) % meter) + 1
    grid = BeatGrid(beat_frames / fps, numbers)
    return MotionBeats(grid=grid, tempo=60.0 * fps / period, confidence=conf,
                       downbeat_scores=scores, downbeat_margin=margin, active=(a / fps, b / fps),
                       downbeat_from_start=from_start)


def grid_from_motion(motion, meter: int = 4, bpm: float | None = None, bpm_range=BPM_RANGE,
                     start: float | None = None, end: float | None = None, skeleton=None,
                     min_confidence: float = 0.1, name: str | None = None, world_positions=None) -> BeatGrid:
    """The beat grid of a dance from its motion alone (see :func:`analyze_motion`).

    Returns
    -------
    BeatGrid
        Constant-tempo beats over the whole motion, seconds from frame 0 (``motion.start_frame``
        is not added), beat numbers 1..meter with 1 = downbeat.
    """
    return analyze_motion(motion, meter=meter, bpm=bpm, bpm_range=bpm_range, start=start, end=end,
                          skeleton=skeleton, min_confidence=min_confidence, name=name,
                          world_positions=world_positions).grid


def grid_lag(motion, grid: BeatGrid, skeleton=None, sigma: float = 0.05, world_positions=None) -> tuple[int, int]:
    """How many frames a dance's pauses sit off a given beat grid (a song's, in motion time).

    The dance's kinematic beats are the local minima of its mean body-joint speed smoothed by a
    Gaussian of ``fps / 12`` frames (the definition of :func:`gpchoreo.measure.beat_metrics.kinematic_beats`);
    every whole-frame shift ``s`` of the grid's beats within half a beat is scored by the Beat Align
    Score (for each beat, ``exp(-d² / 2 sigma²)`` with ``d`` the distance to the nearest kinematic
    beat, averaged), as :func:`gpchoreo.measure.beat_metrics.beat_lag` does, and the best shift is the lag.

    Parameters
    ----------
    motion : Motion
    grid : BeatGrid
        Beats in motion time (seconds from frame 0).
    skeleton : Skeleton, optional
    sigma : float
        Seconds.
    world_positions : ndarray, shape (n_frames, n_bones, 3), optional
        ``forward_kinematics(motion, skeleton)[0]``, when already computed.

    Returns
    -------
    lag : int
        Frames; negative = the dance pauses before the grid's beats. A song offset
        ``audio_start_frame + lag`` would put them on the beats.
    n_beats : int
        Grid beats inside the motion that were compared (0: no lag could be measured).
    """
    from scipy.ndimage import gaussian_filter1d

    fps = float(motion.fps)
    if motion.n_frames < 3:
        return 0, 0
    speed = gaussian_filter1d(joint_speed(world_joints(motion, skeleton, world_positions), fps), fps / 12.0)
    kin = _strict_minima(speed) / fps
    beats = np.asarray(grid.times, dtype=np.float64)
    beats = beats[(beats >= 0) & (beats <= (motion.n_frames - 1) / fps)]
    if kin.size == 0 or beats.size < 8:
        return 0, int(beats.size)
    half = int(np.floor(np.median(np.diff(beats)) * fps / 2))
    shifts = np.arange(-half, half + 1)
    shifts = shifts[np.lexsort((shifts, np.abs(shifts)))]  # ties: the smallest shift wins
    score = []
    for s in shifts:
        b = beats + s / fps
        j = np.clip(np.searchsorted(kin, b), 1, max(1, kin.size - 1))
        d = np.minimum(np.abs(b - kin[j - 1]), np.abs(b - kin[np.minimum(j, kin.size - 1)]))
        score.append(np.mean(np.exp(-d ** 2 / (2 * sigma ** 2))))
    return int(shifts[int(np.argmax(score))]), int(beats.size)
