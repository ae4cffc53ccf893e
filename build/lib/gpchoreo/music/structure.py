"""Music structure: which bars repeat the music of an earlier bar (a second chorus, a repeated verse).

Real choreographies repeat their dance where the music repeats, so the dance generator may copy the move
of bar ``i`` into bar ``j`` when :func:`repeated_bars` says ``j -> i``.

Method
------
1. **Bar-synchronous features.** One STFT (n_fft 2048, hop 512, computed in chunks so memory stays
   bounded), from which a chroma vector (12, harmony) and MFCCs 1-13 of a 40-band log-mel spectrogram
   (timbre; MFCC 0, the loudness, is left out) per frame. Each bar is cut into ``meter`` equal parts (its
   beats, for a steady tempo) and the frames of each part are averaged; chroma is L2-normalised per part
   (so a quiet and a loud pass of the same chord match), MFCCs are z-scored per coefficient over the song.
   The parts of a bar are concatenated, so the order of the beats inside the bar counts.
2. **Bar-to-bar similarity.** For the chroma block and the MFCC block separately, the cosine similarity
   of the bar vectors after subtracting the song's mean bar (the centring makes what all bars share, e.g.
   the key and the mix, not count as a repeat); the matrix ``S`` is the mean of the two cosines.
3. **Threshold, adaptive per song.** The off-diagonal similarities (lags >= ``min_run``) are mostly pairs of
   unrelated bars; their spread is estimated from the lower half of the distribution only, which the
   repeats (the upper tail) do not reach: ``sigma = median - percentile_15.87`` (one standard deviation
   for a normal), and ``thr = clip(median + K_SIGMA * sigma, FLOOR, CAP)``. A song whose bars are all
   alike in parts (a loop-based track, blocky sections) has a wide background and gets a higher
   threshold; the floor keeps chance similarities of noise-like songs out (white noise: 99th percentile
   0.3), the cap keeps real but not sample-identical repeats in even when the spread is large. A plain
   percentile of all pairs fails when a song repeats exactly for more than that share of its pairs
   (the threshold climbs to ~1 and only bit-identical copies count).
4. **Repeated sections, not single similar bars.** In the lag domain, the diagonal ``S[j, j - L]`` for
   every lag ``L >= min_run``: bars above ``thr`` form runs (a single bar below it between two above is
   bridged: a fill or a variation inside a repeated section); runs of at least ``min_run`` bars are
   repeated sections, "bars ``j0..j1`` repeat bars ``j0-L..j1-L``".
5. **Earliest source.** Bars are resolved in time order: bar ``j``'s candidates ``j - L`` (one per
   section covering it) are replaced by their own sources, and the earliest wins, so a third chorus
   points to the first, not to the second.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .beatgrid import BeatGrid
from .spectrum import power_chunks

N_FFT = 2048
HOP = 512
N_MELS = 40
N_MFCC = 13             # MFCC 1..13 (0 dropped: loudness)
CHUNK_SECONDS = 60.0
K_SIGMA = 3.0           # threshold: this many background standard deviations above the median ...
FLOOR = 0.35            # ... but at least this (centred cosines of unrelated bars sit near 0; noise p99 0.3)
CAP = 0.7               # ... and at most this
SILENCE_RMS = 1e-4      # below this the song (or a bar) counts as silent


@dataclass
class Structure:
    """Result of :func:`analyse_structure`.

    Attributes
    ----------
    similarity : ndarray (n_bars, n_bars)
        Bar-to-bar similarity in [-1, 1] (1 on the diagonal for a bar with sound).
    threshold : float
        The similarity above which a bar pair counts as a repeat.
    sections : list of (j0, j1, i0, i1)
        Detected stripes, inclusive bar ranges: bars ``j0..j1`` repeat bars ``i0..i1`` (``j - i`` = lag).
    repeats : dict int -> int
        ``{j: i}``, bar ``j``'s music first appeared at bar ``i < j`` (earliest source).
    """

    similarity: np.ndarray
    threshold: float
    sections: list = field(default_factory=list)
    repeats: dict = field(default_factory=dict)


def _frame_features(y: np.ndarray, sr: int) -> tuple[np.ndarray, np.ndarray]:
    """Chroma (n_frames, 12) and MFCC 1..N_MFCC (n_frames, N_MFCC) per frame, chunk by chunk."""
    import scipy.fft

    from . import filterbanks   # librosa's banks without importing librosa (numba compiles on import)

    n = y.shape[0]
    n_frames = 1 + n // HOP
    chroma_fb = filterbanks.chroma(sr, N_FFT).astype(np.float32)
    mel_fb = filterbanks.mel(sr, N_FFT, N_MELS, min(8000.0, sr / 2)).astype(np.float32)
    chroma = np.empty((n_frames, 12), dtype=np.float32)
    mfcc = np.empty((n_frames, N_MFCC), dtype=np.float32)
    for f0, f1, spec in power_chunks(y, sr, N_FFT, HOP, CHUNK_SECONDS):
        chroma[f0:f1] = spec @ chroma_fb.T
        logmel = 10.0 * np.log10(np.maximum(spec @ mel_fb.T, 1e-10))
        mfcc[f0:f1] = scipy.fft.dct(logmel, type=2, norm="ortho", axis=1)[:, 1:N_MFCC + 1]
    return chroma, mfcc


def _segment_means(x: np.ndarray, edges: np.ndarray, fps: float) -> np.ndarray:
    """Mean of frame rows of ``x`` (n_frames, d) within each time span ``edges`` (m, 2) seconds -> (m, d).

    A span shorter than one frame takes the frame at its start.
    """
    n = x.shape[0]
    cs = np.concatenate([np.zeros((1, x.shape[1])), np.cumsum(x, axis=0, dtype=np.float64)])
    f0 = np.clip(np.round(edges[:, 0] * fps).astype(np.int64), 0, n - 1)
    f1 = np.clip(np.round(edges[:, 1] * fps).astype(np.int64), f0 + 1, n)
    return (cs[f1] - cs[f0]) / (f1 - f0)[:, None]


def bar_features(samples, sr: int, grid: BeatGrid) -> tuple[np.ndarray, np.ndarray]:
    """Bar-synchronous chroma and timbre features.

    Parameters
    ----------
    samples : ndarray of float, shape (n,)
        Mono audio.
    sr : int
        Sample rate in Hz.
    grid : BeatGrid
        The song's beats (audio seconds).

    Returns
    -------
    chroma : ndarray (n_bars, meter * 12)
        Per-part L2-normalised chroma, the ``meter`` parts of each bar concatenated.
    mfcc : ndarray (n_bars, meter * N_MFCC)
        Per-part MFCC 1..13, z-scored per coefficient over the song.
    """
    y = np.asarray(samples, dtype=np.float32).reshape(-1)
    bars = grid.bars
    m = max(1, grid.meter)
    nb = bars.shape[0]
    if nb == 0 or y.size == 0:
        return np.zeros((nb, 12 * m)), np.zeros((nb, N_MFCC * m))
    chroma_f, mfcc_f = _frame_features(y, sr)
    # each bar in `m` equal parts: its beats when the tempo is steady, and defined for irregular bars too
    k = np.arange(m + 1) / m
    cuts = bars[:, :1] + (bars[:, 1:] - bars[:, :1]) * k[None, :]  # (nb, m+1)
    edges = np.stack([cuts[:, :-1].reshape(-1), cuts[:, 1:].reshape(-1)], axis=1)
    fps = sr / HOP
    c = _segment_means(chroma_f, edges, fps)
    c /= np.maximum(np.linalg.norm(c, axis=1, keepdims=True), 1e-9)
    f = _segment_means(mfcc_f, edges, fps)
    f = (f - f.mean(axis=0)) / np.maximum(f.std(axis=0), 1e-6)
    return c.reshape(nb, m * 12), f.reshape(nb, m * N_MFCC)


def _centred_cosine(x: np.ndarray) -> np.ndarray:
    """(n, n) cosine similarity of the rows of ``x`` after subtracting their mean row."""
    z = x - x.mean(axis=0, keepdims=True)
    z /= np.maximum(np.linalg.norm(z, axis=1, keepdims=True), 1e-9)
    return z @ z.T


def bar_similarity(chroma: np.ndarray, mfcc: np.ndarray) -> np.ndarray:
    """(n_bars, n_bars) similarity: mean of the centred cosines of the chroma and MFCC blocks."""
    return 0.5 * (_centred_cosine(chroma) + _centred_cosine(mfcc))


def adaptive_threshold(similarity: np.ndarray, min_lag: int = 1) -> float:
    """``clip(median + K_SIGMA * (median - percentile_15.87), FLOOR, CAP)`` of ``S[j, i]``, ``j - i >= min_lag``.

    The spread comes from the lower half of the distribution, which the repeats do not reach.
    """
    n = similarity.shape[0]
    j, i = np.tril_indices(n, k=-max(1, min_lag))
    if j.size == 0:
        return float("inf")
    v = similarity[j, i]
    med = float(np.median(v))
    sigma = med - float(np.percentile(v, 15.87))
    return float(np.clip(med + K_SIGMA * sigma, FLOOR, CAP))


def find_sections(similarity: np.ndarray, threshold: float, min_run: int = 4) -> list[tuple[int, int, int, int]]:
    """Stripes in the lag domain: runs of >= ``min_run`` bars at one lag ``L >= min_run`` above ``threshold``.

    Returns
    -------
    list of (j0, j1, i0, i1)
        Inclusive bar ranges, bars ``j0..j1`` repeating ``i0..i1 = j0-L..j1-L``; sorted by ``j0``, then lag.
    """
    s = np.asarray(similarity)
    n = s.shape[0]
    out = []
    for lag in range(max(1, min_run), n):
        j = np.arange(lag, n)
        hit = s[j, j - lag] > threshold
        # bridge a single miss between two hits (a fill, a variation inside the repeated section)
        if hit.size >= 3:
            gap = ~hit[1:-1] & hit[:-2] & hit[2:]
            hit[1:-1] |= gap
        # runs of True
        d = np.diff(np.concatenate([[0], hit.astype(np.int8), [0]]))
        starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
        for a, b in zip(starts, ends):
            if b - a >= min_run:
                out.append((int(j[a]), int(j[b - 1]), int(j[a] - lag), int(j[b - 1] - lag)))
    out.sort(key=lambda r: (r[0], r[0] - r[2]))
    return out


def resolve_sources(sections, n_bars: int) -> dict[int, int]:
    """``{j: i}`` from the sections, each bar pointing to the earliest bar that had its music.

    Bars are taken in time order, so a candidate source ``j - L`` is already resolved to its own source.
    """
    cands: dict[int, list[int]] = {}
    for j0, j1, i0, _ in sections:
        for j in range(j0, j1 + 1):
            cands.setdefault(j, []).append(i0 + (j - j0))
    src: dict[int, int] = {}
    for j in sorted(cands):
        if j >= n_bars:
            continue
        src[j] = min(src.get(i, i) for i in cands[j])
    return src


def analyse_structure(samples, sr: int, grid: BeatGrid, min_run: int = 4, threshold: float | None = None) -> Structure:
    """Bar similarity, repeated sections and each repeated bar's earliest source (see the module notes).

    Parameters
    ----------
    samples : ndarray of float, shape (n,)
        Mono audio as :func:`gpchoreo.io.audio.load_audio` returns it.
    sr : int
        Sample rate in Hz.
    grid : BeatGrid
        The song's beats (audio seconds).
    min_run : int
        Shortest repeated section and shortest lag, in bars.
    threshold : float, optional
        Similarity above which two bars count as the same music; adaptive per song when None.
    """
    min_run = max(1, int(min_run))
    y = np.asarray(samples, dtype=np.float32).reshape(-1)
    nb = grid.n_bars
    if nb < 2 * min_run or y.size == 0 or float(np.sqrt(np.mean(y.astype(np.float64) ** 2))) < SILENCE_RMS:
        return Structure(similarity=np.zeros((nb, nb)), threshold=float("inf"))
    c, f = bar_features(y, sr, grid)
    s = bar_similarity(c, f)
    # a silent bar has no music to repeat (its features are numerical noise)
    bars = grid.bars
    a = np.clip((bars[:, 0] * sr).astype(np.int64), 0, y.size)
    b = np.clip((bars[:, 1] * sr).astype(np.int64), 0, y.size)
    rms = np.array([np.sqrt(np.mean(y[p:q].astype(np.float64) ** 2)) if q > p else 0.0 for p, q in zip(a, b)])
    silent = rms < SILENCE_RMS
    s[silent, :] = 0.0
    s[:, silent] = 0.0
    thr = adaptive_threshold(s, min_run) if threshold is None else float(threshold)
    sections = find_sections(s, thr, min_run)
    return Structure(similarity=s, threshold=thr, sections=sections, repeats=resolve_sources(sections, nb))


def repeated_bars(samples, sr: int, grid: BeatGrid, min_run: int = 4, threshold: float | None = None) -> dict[int, int]:
    """Bars whose music repeats an earlier bar: ``{j: i}`` with ``i < j`` the first time that music appeared.

    Parameters are those of :func:`analyse_structure`. Bars with no repeat are absent; a song with fewer
    than ``2 * min_run`` bars, or silent, gives ``{}``.
    """
    return analyse_structure(samples, sr, grid, min_run, threshold).repeats
