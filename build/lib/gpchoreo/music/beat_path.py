"""The dynamic-programming beat path (Ellis 2007), as librosa 0.11's ``beat.beat_track`` computes it.

Why not call librosa: importing ``librosa.beat`` compiles a numba function that librosa does not cache
(its local-score convolution), about 1.4 s on this machine on every run, a third of ``gpchoreo beats`` on a
4-minute song. The path itself is a few array operations per frame, so it is written out here in numpy
and checked against ``librosa.beat.beat_track`` on real songs (``tests/test_beat_path.py``: the same beat
frames).

The steps, as in librosa: the onset envelope over its standard deviation is smoothed with a Gaussian of
1/32 beat; each frame's best predecessor lies 1/2 to 2 beats back, scored by its cumulative score minus
``tightness`` times the squared log ratio of the interval to the beat period; the path is read back from
the last local maximum of the cumulative score above half their median; frames at either end whose local
score is at most half the RMS of the smoothed beat scores are dropped.

:func:`steady_beat_frames` is not librosa's: a second pass after that path, against the path's own local
period with a higher tightness, which undoes the path's half-beat slips through syncopated stretches (see
its docstring). :func:`beat_frames` itself is unchanged by it and still gives librosa's frames.
"""

from __future__ import annotations

import numpy as np


def _local_score(env: np.ndarray, frames_per_beat: np.ndarray) -> np.ndarray:
    """(n,) the normalised envelope smoothed with a Gaussian of 1/32 beat (same-mode), per frame's tempo."""
    n = env.size
    if frames_per_beat.size == 1:
        fpb = frames_per_beat[0]
        window = np.exp(-0.5 * (np.arange(-fpb, fpb + 1) * 32.0 / fpb) ** 2)
        return np.convolve(env, window, mode="full")[window.size // 2: window.size // 2 + n]
    out = np.zeros(n)
    for fpb in np.unique(frames_per_beat):
        window = np.exp(-0.5 * (np.arange(-fpb, fpb + 1) * 32.0 / fpb) ** 2)
        full = np.convolve(env, window, mode="full")[window.size // 2: window.size // 2 + n]
        sel = frames_per_beat == fpb
        out[sel] = full[sel]
    return out


def _cumulative(score: np.ndarray, frames_per_beat: np.ndarray, tightness: float):
    """Backlinks (n,) int and cumulative scores (n,) of the path."""
    n = score.size
    backlink = np.full(n, -1, dtype=np.int64)
    cum = np.empty(n)
    thresh = 0.01 * score.max()
    first = True
    tv = frames_per_beat.size > 1
    tight = float(np.float32(tightness))   # librosa passes it as float32
    for i in range(n):
        fpb = frames_per_beat[i if tv else 0]
        hi = i - int(np.round(fpb / 2))
        lo = max(i - int(2 * fpb), 0)       # candidates hi, hi - 1, ..., lo (nearest first, as librosa)
        best = -1
        if hi >= lo and hi >= 0:
            loc = np.arange(hi, lo - 1, -1)
            cand = cum[loc] - tight * (np.log(i - loc) - np.log(fpb)) ** 2
            k = int(np.argmax(cand))          # the first maximum: the nearest of tied predecessors
            best = int(loc[k])
            cum[i] = score[i] + cand[k]
        else:
            cum[i] = score[i]
        if first and score[i] < thresh:
            backlink[i] = -1
        else:
            backlink[i] = best
            first = False
    return backlink, cum


def _local_maxima(x: np.ndarray) -> np.ndarray:
    """(n,) bool: ``x[i] > x[i - 1]`` and ``x[i] >= x[i + 1]`` (the first frame against itself, the last
    against nothing after it), as ``librosa.util.localmax``."""
    prev = np.concatenate([x[:1], x[:-1]])
    nxt = np.concatenate([x[1:], x[-1:]])
    return (x > prev) & (x >= nxt)


def beat_frames(onset_envelope: np.ndarray, bpm, fps: float, tightness: float = 100.0,
                trim: bool = True) -> np.ndarray:
    """Beat frames of the dynamic-programming path through an onset envelope.

    Parameters
    ----------
    onset_envelope : ndarray, shape (n_frames,)
        Onset strength per frame.
    bpm : float or ndarray, shape (n_frames,)
        The tempo, one for the song or one per frame (BPM).
    fps : float
        Frames per second of the envelope.
    tightness : float
        How strongly beat intervals keep to the tempo.
    trim : bool
        Drop weak frames at either end (librosa's ``trim``).

    Returns
    -------
    ndarray of int, shape (n_beats,)
        Frame indices, increasing.
    """
    bpm = np.atleast_1d(np.asarray(bpm, dtype=np.float64))
    frames_per_beat = np.round(fps * 60.0 / bpm)
    return _path(onset_envelope, frames_per_beat, frames_per_beat, tightness, trim)


def steady_beat_frames(onset_envelope: np.ndarray, beats: np.ndarray, tightness: float, window: int,
                       trim: bool = True) -> np.ndarray:
    """The first path ``beats`` with its half-beat slips undone by a second, steadier path.

    Not part of librosa's algorithm: a separate step after :func:`beat_frames`. That path scores each beat
    interval against one period (per frame at most), so a slip of half a beat spread over a few intervals a
    little short costs almost nothing at tightness 100 (five intervals at 0.9 of the period: 100 * 5 *
    log(0.9)^2 = 5.6, less than one strong onset), and a syncopated stretch, whose off-beats carry more
    onset than its beats, pulls the path onto the off-beats and back. A higher tightness stops the slips but
    cannot follow a song's tempo drift (rubato, a ritardando, a live band) against a fixed period.

    Here a second path is run against the first path's own period, measured per beat over ``window`` beats
    (a straight slope from beat ``k - window/2`` to ``k + window/2``: a half-beat slip inside the window
    changes it by ``0.5 / window``), kept unrounded (a period of 21.5 frames rounded to 22 would make a tight
    path drift by half a frame per beat), and read back from the frame of best cumulative score within a
    quarter period of the first path's last beat, so both end on the same beat. The second path replaces
    the first only on stretches where (a) the two agreed before and after (before the first agreement the
    first path is kept: an intro may be rubato, and there is no earlier phase to keep) and (b) the first
    path sat on the other half-beat lane (median distance to the second path's beats over 0.35 of a beat),
    not merely moved over to a new phase a beat or two sooner than the stiffer path could.

    Parameters
    ----------
    onset_envelope : ndarray, shape (n_frames,)
        Onset strength per frame (the envelope the first path followed).
    beats : ndarray of int, shape (n_beats,)
        The first path's beat frames (increasing).
    tightness : float
        How strongly the second path's intervals keep to the local period.
    window : int
        Beats over which the local period is measured (even).
    trim : bool
        Drop weak frames at either end of the second path, as :func:`beat_frames`.

    Returns
    -------
    ndarray of int, shape (n_beats2,)
        Frame indices, increasing; ``beats`` itself when it has fewer than 2 beats or nothing is replaced.
    """
    beats = np.asarray(beats, dtype=np.int64)
    env = np.asarray(onset_envelope)
    if beats.size < 2 or env.size == 0 or not env.any():
        return beats
    k = np.arange(beats.size)
    half = max(1, window // 2)
    a = np.clip(k - half, 0, beats.size - 1)
    b = np.clip(k + half, 0, beats.size - 1)
    period = (beats[b] - beats[a]) / np.maximum(b - a, 1).astype(np.float64)   # (n_beats,) frames
    period = np.interp(np.arange(env.size), beats, period)                      # (n_frames,)
    # the Gaussian smoothing (1/32 beat wide) does not need the exact period; rounding keeps its loop short
    second = _path(env, np.round(period), period, tightness, trim, end_near=int(beats[-1]))
    return _undo_slips(beats, second)


AGREE = 0.125      # beats of the two paths this close (in periods) are the same beat
OTHER_LANE = 0.35  # a stretch whose beats are this far apart (median, in periods) is on the other lane


def _undo_slips(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """``first`` (n1,) with the stretches where it sat on the other half-beat lane taken from ``second``
    (n2,): inner stretches between beats the two share, whose median distance is over ``OTHER_LANE``."""
    if second.size < 2:
        return first
    period = float(np.median(np.diff(first)))
    j = np.clip(np.searchsorted(first, second), 1, first.size - 1)
    nearest = np.where(second - first[j - 1] < first[j] - second, first[j - 1], first[j])
    apart = np.abs(second - nearest) / period                 # (n2,) 0 = the same beat, 0.5 = the other lane
    agree = apart <= AGREE
    shared = np.flatnonzero(agree)
    if shared.size < 2:
        return first
    take = np.zeros(second.size, dtype=bool)
    k = shared[0]
    while k < shared[-1]:
        e = k
        while not agree[e]:
            e += 1
        if e > k and np.median(apart[k:e]) > OTHER_LANE:
            take[k - 1:e + 1] = True                           # the stretch with its two shared beats
        k = e + 1
    if not take.any():
        return first
    drop = np.zeros(first.size, dtype=bool)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], take.astype(np.int8), [0]])))
    for a, e in zip(edges[0::2], edges[1::2]):                   # each run [a, e) of taken beats
        drop |= (first > second[a] - AGREE * period) & (first < second[e - 1] + AGREE * period)
    out = np.sort(np.concatenate([first[~drop], second[take]]))
    return out[np.concatenate([[True], np.diff(out) > 0.25 * period])]


def _path(onset_envelope: np.ndarray, fpb_smooth: np.ndarray, fpb: np.ndarray, tightness: float,
          trim: bool, end_near: int | None = None) -> np.ndarray:
    """The path through ``onset_envelope`` with frames per beat ``fpb_smooth`` for the local score's
    smoothing and ``fpb`` for the interval penalty (each (1,) or (n_frames,)); read back from librosa's
    tail (the last local maximum of the cumulative score above half their median) or, given
    ``end_near``, from the best cumulative score within a quarter beat of that frame."""
    env = np.asarray(onset_envelope)
    if not np.issubdtype(env.dtype, np.floating):
        env = env.astype(np.float64)
    if env.size == 0 or not env.any():
        return np.zeros(0, dtype=np.int64)
    # normalised in the envelope's own precision, smoothed in float64 (as librosa's gufunc loops are chosen)
    norm = (env / (env.std(ddof=1) + np.finfo(env.dtype).tiny)).astype(np.float64)
    # librosa's same-mode loop never reaches the first frame's value; kept so, to give the same path
    norm[0] = 0.0
    score = _local_score(norm, fpb_smooth)
    backlink, cum = _cumulative(score, fpb, tightness)

    if end_near is None:
        peaks = _local_maxima(cum)
        threshold = 0.5 * np.median(cum[peaks]) if peaks.any() else 0.0
        ok = np.flatnonzero(peaks & (cum >= threshold))
        tail = int(ok[-1]) if ok.size else cum.size - 1
    else:
        end_near = int(np.clip(end_near, 0, cum.size - 1))
        q = int(round(float(fpb[end_near if fpb.size > 1 else 0]) / 4))
        lo, hi = max(0, end_near - q), min(cum.size, end_near + q + 1)
        tail = lo + int(np.argmax(cum[lo:hi]))
    beats = np.zeros(env.size, dtype=bool)
    n = tail
    while n >= 0:
        beats[n] = True
        n = backlink[n]

    w = np.hanning(5)
    smooth = np.convolve(score[beats], w)[w.size // 2: score.size + w.size // 2]
    threshold = 0.5 * np.sqrt(np.mean(smooth ** 2)) if trim else 0.0
    n = 0
    while n < score.size and score[n] <= threshold:
        beats[n] = False
        n += 1
    n = score.size - 1
    while n >= 0 and score[n] <= threshold:
        beats[n] = False
        n -= 1
    return np.flatnonzero(beats)
