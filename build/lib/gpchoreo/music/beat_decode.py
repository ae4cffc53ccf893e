"""From frame-wise beat and downbeat activations to beats, bar lines and meter (issue 21), in numpy.

Two hidden Markov models, each decoded by Viterbi, in the spirit of the dynamic Bayesian networks of
Krebs, Böck & Widmer (2015) that madmom uses, written afresh:

1. :func:`decode_beats`, the beats: a *beat-pointer* state space. A state is a beat period ``tau`` (frames,
   one of ``n_tempi`` log-spaced values over the allowed tempo range) and a phase ``k = 0 .. tau-1`` (frames
   since the last beat). The phase advances by one frame per frame; at the end of a period the next beat
   begins, and only there may the tempo change, with a probability that falls exponentially in the relative
   change of period (``tempo_change``). A frame within the first ``1 / beat_share`` of a period is a *beat
   region* and is scored by the beat activation ``p``, any other frame by ``1 - p``. So the decoded tempo may
   drift and jump (a ritardando, a bridge), but only by as much as the activations pay for.
2. :func:`decode_bars`, the bar lines: over the decoded beats, a state is (meter, position in the bar). The
   position advances by one beat per beat; at a bar's end the meter may change (rarely), and a bar may be
   cut short (an inserted 2/4 bar, a lost beat: rarer still). Position 1 is scored by the downbeat
   activation at the beat, the others by its complement.

Times in the public functions are seconds; the activations are at ``fps`` frames per second.
"""

from __future__ import annotations

import numpy as np

from ..errors import NoBeatError, ParameterError
from .beatgrid import BeatGrid

TINY = 1e-7


def tempo_periods(fps: float, bpm_range=(55.0, 215.0), n_tempi: int = 60) -> np.ndarray:
    """Beat periods in frames (integers, ascending, distinct), log-spaced over ``bpm_range``."""
    lo, hi = float(bpm_range[0]), float(bpm_range[1])
    if not (0 < lo < hi):
        raise ParameterError(f"beat decoder: tempo range must satisfy 0 < min < max (got {bpm_range})")
    shortest, longest = int(np.floor(60.0 * fps / hi)), int(np.ceil(60.0 * fps / lo))
    shortest = max(shortest, 2)
    taus = np.unique(np.rint(np.exp(np.linspace(np.log(shortest), np.log(longest), n_tempi))).astype(np.int64))
    return taus


def decode_beats(act: np.ndarray, fps: float = 100.0, bpm_range=(55.0, 215.0), n_tempi: int = 60,
                 tempo_change: float = 100.0, beat_share: float = 16.0, edge: float = 0.15) -> np.ndarray:
    """The most likely beat times under the beat-pointer model.

    Parameters
    ----------
    act : ndarray of float, shape (T,)
        Beat activation per frame, in [0, 1].
    fps : float
        Frames per second.
    bpm_range : (float, float)
        Tempi the beats may take, BPM.
    n_tempi : int
        Beat periods considered (log-spaced; fewer when the range has fewer whole-frame periods).
    tempo_change : float
        How strongly a change of period at a beat is penalised: the transition weight from period ``a`` to
        ``b`` is ``exp(-tempo_change * |b / a - 1|)`` (normalised per ``a``).
    beat_share : float
        The beat region is the first ``max(1, tau / beat_share)`` frames of a period; the beat is reported at
        the region's middle.
    edge : float
        Only the frames from the first to the last whose activation reaches ``edge`` are decoded (the model
        would otherwise carry its beats on through silence before and after the music).

    Returns
    -------
    ndarray of float64, shape (n,)
        Beat times in seconds (frame / fps), increasing.
    """
    p = np.clip(np.asarray(act, dtype=np.float64).reshape(-1), TINY, 1 - TINY)
    loud = np.flatnonzero(p >= edge)
    if loud.size < 2:
        return np.zeros(0)
    first = int(loud[0])
    p = p[first:int(loud[-1]) + 1]
    n = p.size
    taus = tempo_periods(fps, bpm_range, n_tempi)
    m = taus.size
    starts = np.concatenate([[0], np.cumsum(taus)[:-1]])   # flat index of (j, k=0)
    ends = starts + taus - 1                                 # flat index of (j, tau_j - 1)
    n_states = int(taus.sum())
    phase = np.arange(n_states) - np.repeat(starts, taus)
    tau_of = np.repeat(taus, taus)
    in_beat = phase < np.maximum(1, tau_of / beat_share)
    ratio = taus[None, :] / taus[:, None]
    log_t = -tempo_change * np.abs(ratio - 1.0)
    log_t -= np.log(np.exp(log_t).sum(axis=1, keepdims=True))   # rows: from period a, sum to 1
    log_beat, log_off = np.log(p), np.log((1 - p) / (beat_share - 1))
    # uniform start over all states
    delta = np.where(in_beat, log_beat[0], log_off[0]) - np.log(n_states)
    back = np.empty((n, m), dtype=np.int16 if m < 32767 else np.int32)
    back[0] = -1
    shift = np.empty(n_states)
    for t in range(1, n):
        cand = delta[ends][:, None] + log_t                    # (from a, to b)
        best_from = np.argmax(cand, axis=0)
        shift[1:] = delta[:-1]                                 # (j, k-1) -> (j, k) inside a period
        shift[starts] = cand[best_from, np.arange(m)]
        back[t] = best_from
        delta = shift + np.where(in_beat, log_beat[t], log_off[t])
    # back-track beat by beat: a state (j, k) at frame t was (j, 0) at frame t - k
    s = int(np.argmax(delta))
    j = int(np.searchsorted(starts, s, side="right") - 1)
    k = s - int(starts[j])
    t = n - 1
    beats = []
    while True:
        t0 = t - k
        if t0 < 0:
            break
        beats.append(t0 + (max(1, int(np.ceil(taus[j] / beat_share))) - 1) / 2)
        if t0 == 0:
            break
        j = int(back[t0, j])
        t, k = t0 - 1, int(taus[j]) - 1
    return (first + np.array(beats[::-1], dtype=np.float64)) / fps


def beat_values(act: np.ndarray, beats: np.ndarray, fps: float = 100.0, reach: float = 0.03) -> np.ndarray:
    """The largest activation within ``reach`` seconds of each beat, shape (n,)."""
    a = np.asarray(act, dtype=np.float64).reshape(-1)
    f = np.rint(np.asarray(beats) * fps).astype(np.int64)
    r = max(0, int(round(reach * fps)))
    idx = np.clip(f[:, None] + np.arange(-r, r + 1)[None, :], 0, a.size - 1)
    return a[idx].max(axis=1)


def decode_bars(down: np.ndarray, meters=(3, 4), meter_change: float = 1e-3, cut_bar: float = 1e-4,
                meter_prior=None) -> np.ndarray:
    """Beat numbers (1 = downbeat) for a sequence of beats from their downbeat activations.

    Parameters
    ----------
    down : ndarray of float, shape (n,)
        Downbeat activation at each beat, in [0, 1].
    meters : sequence of int
        Bar lengths in beats that the song may use.
    meter_change : float
        Probability that a bar of one meter is followed by a bar of another.
    cut_bar : float
        Probability, at each beat after the first of a bar, that the bar ends there (a shorter bar).
    meter_prior : sequence of float, optional
        Start probabilities of the meters (default: equal).

    Returns
    -------
    ndarray of int64, shape (n,)
        Position of each beat in its bar, from 1.
    """
    meters = [int(x) for x in meters]
    if not meters or min(meters) < 1:
        raise ParameterError(f"bar decoder: meters must be positive (got {meters})")
    d = np.clip(np.asarray(down, dtype=np.float64).reshape(-1), TINY, 1 - TINY)
    # states: (meter index, position) flattened
    states = [(mi, pos) for mi, mm in enumerate(meters) for pos in range(mm)]
    ns = len(states)
    log_a = np.full((ns, ns), -np.inf)
    index = {s: i for i, s in enumerate(states)}
    for (mi, pos), i in index.items():
        mm = meters[mi]
        if pos < mm - 1:
            log_a[i, index[mi, pos + 1]] = np.log(1 - cut_bar) if pos >= 1 else 0.0
            if pos >= 1:
                log_a[i, index[mi, 0]] = np.log(cut_bar)
        else:
            others = len(meters) - 1
            log_a[i, index[mi, 0]] = np.log(1 - meter_change) if others else 0.0
            for mj in range(len(meters)):
                if mj != mi:
                    log_a[i, index[mj, 0]] = np.log(meter_change / others)
    is_down = np.array([pos == 0 for _, pos in states])
    obs = np.where(is_down[None, :], np.log(d)[:, None], np.log(1 - d)[:, None])
    prior = np.ones(len(meters)) if meter_prior is None else np.asarray(meter_prior, dtype=np.float64)
    start = np.array([np.log(prior[mi] / prior.sum() / meters[mi]) for mi, _ in states])
    delta = start + obs[0]
    back = np.zeros((d.size, ns), dtype=np.int64)
    for i in range(1, d.size):
        cand = delta[:, None] + log_a
        back[i] = np.argmax(cand, axis=0)
        delta = cand[back[i], np.arange(ns)] + obs[i]
    s = int(np.argmax(delta))
    path = [s]
    for i in range(d.size - 1, 0, -1):
        s = int(back[i, s])
        path.append(s)
    return np.array([states[s][1] + 1 for s in path[::-1]], dtype=np.int64)


def decode(act: np.ndarray, fps: float = 100.0, meters=(3, 4), bpm_range=(55.0, 215.0),
           name: str = "<audio>") -> BeatGrid:
    """Beats and bar lines of a song from its (T, 2) beat and downbeat activations.

    Raises
    ------
    NoBeatError
        Fewer than two beats were found.
    """
    act = np.asarray(act, dtype=np.float64)
    if act.ndim != 2 or act.shape[1] != 2:
        raise ParameterError(f"beat decoder: activations must have shape (T, 2), got {act.shape}")
    beats = decode_beats(act[:, 0], fps, bpm_range)
    if beats.size < 2:
        raise NoBeatError(f"no steady beat found in {name}: the network found {beats.size} beats")
    numbers = decode_bars(beat_values(act[:, 1], beats, fps), meters)
    return BeatGrid(beats, numbers)
