"""The song's tempo from its onset envelope, and where a song (or a DJ mix) changes tempo.

One tempo for the song, from a comb over the onset envelope's autocorrelation (the beat
period ``P`` must show at ``P, 2P, 3P, 4P``, which tells the beat from the 2/3- and 3/4-multiples that
ternary rhythms produce; every candidate's comb spans the same time, so a two-bar loop does not pull
the tempo down an octave), weighted by a log-normal prior on dance tempi (around 120 BPM, 0.75 octave).
The comb cannot choose between a beat and its half (at half the tempo it sums the even multiples of the
period, which strong and weak beats make the larger), so the prior chooses; its choice is doubled when
the double's half-way points recur too (that level is itself divided, so it is the beat and not the
eighth notes of a slower one: :func:`_metrical_level`). A level that looks like a dotted grouping of
a beat 1.5 times as fast (its third-points recur and its half-way points do not, :func:`_dotted_figure`)
is kept, but the confidence says so and the warning names the faster tempo: in a 12/8 or 6/8 song the
same figure can be as high, so it does not move the level.
Its steadiness, the comb value times the square root of the number of frames (noise of any length
scores about 1), is the first test against silence, noise and speech; everything above that is danced.
Audio below it is refused only when it also holds no notes (:mod:`.tonality`: spectral peaks that keep
their frequency for 0.4 s, on many semitones): a drumless waltz or a rubato passage is danced with a tempo
confidence of 0, so the user is warned.
A song is cut into tempo windows only when a window's tempo is not a metrical relative of the song's
(x1/2, 2/3, 3/4, 4/3, 3/2, 2) and explains that window clearly better (a DJ mix, not a steady song):
:func:`local_tempo`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from .confidence import Z_REFUSE, dotted_confidence, level_confidence

PRIOR_BPM = 120.0       # centre of the tempo prior (dance music: waltz 84-90, cha-cha 120-128, pop 70-180)
PRIOR_OCTAVES = 0.75    # its width (standard deviation in octaves); chosen on the TUNE part of the benchmark
COMB = 4                # the beat period must show at 1..COMB times itself
#: Tempi the tracker considers (BPM). The top is madmom's (its DBN's default range is 55-215): fast songs
#: (Vocaloid, chiptune, metal) have beats at 200-215 that the level check (:func:`_metrical_level`) can only
#: reach if the range does; with 200 a 200-BPM game track stayed at 100 (fresh part A: jewels).
BPM_RANGE = (60.0, 215.0)
SUBDIVISION = 0.5       # a level is a beat (not the eighth notes) if its half-way points recur half as much as it
#: A level looks like a dotted grouping (three eighth notes) of a beat 1.5 times as fast when its third-points
#: recur more than its half-way points by this much (both against its comb score; :func:`_dotted_figure`),
#: and the tempo level is then doubtful. Chosen on fresh part A and TUNE (session 8): A's two songs at 2/3
#: of madmom's tempo are at 0.69 and 1.35, its songs at madmom's tempo at most 0.55 (start1-jt), TUNE's at
#: most 0.12; the middle of A's gap. It only warns: a synthetic 12/8 drum pattern reaches 0.71-0.81 at its
#: own (right) level (docs/beats.md, session 8).
THIRDS = 0.62
OCTAVE_SNAP = 0.03      # the double of a tempo is looked for within this (natural-log) distance


def _acf(x: np.ndarray, max_lag: int) -> np.ndarray:
    """Normalised autocorrelation (lags 0..max_lag) via FFT."""
    x = x - x.mean()
    n = x.size
    size = 1 << int(np.ceil(np.log2(2 * n)))
    f = np.fft.rfft(x, size)
    r = np.fft.irfft(f * np.conj(f), size)[: max_lag + 1]
    r = r / np.maximum(np.arange(n, n - max_lag - 1, -1), 1)  # unbiased
    return r / r[0] if r[0] > 0 else np.zeros_like(r)


def _comb(r: np.ndarray, lags: np.ndarray, span: float | None = None) -> np.ndarray:
    """Mean autocorrelation ``r`` at the multiples of each of ``lags`` (frames; multiples past ``r`` skipped).

    With ``span`` None, the multiples 1..COMB. With ``span`` (frames), every multiple up to ``span`` (and at
    least 1..COMB), so that every tempo's comb looks as far back in time: with 1..COMB only, a slow
    candidate reaches lags twice as long as its double, and music that repeats strongly at two bars (a
    loop, a riff) favours the slow one - a 30-s excerpt of a 130-BPM jazz song came out at 65.
    """
    total = np.zeros(lags.size)
    count = np.zeros(lags.size)
    grid = np.arange(r.size)
    kmax = COMB if span is None else max(COMB, int(np.ceil(span / max(float(lags.min()), 1e-9))))
    for k in range(1, kmax + 1):
        ok = k * lags < r.size - 1
        if span is not None and k > COMB:
            ok &= k * lags <= span * 1.0001
        total[ok] += np.interp(k * lags[ok], grid, r)
        count[ok] += 1
    return total / np.maximum(count, 1)


def _prior(bpms: np.ndarray) -> np.ndarray:
    return np.exp(-0.5 * (np.log2(bpms / PRIOR_BPM) / PRIOR_OCTAVES) ** 2)


def _recurrence(r: np.ndarray, lag: float, span: float, fractions) -> float:
    """Mean autocorrelation ``r`` at the lags ``(k + f) * lag`` (frames) up to ``span``, over ``f`` in
    ``fractions`` and k = 0, 1, ...: how strongly those points between beats of period ``lag`` recur."""
    k = np.arange(int(span / lag) + 1)
    at = np.concatenate([(k + f) * lag for f in fractions])
    at = at[(at <= span * 1.0001) & (at < r.size - 1)]
    if at.size == 0:
        return 0.0
    return float(np.interp(at, np.arange(r.size), r).mean())


def _subdivision(r: np.ndarray, lag: float, span: float) -> float:
    """Mean autocorrelation ``r`` at the half-way lags ``(k + 1/2) * lag`` (frames) up to ``span``: whether
    the points half-way between beats of period ``lag`` recur, i.e. whether that level is itself divided."""
    return _recurrence(r, lag, span, (0.5,))


def _comb_peak_near(bpms: np.ndarray, score: np.ndarray, bpm: float) -> int | None:
    """Index of the best comb candidate within ``OCTAVE_SNAP`` of ``bpm`` if it is a peak of the comb
    (a local maximum above 0), else None: no beat there."""
    near = np.flatnonzero(np.abs(np.log(bpms / bpm)) < OCTAVE_SNAP)
    if near.size == 0:
        return None
    j = int(near[np.argmax(score[near])])
    if score[j] <= 0 or not 0 < j < len(bpms) - 1 or score[j] < max(score[j - 1], score[j + 1]):
        return None
    return j


def _metrical_level(r: np.ndarray, bpms: np.ndarray, lags: np.ndarray, score: np.ndarray, i: int,
                    span: float, hi: float) -> tuple[int, float | None, int | None]:
    """Index into ``bpms`` of the beat level: the prior's choice ``i``, or its double when that is a beat.

    The comb cannot tell a beat from its half: at half the tempo it sums only the even multiples of the
    beat period, which a metrical hierarchy (strong and weak beats) makes the larger, so the level is left
    to the prior, and a 180-BPM beat becomes 90. What tells them apart is one level further down: a beat
    is divided (eighth notes, off-beat hi-hats or chords half-way between beats recur at the beat period),
    while the fastest regular pulse of a song (the eighth notes of a 90-BPM rumba or of a waltz) is not
    divided again. So the double ``2 * bpms[i]`` (if allowed) is taken when its half-way points recur at
    least ``SUBDIVISION`` times as strongly as its beats do (:func:`_subdivision` against its comb score).
    The half is never taken: the prior already prefers ~120 BPM to ~60, and the same measure does not tell
    the two fresh-set tracks where madmom's beat is half ours (the prior's choice divided 0.21 times as
    strongly as its beats) from right ones (0.24-0.25: a tango, a game track). Where a song has both a divided 170-BPM pulse and an
    85-BPM one, either is a beat a listener may tap; this picks the faster, as madmom does on most such
    game tracks (not on all: ``docs/beats.md``).

    Parameters
    ----------
    r : ndarray (max_lag + 1,)
        Normalised autocorrelation of the onset envelope.
    bpms, lags, score : ndarray (n,)
        The candidate tempi (BPM), their periods (frames) and comb scores.
    i : int
        The prior's choice.
    span : float
        Frames every comb spans.
    hi : float
        Fastest allowed tempo (BPM).

    Returns
    -------
    index : int
        ``i`` or the double's index.
    divided : float or None
        How strongly the double's half-way points recur against its beats (the ratio compared with
        ``SUBDIVISION``); None where there is no double to weigh (out of range, or no comb peak there).
    double : int or None
        The double's index into ``bpms`` (None with ``divided``).
    """
    b2 = 2.0 * bpms[i]
    if b2 > hi * 1.0001:
        return i, None, None
    j = _comb_peak_near(bpms, score, b2)
    if j is None:
        return i, None, None  # no peak of the comb there: no beat at the double
    divided = _subdivision(r, float(lags[j]), span) / score[j]
    return (j if divided >= SUBDIVISION else i), float(divided), j


def _dotted_figure(r: np.ndarray, bpms: np.ndarray, lags: np.ndarray, score: np.ndarray, i: int,
                   span: float, hi: float) -> tuple[float | None, int | None]:
    """How much the level ``i`` looks like three eighth notes of a beat 1.5 times as fast.

    A straight beat with eighth notes has a comb peak at 1.5 times its period too (three eighth notes),
    and the prior, centred on 120 BPM, can prefer that slower pulse: a 165-BPM game track comes out at
    110, one beat in three on madmom's (beat F 0.38-0.41 on 11 fresh tracks). At such a level the points a
    third and two thirds of the way between beats recur (they are eighth notes and beats of the faster
    level) while its half-way points (sixteenth notes there) do not. A beat of its own is mostly divided in
    halves; but a 6/8 or 12/8 beat is divided in thirds too, and a synthetic 12/8 drum pattern scores as
    high as some of the dotted game tracks (0.71-0.81 against 0.65-1.50), so the figure makes the level
    doubtful (the warning names the 3/2) and never moves it.

    Parameters
    ----------
    r, bpms, lags, score, span, hi
        As for :func:`_metrical_level`.
    i : int
        The level chosen.

    Returns
    -------
    thirds : float or None
        Mean autocorrelation at the third-points of ``i`` minus that at its half-way points, over its comb
        score (compared with ``THIRDS``); None where there is no 3/2 to weigh (out of range, or no comb
        peak there).
    dotted : int or None
        The 3/2's index into ``bpms`` (None with ``thirds``).
    """
    b3 = 1.5 * bpms[i]
    if b3 > hi * 1.0001:
        return None, None
    j = _comb_peak_near(bpms, score, b3)
    if j is None:
        return None, None
    lag = float(lags[i])
    thirds = (_recurrence(r, lag, span, (1 / 3, 2 / 3)) - _subdivision(r, lag, span)) / score[i]
    return float(thirds), j


@dataclass(frozen=True)
class TempoEstimate:
    """The song's tempo and how it was chosen.

    Attributes
    ----------
    bpm : float
        Beats per minute (NaN when the envelope is too short).
    steadiness : float
        See :func:`estimate_tempo`.
    divided : float or None
        The metrical-level check's ratio (:func:`_metrical_level`): at least ``SUBDIVISION`` means the
        double of the prior's tempo was taken. None where no double was weighed.
    other_bpm : float or None
        The other metrical level weighed by the less sure of the two checks (see
        :func:`~gpchoreo.music.confidence.level_confidence` and :func:`~.confidence.dotted_confidence`):
        for the level check, the prior's tempo where the double was taken, the double where it was not;
        for the dotted check, the 3/2. None where no other level was weighed.
    thirds : float or None
        The dotted check's figure (:func:`_dotted_figure`): above ``THIRDS`` the level looks like three
        eighth notes of the 3/2. None where it was not weighed (no 3/2 in range or on a comb peak, or the
        double was taken).
    """

    bpm: float
    steadiness: float
    divided: float | None = None
    other_bpm: float | None = None
    thirds: float | None = None

    @property
    def level(self) -> float:
        """Confidence in [0, 1] of the metrical level: that of the less sure of the two checks."""
        return min(level_confidence(self.divided, SUBDIVISION), dotted_confidence(self.thirds, THIRDS))


def estimate_tempo(onset: np.ndarray, fps: float, bpm_range=BPM_RANGE) -> tuple[float, float]:
    """Tempo from a comb over the onset envelope's autocorrelation, with a prior on dance tempi and a check
    of the metrical level (:func:`_metrical_level`).

    Parameters
    ----------
    onset : ndarray (n_frames,)
    fps : float
        Frames per second.
    bpm_range : (float, float)
        Allowed tempi.

    Returns
    -------
    bpm : float
    steadiness : float
        Comb autocorrelation at the prior's tempo (before :func:`_metrical_level`) times ``sqrt(n_frames)``:
        about 1 for noise of any length, above 5 for music with a beat (see :data:`.confidence.Z_REFUSE`).
    """
    est = tempo_estimate(onset, fps, bpm_range)
    return est.bpm, est.steadiness


def tempo_estimate(onset: np.ndarray, fps: float, bpm_range=BPM_RANGE) -> TempoEstimate:
    """:func:`estimate_tempo` with what its metrical-level check weighed (:class:`TempoEstimate`)."""
    lo, hi = float(bpm_range[0]), float(bpm_range[1])
    if not 0 < lo < hi:
        raise ParameterError(f"bpm_range must be (low, high) with 0 < low < high, got {bpm_range}")
    # a multiple of the period counts only with three of it in the envelope (on a short clip the
    # autocorrelation at long lags rests on a few overlapping beats and is noise)
    max_lag = min(int(np.ceil(60.0 * fps / lo * COMB)) + 2, onset.size // 3)
    if max_lag < 4:
        return TempoEstimate(float("nan"), 0.0)
    r = _acf(onset, max_lag)
    bpms = np.exp(np.linspace(np.log(lo), np.log(hi), 800))
    lags = 60.0 * fps / bpms
    ok = lags < max_lag - 1
    if not np.any(ok):
        return TempoEstimate(float("nan"), 0.0)
    bpms, lags = bpms[ok], lags[ok]
    # every candidate's comb spans what the slowest one's 1..COMB multiples span
    span = min(COMB * 60.0 * fps / lo, max_lag - 2)
    score = _comb(r, lags, span=span)
    weighted = np.maximum(score, 0) * _prior(bpms)
    i = i_prior = int(np.argmax(weighted))
    divided = other = thirds = None
    if span >= COMB * 60.0 * fps / lo - 1e-9:
        # the level checks compare autocorrelations at a dozen lags: only where the envelope holds three
        # full spans (about 12 s at the default range; a 3-s clip's long lags are noise)
        i, divided, j = _metrical_level(r, bpms, lags, score, i, span, hi)
        if j is not None:
            other = float(bpms[i_prior] if i == j else bpms[j])
        if j is None or i != j:   # a doubled level is divided in halves (that is why it was taken)
            thirds, j3 = _dotted_figure(r, bpms, lags, score, i, span, hi)
            if j3 is not None and dotted_confidence(thirds, THIRDS) < level_confidence(divided, SUBDIVISION):
                other = float(bpms[j3])
    # parabolic refinement on the (log-spaced) grid
    if 0 < i < len(bpms) - 1:
        s0, s1, s2 = weighted[i - 1], weighted[i], weighted[i + 1]
        den = s0 - 2 * s1 + s2
        d = 0.5 * (s0 - s2) / den if den < 0 else 0.0
        bpm = float(np.exp(np.log(bpms[i]) + d * (np.log(bpms[1]) - np.log(bpms[0]))))
    else:
        bpm = float(bpms[i])
    # steadiness from the prior's level: naming the double the beat does not make the onsets less periodic
    # (so the level check never moves a song across the refusal line)
    return TempoEstimate(bpm, float(max(score[i_prior], 0.0) * np.sqrt(onset.size)), divided, other, thirds)


LOCAL_WINDOW = 60.0     # seconds of onset envelope per local tempo estimate
LOCAL_TOLERANCE = 0.04  # a local tempo this close to the song's is the song's
LOCAL_GAIN = 1.3        # a window's own tempo must explain it this much better than the song's
#: tempo ratios that are another metrical level of the same beat, not a new tempo
METRICAL_RATIOS = (0.5, 2 / 3, 0.75, 4 / 3, 1.5, 2.0)


def _metrical_relative(ratio: float, tol: float = 0.03) -> bool:
    return any(abs(ratio / m - 1.0) < tol for m in METRICAL_RATIOS)


def local_tempo(onset: np.ndarray, fps: float, bpm: float, bpm_range=BPM_RANGE):
    """Per-frame tempo for songs (or mixes) whose tempo changes, or the scalar ``bpm`` if it does not.

    The onset envelope is cut into windows of ``LOCAL_WINDOW`` s (half overlapping). A window keeps the
    song's tempo unless its own estimate differs by more than ``LOCAL_TOLERANCE``, is no metrical
    relative of the song's (``METRICAL_RATIOS``: a steady song whose eighth notes or half notes dominate
    a passage keeps its tempo), and explains the window ``LOCAL_GAIN`` times better than the song's tempo.

    Returns
    -------
    float or ndarray (n_frames,)
        BPM, per frame when the tempo changes.
    """
    win = int(LOCAL_WINDOW * fps)
    if onset.size < 2 * win:
        return bpm
    starts = np.arange(0, onset.size - win // 2, win // 2)
    centres, local = [], []
    changed = False
    for a in starts:
        seg = onset[a:a + win]
        if seg.size < win // 2:
            break
        b, steady = estimate_tempo(seg, fps, bpm_range)
        value = bpm
        if (np.isfinite(b) and steady >= 2 * Z_REFUSE and abs(b / bpm - 1) > LOCAL_TOLERANCE
                and not _metrical_relative(b / bpm)):
            r = _acf(seg, int(60 * fps / bpm_range[0] * COMB) + 2)
            at = _comb(r, 60.0 * fps / np.array([b, bpm]))
            if at[0] > LOCAL_GAIN * max(at[1], 0.0):
                value, changed = b, True
        centres.append(a + seg.size / 2)
        local.append(value)
    if not changed:
        return bpm
    # a step between windows, not a ramp: each frame takes the tempo of the nearest window centre
    idx = np.clip(np.searchsorted(np.asarray(centres), np.arange(onset.size)), 0, len(local) - 1)
    prev = np.clip(idx - 1, 0, len(local) - 1)
    c = np.asarray(centres)
    nearest = np.where(np.abs(np.arange(onset.size) - c[prev]) < np.abs(c[idx] - np.arange(onset.size)), prev, idx)
    return np.asarray(local)[nearest]
