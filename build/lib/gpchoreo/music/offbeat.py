"""The off-beat check: beats moved to their half-way points where those carry more of what a beat carries.

The dynamic-programming path (:mod:`.beat_path`) can sit on the off-beats, for a whole song (hi-hats or
off-beat chords louder than the beat) or for a stretch it slipped into and out of. :func:`offbeat_check`
tests the whole song first, then each stretch between the points where the path itself moved half a beat;
the stretches come from a change-point test on the per-beat cue (:func:`mean_shifts`, a CUSUM binary
segmentation at a significance level) and the path's own lane moves (:func:`lane_move`, :func:`lane_split`).
Chosen on fresh part A and the TUNE part (issue 9, session 6; every setting in ``docs/beats.md``).
"""

from __future__ import annotations

import numpy as np

from .meter import sample_at

OFFBEAT_RATIO = 1.15    # the half-way points carry this much more low-band onset than the beats: on the off-beats
STRETCH_MIN = 16        # beats (4 bars of 4/4) a stretch needs for its own off-beat check
STRETCH_BLOCK = 4       # beats per block of the shift test (a bar of 4/4); its cuts are known to within a block
LANE = 0.25             # a stretch's ends must move the path this far off its lattice (beats; 0.5 = the other lane)
LANE_FIT = 16           # beats per straight line on either side of a stretch's end (:func:`lane_move`)
#: the 1 % critical value of the supremum of a Brownian bridge (Kolmogorov's distribution): a CUSUM of a
#: series without a shift in its mean exceeds it by chance once in a hundred tests
SHIFT_CRITICAL = 1.628


def beat_cue(feat, t: np.ndarray) -> np.ndarray:
    """(n,) of ``feat`` (:class:`~gpchoreo.music.features.Features`): low band plus half the full-band onset at times ``t`` (s): what a beat carries more of than an
    off-beat (kick and bass sit on the beat more than hats and off-beat chords do)."""
    return sample_at(feat.low, t, feat.fps) + 0.5 * sample_at(feat.onset, t, feat.fps)


def offbeat_check(feat, t: np.ndarray) -> np.ndarray:
    """The beats ``t`` (s, increasing, n >= 2), moved to their half-way points where those carry more beat cue.

    First for the whole song: if the half-way points carry ``OFFBEAT_RATIO`` times the beats' cue, the whole
    path is on the off-beats. Otherwise per stretch, for a path that slipped onto the off-beats for a while
    and came back (or did not): the song is cut where the per-beat difference of cue (half-way point minus
    beat) shifts its mean (:func:`mean_shifts`, a CUSUM test at 1 %, so the cuts come from a
    significance level rather than a run length), but a cut is kept only where the path itself moved about
    half a beat off its lattice near it (:func:`lane_move` at least ``LANE``), and it is put on
    the beat where the path moved (:func:`lane_split`). A stretch between kept cuts of at least
    ``STRETCH_MIN`` beats whose half-way points win by the same ratio is moved to them. The second condition
    keeps a section whose bass or chords sit on the off-beats while the path stays put from being shifted:
    moving it would put a half-beat jump into a steady grid, while moving a stretch the path slipped into
    takes one out.

    Parameters
    ----------
    feat : gpchoreo.music.features.Features
        The song's frame features (``low``, ``onset``, ``fps`` are read).
    t : ndarray, shape (n,)
        Beat times, seconds.

    Returns
    -------
    ndarray, shape (m,)
        Beat times, seconds, increasing (``t`` itself when nothing moves).
    """
    mids = 0.5 * (t[:-1] + t[1:])
    on_beats, on_mids = beat_cue(feat, t), beat_cue(feat, mids)
    if on_mids.mean() > OFFBEAT_RATIO * on_beats.mean():
        return mids
    if t.size <= 2 * STRETCH_MIN:
        return t
    shifts = mean_shifts(on_mids - on_beats[:-1], STRETCH_MIN, STRETCH_BLOCK, SHIFT_CRITICAL)
    if not shifts:
        return t
    # the test places a cut to within a block: look for the path's own lane move (a line through the
    # stretch before and one through the stretch after, so another move does not bend them) near it, and
    # keep the cut, at the beat where the path moved, only if it did: where the cue shifts but the path
    # kept its phase, moving one side would put a half-beat jump into a steady grid
    cuts = [0]
    for i, c in enumerate(shifts):
        lo, hi = cuts[-1], shifts[i + 1] if i + 1 < len(shifts) else t.size
        near = [(abs(m), k) for k in range(c - STRETCH_BLOCK, c + STRETCH_BLOCK + 1)
                if (m := lane_move(t, k, STRETCH_BLOCK, LANE_FIT, lo, hi)) is not None]
        move, k = max(near) if near else (0.0, c)
        if move >= LANE:
            k = lane_split(t, k, STRETCH_BLOCK, LANE_FIT, lo, hi)
            if cuts[-1] < k < t.size:
                cuts.append(k)
    cuts.append(t.size)
    period = float(np.median(np.diff(t)))
    out, flipped = [], []
    for a, b in zip(cuts[:-1], cuts[1:]):
        # the half-way points of beats a .. b - 1 (the last beat's own half-way point lies between this
        # stretch and the next, which is on the other lane: a quarter of a beat off both)
        move = b - 1 - a >= STRETCH_MIN and on_mids[a:b - 1].mean() > OFFBEAT_RATIO * on_beats[a:b - 1].mean()
        seg = mids[a:b - 1] if move else t[a:b]
        if out and (move or flipped[-1]) and seg.size and seg[0] - out[-1][-1] > 1.5 * period:
            # a slip by half a beat left an interval of about two beats at this end: its middle is a beat
            seg = np.concatenate([[0.5 * (out[-1][-1] + seg[0])], seg])
        out.append(seg)
        flipped.append(move)
    if not any(flipped):
        return t
    t = np.concatenate(out)
    return t[np.concatenate([[True], np.diff(t) > 0.25 * period])]


def mean_shifts(x: np.ndarray, min_len: int, block: int = 4, critical: float = SHIFT_CRITICAL) -> list[int]:
    """Where the mean of a per-beat series shifts: binary segmentation with a CUSUM test.

    The series is averaged over blocks of ``block`` beats (a bar of 4/4: within a bar the beats differ by
    their place in it, which is not a change), then split recursively at the block where the CUSUM
    ``|S_j - j/J S_J| / (sigma sqrt(J))`` peaks, as long as that peak exceeds ``critical`` (the test's
    significance, not a run length) and both sides keep ``min_len`` beats. ``sigma`` is the blocks' noise,
    estimated robustly from the median absolute difference of neighbouring blocks, which a few shifts do not
    inflate.

    Parameters
    ----------
    x : ndarray, shape (n,)
        One value per beat.
    min_len : int
        Beats each part must keep (at least ``block``).
    block : int
        Beats per block.
    critical : float
        Critical value of the normalised CUSUM (1.358 / 1.628 / 1.949 for 5 / 1 / 0.1 %).

    Returns
    -------
    list of int
        Beat indices (increasing, multiples of ``block``, inside (0, n)) where a new part starts.
    """
    x = np.asarray(x, dtype=np.float64)
    n_blocks = x.size // block
    m = max(1, min_len // block)
    if n_blocks < 2 * m:
        return []
    y = x[:n_blocks * block].reshape(n_blocks, block).mean(axis=1)
    d = np.diff(y)
    sigma = 1.4826 * np.median(np.abs(d - np.median(d))) / np.sqrt(2.0)
    if not sigma > 0:
        return []
    cuts: list[int] = []
    todo = [(0, n_blocks)]
    while todo:
        a, b = todo.pop()
        J = b - a
        if J < 2 * m:
            continue
        s = np.cumsum(y[a:b])
        j = np.arange(1, J + 1)
        stat = np.abs(s - j / J * s[-1]) / (sigma * np.sqrt(J))
        stat[:m - 1] = 0.0        # a split after block m - 1 leaves m blocks on the left
        stat[J - m:] = 0.0
        k = int(np.argmax(stat))
        if stat[k] <= critical:
            continue
        c = a + k + 1
        cuts.append(c)
        todo += [(a, c), (c, b)]
    return sorted(c * block for c in cuts)


def lane_move(t: np.ndarray, c: int, gap: int = 4, fit: int = 16, lo: int = 0, hi: int | None = None) -> float | None:
    """How far (in beats, wrapped to [-0.5, 0.5)) the beats ``t`` move off their lattice at beat ``c``.

    A straight line through the ``fit`` beats before ``c - gap`` and one through the ``fit`` beats after
    ``c + gap`` (the ``gap`` leaves out the few intervals over which a path slips), both read at index
    ``c``; their difference over the mean period. About 0 where the path keeps its phase (any tempo drift
    over ``2 gap`` beats is small), about +-0.5 where it moved to the other half-beat lane.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Beat times, increasing (any unit).
    c : int
        Beat index.
    gap, fit : int
        Beats left out on either side of ``c``, and beats per line.
    lo, hi : int
        The lines use beats ``lo .. hi - 1`` only (the stretches on either side of ``c``: a line through
        another move would read part of it).

    Returns
    -------
    float or None
        None when either side has fewer than 4 beats.
    """
    lines = _lines(t, c, gap, fit, lo, hi)
    if lines is None:
        return None
    p1, p2 = lines
    period = 0.5 * (p1[0] + p2[0])
    if not period > 0:
        return None
    move = (np.polyval(p2, c) - np.polyval(p1, c)) / period
    return float((move + 0.5) % 1.0 - 0.5)


def lane_split(t: np.ndarray, c: int, gap: int = 4, fit: int = 16, lo: int = 0, hi: int | None = None) -> int:
    """The first beat within ``gap`` of ``c`` that lies nearer the line after ``c`` than the line before it
    (the lines of :func:`lane_move`): where a move of the path happened, to the beat; ``c`` if none."""
    lines = _lines(t, c, gap, fit, lo, hi)
    if lines is None:
        return c
    p1, p2 = lines
    for k in range(max(0, c - gap), min(t.size, c + gap + 1)):
        if abs(t[k] - np.polyval(p2, k)) < abs(t[k] - np.polyval(p1, k)):
            return k
    return c


def _lines(t: np.ndarray, c: int, gap: int, fit: int, lo: int = 0, hi: int | None = None):
    """(slope, intercept) of beat time against index through the ``fit`` beats before ``c - gap`` and the
    ``fit`` beats from ``c + gap``, within ``lo .. hi - 1``; None when either side has fewer than 4 beats."""
    hi = t.size if hi is None else min(hi, t.size)
    a0, a1 = max(lo, c - gap - fit), max(lo, c - gap)
    b0, b1 = min(hi, c + gap), min(hi, c + gap + fit)
    if a1 - a0 < 4 or b1 - b0 < 4:
        return None
    return np.polyfit(np.arange(a0, a1), t[a0:a1], 1), np.polyfit(np.arange(b0, b1), t[b0:b1], 1)
