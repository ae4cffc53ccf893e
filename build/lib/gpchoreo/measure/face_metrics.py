"""Face measures of a dance's morph keys: how its mouth and eyes move, and how its mouth agrees with a real track.

The definitions (issue 23), so that figures compare across systems; the curves themselves (mouth weight, blinks,
vowels) are :mod:`gpchoreo.body.face`'s:

- **open windows**: the frames cut into consecutive windows of :data:`WINDOW` frames from frame 0; a window is
  open where the mouth weight exceeds :data:`OPEN_WEIGHT` somewhere in it. **Balanced accuracy** of a dance's
  open windows against a real track's = (hit rate on the real open windows + hit rate on the real closed ones) / 2.
- **mouth correlation**: Pearson correlation of the two mouth curves, each smoothed over :data:`SMOOTH` frames
  (a centred moving average).
- **blinks**: their rate a minute and the coefficient of variation of the intervals between them (0: a metronome).
- **top vowel share**: the largest of the five vowels' shares of their summed weight (1 when one shape does all).
"""

from __future__ import annotations

import numpy as np

from ..body.face import blink_onsets, blink_stats, mouth_curve, smooth, top_vowel_share
from ..io.vmd import VmdMotion

WINDOW = 8
OPEN_WEIGHT = 0.2
SMOOTH = 15

#: name -> (description, which way is better), as measure.evaluate.METRICS
FACE_METRICS = {
    "face_open_share": ("share of 8-frame windows with the mouth open (weight > 0.2)", ""),
    "face_blinks_per_min": ("blinks a minute (real dances: 12-35)", ""),
    "face_blink_cv": ("coefficient of variation of the intervals between blinks (0 = metronome)", ""),
    "face_top_vowel_share": ("largest vowel's share of the vowels' summed weight (1 = one shape)", "lower"),
    "face_open_balanced_accuracy": ("balanced accuracy of the open windows against --ref", "higher"),
    "face_mouth_correlation": ("Pearson correlation of the 15-frame smoothed mouth curves with --ref", "higher"),
    "face_ref_frames": ("frames compared with --ref", ""),
}


def open_windows(mouth: np.ndarray, window: int = WINDOW, threshold: float = OPEN_WEIGHT) -> np.ndarray:
    """Per window of ``window`` frames (the last one may be shorter), whether the mouth opens in it, shape (n_w,)."""
    mouth = np.asarray(mouth, dtype=np.float64)
    n_w = -(-len(mouth) // window)
    padded = np.full(n_w * window, -np.inf)
    padded[:len(mouth)] = mouth
    return padded.reshape(n_w, window).max(axis=1) > threshold


def balanced_accuracy(pred: np.ndarray, truth: np.ndarray) -> float:
    """(hit rate on truth's True windows + hit rate on its False ones) / 2; NaN when one class is empty."""
    pred, truth = np.asarray(pred, bool), np.asarray(truth, bool)
    if truth.all() or not truth.any():
        return float("nan")
    return 0.5 * (float(pred[truth].mean()) + float((~pred[~truth]).mean()))


def mouth_correlation(a: np.ndarray, b: np.ndarray, size: int = SMOOTH) -> float:
    """Pearson correlation of two mouth curves, each smoothed over ``size`` frames; NaN for a flat curve."""
    sa, sb = smooth(a, size), smooth(b, size)
    if sa.std() < 1e-12 or sb.std() < 1e-12:
        return float("nan")
    return float(np.corrcoef(sa, sb)[0, 1])


def compare_mouths(mouth: np.ndarray, real: np.ndarray, start: int = 0, stop: int | None = None) -> tuple[float, float]:
    """(balanced accuracy, mouth correlation) of two mouth curves over frames ``[start, stop)``.

    ``start`` is moved up to a multiple of :data:`WINDOW`, so the windows are the same as over the whole track.
    """
    stop = min(len(mouth), len(real)) if stop is None else min(stop, len(mouth), len(real))
    start = start + (-start) % WINDOW
    a, b = mouth[start:stop], real[start:stop]
    return balanced_accuracy(open_windows(a), open_windows(b)), mouth_correlation(a, b)


def face_measures(vmd: VmdMotion, ref: VmdMotion | None = None, n_frames: int | None = None) -> dict:
    """Every face measure of a motion's morph keys (and against a real track's, given ``ref``).

    Parameters
    ----------
    vmd : VmdMotion
    ref : VmdMotion, optional
        A real track in the same motion frames (the same audio start frame).
    n_frames : int, optional
        Frames measured (default: the motion's span, its last key of any kind plus one). Against ``ref``: the
        frames both span.

    Returns
    -------
    dict
        The :data:`FACE_METRICS` keys (the ``--ref`` ones only with ``ref``); NaN where undefined.
    """
    n = vmd.n_frames if n_frames is None else int(n_frames)
    mouth = mouth_curve(vmd, n)
    rate, cv = blink_stats(blink_onsets(vmd, n), n)
    out = {"face_open_share": float(open_windows(mouth).mean()) if n else float("nan"),
           "face_blinks_per_min": rate, "face_blink_cv": cv,
           "face_top_vowel_share": top_vowel_share(vmd, n)}
    if ref is not None:
        m = min(n, ref.n_frames)
        ba, r = compare_mouths(mouth[:m], mouth_curve(ref, m))
        out["face_open_balanced_accuracy"] = ba
        out["face_mouth_correlation"] = r
        out["face_ref_frames"] = m
    return out
