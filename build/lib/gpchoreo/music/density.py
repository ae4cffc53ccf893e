"""How busy the music is, beat by beat: the transients' loudness over each beat of a grid.

The mean absolute sample-to-sample change weighs the high frequencies (hi-hats, attacks, consonants) far above
the bass and held notes, so it rises in a song's busy passages and falls in its calm ones; it needs one pass over
the samples (a cumulative sum), nothing else. A camera cuts more often where it is high.
"""

from __future__ import annotations

import numpy as np

__all__ = ["beat_transients"]


def beat_transients(samples, sr: int, grid) -> np.ndarray | None:
    """Per beat of ``grid``, the mean absolute change between neighbouring samples over that beat.

    Parameters
    ----------
    samples : ndarray of float, shape (n,)
        Mono audio.
    sr : int
        Sample rate, Hz.
    grid : BeatGrid
        Beats in audio seconds; the last beat lasts one median period.

    Returns
    -------
    ndarray, shape (n_beats,), or None
        None for fewer than two samples or beats.
    """
    y = np.asarray(samples, dtype=np.float32).reshape(-1)
    if y.size < 2 or len(grid) < 2:
        return None
    acc = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(y)), dtype=np.float64)])
    edges = np.append(grid.times, grid.times[-1] + grid.period)
    idx = np.clip((edges * sr).astype(np.int64), 0, acc.size - 1)
    n = np.maximum(np.diff(idx), 1)
    return np.diff(acc[idx]) / n
