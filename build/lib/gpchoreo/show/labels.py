"""The beat and bar under each moment of a preview, and the text the previews show for them."""

from __future__ import annotations

import numpy as np


def beat_labels(times, beat_times=None, downbeat_times=None):
    """The beat and bar under each time.

    Parameters
    ----------
    times : array_like, shape (n,)
        Audio times in seconds.
    beat_times, downbeat_times : array_like, shape (n_beats,) / (n_downbeats,), optional
        Beat and downbeat times in seconds (audio time).

    Returns
    -------
    beat_in_bar : ndarray of int, shape (n,)
        1-based position of the last beat at or before the time in its bar (counted from the last
        downbeat; from the first beat when there are no downbeats); 0 before the first beat.
    bar : ndarray of int, shape (n,)
        1-based bar number (bar 1 starts at the first downbeat); 0 before it or without downbeats.
    since_beat : ndarray, shape (n,)
        Seconds since that beat (inf before the first beat).
    beats_in_bar : ndarray of int, shape (n,)
        How many beats the current bar has (from the downbeat grid; 0 when unknown).
    """
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    n = t.shape[0]
    beat_in_bar = np.zeros(n, dtype=np.int64)
    bar = np.zeros(n, dtype=np.int64)
    since = np.full(n, np.inf)
    beats_in_bar = np.zeros(n, dtype=np.int64)
    if beat_times is None or len(beat_times) == 0:
        return beat_in_bar, bar, since, beats_in_bar
    bt = np.sort(np.asarray(beat_times, dtype=np.float64).reshape(-1))
    eps = 1e-6
    k = np.searchsorted(bt, t + eps, side="right") - 1
    ok = k >= 0
    since[ok] = t[ok] - bt[k[ok]]
    if downbeat_times is not None and len(downbeat_times) > 0:
        db = np.sort(np.asarray(downbeat_times, dtype=np.float64).reshape(-1))
        # Beats per bar: the beats between consecutive downbeats (the last bar repeats the one before).
        first_beat_of_db = np.searchsorted(bt, db - eps, side="left")
        counts = np.diff(np.append(first_beat_of_db, len(bt)))
        if len(db) > 1:
            # The grid may stop inside the last bar: take its length from the bar before.
            counts[-1] = counts[-2]
        j = np.searchsorted(db, bt[np.maximum(k, 0)] + eps, side="right") - 1
        has_bar = ok & (j >= 0)
        bar[has_bar] = j[has_bar] + 1
        beat_in_bar[has_bar] = k[has_bar] - first_beat_of_db[j[has_bar]] + 1
        beats_in_bar[has_bar] = counts[j[has_bar]]
        pickup = ok & (j < 0)
        # A pickup beat before the first downbeat counts back from the downbeat (e.g. beats 3, 4).
        if np.any(pickup):
            meter = int(round(np.median(counts))) if counts.size else 4
            to_db = first_beat_of_db[0] - k[pickup]
            beat_in_bar[pickup] = np.maximum(meter - to_db + 1, 1)
            beats_in_bar[pickup] = meter
    else:
        beat_in_bar[ok] = k[ok] + 1
    return beat_in_bar, bar, since, beats_in_bar


def beat_text(beat: int, bar: int, n_beats: int, bar_numbers: bool) -> str:
    """"bar 3  beat 2  ○●○○": the beat counter of a frame ("" before the first beat)."""
    if beat <= 0:
        return ""
    dots = ""
    if n_beats > 0:
        n = min(max(int(n_beats), int(beat)), 8)
        dots = "  " + " ".join("●" if k + 1 == beat else "○" for k in range(n))
    if bar > 0 and bar_numbers:
        return f"bar {bar}  beat {beat}{dots}"
    return f"beat {beat}{dots}"
