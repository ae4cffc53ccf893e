"""A motion's face track read as curves: the mouth, the blinks and the vowels, at 30 frames a second.

These are the definitions that every face figure uses (issue 23), so that a dance, a real track and a style's
statistics compare: the **mouth weight** at a frame is the largest weight of the vowel morphs
(:data:`MOUTH_MORPHS`: あ い う え お and the common variants), each morph linear between its keys; a **blink** is
a rise of まばたき (or a wink) above :data:`BLINK_WEIGHT`; the **top vowel share** is the largest of the five
vowels' shares of their summed weight. :mod:`gpchoreo.measure.face_metrics` compares two tracks with them.
"""

from __future__ import annotations

import numpy as np

from ..io.morphs import sample_morphs

__all__ = ["VOWELS", "MOUTH_MORPHS", "BLINK_MORPHS", "WINK_MORPHS", "FPS", "BLINK_WEIGHT", "mouth_curve",
           "blink_onsets", "blink_stats", "top_vowel_share", "smooth"]

#: The five vowel morphs every standard MMD model has (the lip sync's shapes).
VOWELS = ("あ", "い", "う", "え", "お")
#: Vowel morphs and the common mouth variants of MMD models (あ２ = a wider あ, ワ, ∧, □, ω ...).
MOUTH_MORPHS = VOWELS + ("あ２", "あ2", "ワ", "▲", "∧", "□", "ω", "ω□", "ん")
WINK_MORPHS = ("ウィンク", "ウィンク右", "ウィンク２", "ｳｨﾝｸ２右")
BLINK_MORPHS = ("まばたき",) + WINK_MORPHS
FPS = 30.0
BLINK_WEIGHT = 0.5


def mouth_curve(source, n_frames: int) -> np.ndarray:
    """Mouth weight at every frame, shape (n_frames,): the largest vowel morph's weight (0 without any)."""
    return sample_morphs(source, MOUTH_MORPHS, n_frames).max(axis=1, initial=0.0)


def blink_onsets(source, n_frames: int, names=BLINK_MORPHS) -> np.ndarray:
    """Frames where a blink (まばたき or a wink; or the morphs ``names``) rises above 0.5, shape (n_blinks,)."""
    eyes = sample_morphs(source, names, n_frames).max(axis=1, initial=0.0)
    up = (eyes[1:] > BLINK_WEIGHT) & (eyes[:-1] <= BLINK_WEIGHT)
    first = [0] if len(eyes) and eyes[0] > BLINK_WEIGHT else []
    return np.concatenate([first, np.nonzero(up)[0] + 1]).astype(np.int64)


def blink_stats(onsets: np.ndarray, n_frames: int, fps: float = FPS) -> tuple[float, float]:
    """(blinks a minute over ``n_frames``, CV of the intervals between them: population standard deviation over
    mean, NaN under 3 blinks)."""
    minutes = n_frames / fps / 60.0
    rate = len(onsets) / minutes if minutes > 0 else float("nan")
    gaps = np.diff(np.asarray(onsets, dtype=np.float64))
    cv = float(gaps.std() / gaps.mean()) if len(gaps) >= 2 and gaps.mean() > 0 else float("nan")
    return float(rate), cv


def top_vowel_share(source, n_frames: int) -> float:
    """The largest of the five vowels' shares of their summed weight over the frames; NaN with no vowel."""
    total = sample_morphs(source, VOWELS, n_frames).sum(axis=0)
    return float(total.max() / total.sum()) if total.sum() > 0 else float("nan")


def smooth(curve: np.ndarray, size: int) -> np.ndarray:
    """Centred moving average over ``size`` frames (the ends average what exists), shape as ``curve``."""
    curve = np.asarray(curve, dtype=np.float64)
    c = np.concatenate([[0.0], np.cumsum(curve)])
    n = len(curve)
    lo = np.clip(np.arange(n) - size // 2, 0, n)
    hi = np.clip(np.arange(n) + size - size // 2, 0, n)
    return (c[hi] - c[lo]) / np.maximum(hi - lo, 1)
