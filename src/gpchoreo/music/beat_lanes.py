"""Holding the beat lane where the onsets move to the off-beats for a stretch.

The dynamic-programming beat path follows whichever of the two half-beat "lanes" (the beats, or the points
half-way between them) carries more onset. In some songs, for a stretch, the off-beats carry more: a cha-cha's
"cha-cha" on 4-and, a rumba's off-beat guitar, a breakdown where the kick stops. The path then slides half a
beat for that stretch and back (``benchmarks/beats.py --excerpts``: 5 of the 9 TUNE excerpt misses of issue
9, round 4). No single band tells the beats from the off-beats in all songs (on some the beats sit on the
bass, on others above it), but within a song the band *combination* that does usually stays the same.

So the song teaches its own contrast: on the first path (mostly right), which mel-band groups' onsets are
larger on the beats than half a beat later (a linear discriminant, :func:`band_contrast`). A second path
runs on the first envelope plus that contrast (:func:`contrast_envelope`), and is taken only where it keeps
to the other lane for a run of beats (:func:`merge_lanes`); elsewhere the first path's beats stay, so songs
where nothing slips keep their beats as they were.

The constants were chosen on the TUNE part of ``benchmarks/beats.py`` (songs and excerpts; every value of
a small grid around them gives the same count, see the README's beats section).
"""

from __future__ import annotations

import numpy as np

from .meter import sample_at

#: Ridge of the discriminant's within-lane covariance, as a share of its mean variance: without it, bands
#: that move together (a kick's broadband thump) get weights of opposite sign that cancel.
RIDGE = 0.3
#: The second path must keep to the other lane for this many beats in a row to replace the first one
#: (a beat or two half a beat away is a path bending around a fill, not a slipped stretch).
MIN_RUN = 4
#: A beat of the second path is on "the other lane" when it lies this far (in beat periods) from every
#: beat of the first path.
OTHER_LANE = (0.3, 0.7)


def band_contrast(bands: np.ndarray, beats: np.ndarray, fps: float, ridge: float = RIDGE) -> np.ndarray:
    """Weights of the band groups that tell the beats from the points half-way between them.

    Parameters
    ----------
    bands : ndarray (n_groups, n_frames)
        Onset envelope (spectral flux) of each group of mel bands.
    beats : ndarray (n_beats,)
        Beat times in seconds (the first path), n_beats >= 3.
    fps : float
        Frames per second.
    ridge : float
        Ridge added to the within-lane covariance, as a share of its mean variance.

    Returns
    -------
    ndarray (n_groups,)
        Fisher discriminant ``(S + ridge) ^ -1 (mean on the beats - mean half a beat later)``, scaled to a
        largest absolute weight of 1 (zeros if the lanes do not differ).
    """
    mids = 0.5 * (beats[:-1] + beats[1:])
    on = np.stack([sample_at(b, beats[1:], fps) for b in bands], axis=1)   # (n_beats - 1, n_groups)
    off = np.stack([sample_at(b, mids, fps) for b in bands], axis=1)
    d = on.mean(axis=0) - off.mean(axis=0)
    x = np.concatenate([on - on.mean(axis=0), off - off.mean(axis=0)])
    cov = x.T @ x / x.shape[0]
    cov += ridge * np.trace(cov) / cov.shape[0] * np.eye(cov.shape[0])
    w = np.linalg.solve(cov, d) if np.trace(cov) > 0 else np.zeros_like(d)
    top = np.abs(w).max()
    return w / top if top > 0 else w


def contrast_envelope(bands: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """(n_frames,) the bands weighted by ``weights``, clipped at 0 and scaled to unit standard deviation
    (zeros where nothing is left)."""
    env = np.maximum(0.0, weights @ bands)
    s = env.std()
    return env / s if s > 0 else env


def merge_lanes(first: np.ndarray, second: np.ndarray, min_run: int = MIN_RUN) -> np.ndarray:
    """The first path, with the stretches where the second keeps to the other half-beat lane taken from it.

    Parameters
    ----------
    first, second : ndarray (n1,), (n2,)
        Beat times in seconds, increasing (n1 >= 2).
    min_run : int
        Beats of the second path in a row on the other lane that replace the first path there.

    Returns
    -------
    ndarray (n,)
        Increasing beat times; where the two paths meet, a beat closer than 0.6 periods to the one before
        it is dropped.
    """
    period = float(np.median(np.diff(first)))
    if second.size == 0 or not period > 0:
        return first
    j = np.clip(np.searchsorted(first, second), 1, first.size - 1)
    near = np.minimum(np.abs(second - first[j - 1]), np.abs(second - first[j])) / period
    other = (near > OTHER_LANE[0]) & (near < OTHER_LANE[1])
    keep = np.ones(first.size, dtype=bool)
    take = np.zeros(second.size, dtype=bool)
    i = 0
    while i < second.size:
        if not other[i]:
            i += 1
            continue
        k = i
        while k < second.size and other[k]:
            k += 1
        if k - i >= min_run:
            take[i:k] = True
            keep &= ~((first > second[i] - 0.75 * period) & (first < second[k - 1] + 0.75 * period))
        i = k
    if not take.any():
        return first
    merged = np.sort(np.concatenate([first[keep], second[take]]))
    out = [merged[0]]
    for x in merged[1:]:
        if x - out[-1] >= 0.6 * period:
            out.append(x)
    return np.asarray(out)
