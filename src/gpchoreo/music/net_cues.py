"""What the default tracker takes from the project's beat network (issue 21): the shipped weights, its
beats where its tempo and the DSP tracker's stand 3 : 2, and its downbeat evidence beside the DSP's
bar-phase cues. :func:`gpchoreo.music.tracking.track_beats` uses these when given a network; the weights,
their data and figures: ``src/gpchoreo/music/model/MODEL_CARD.md``.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from .beat_decode import beat_values, decode_beats
from .beat_net import FPS, BeatNet, load_net

#: Seconds added to the network's beat times: its activation peaks come about 10 ms before madmom's beats
#: and the DSP tracker's (median over the TUNE songs of ``benchmarks/beats.py``; 20-40 ms before the two
#: annotated clips' human beats).
NET_LAG = 0.01


def logit(p: np.ndarray) -> np.ndarray:
    """log(p / (1 - p)) of the network's activations (any shape), p clipped to [1e-4, 1 - 1e-4] so that a
    saturated output stays finite (at most 9.2 in size)."""
    p = np.clip(p, 1e-4, 1 - 1e-4)
    return np.log(p / (1 - p))


#: The shipped weights (the data-v2 run of the model card, step 6500; 0.41 MB).
WEIGHTS = Path(__file__).resolve().parent / "model" / "beat_net.npz"


@functools.cache
def default_net() -> BeatNet:
    """The shipped beat network, loaded once per process."""
    return load_net(WEIGHTS)


#: The network's tempo replaces the DSP tracker's when net / DSP lies in this range: 3 : 2 within 2 %,
#: where the DSP's metrical-level checks took a dotted level (three of the song's beats per beat). No
#: TUNE or REPORT song has the relation. On fresh part A (tuned on) 3 songs are near it: the network is at
#: the reference's tempo on the two at 1.51 and 1.52 (on one of them on the off-beat), the DSP on the one
#: at 1.46, which is no metrical relation: hence 2 % and not wider. Parts B and D (reported only, though
#: looked at before this was set) have 9 songs at 1.48-1.52, the network at the reference's tempo on all 9.
#: At 2 : 1 each side was right about as often as the other (parts B and D: the network 7, the DSP 10;
#: TUNE: the DSP 4 of 4), so the DSP's octave stays there.
THIRDS_SWITCH = (1.47, 1.53)
#: Weight of the network's downbeat evidence (z units, :func:`downbeat_evidence`) beside the DSP's
#: bar-phase cue (:func:`gpchoreo.music.meter.downbeat_cue`, z units summed over its cues). On TUNE and
#: fresh part A (``benchmarks/studies/net_cues.py --parts tune,a``) 1, 2 and 3 tie (TUNE 13 of 13, A 20 of
#: 51; 0 gives A 16, 4 loses a TUNE song); 3 came from a first version of that study (see the model card).
DOWNBEAT_WEIGHT = 3.0


def _n_periods(fps: float, bpm_range) -> int:
    """How many whole-frame beat periods ``bpm_range`` spans: the beat decoder then tries every one (its
    default 60 log-spaced periods are 2.4 % apart near 85 BPM, coarse enough to drift on a waltz)."""
    lo, hi = float(bpm_range[0]), float(bpm_range[1])
    return int(np.ceil(60.0 * fps / lo)) - int(np.floor(60.0 * fps / hi)) + 1


def net_beats(act: np.ndarray, bpm_range=(55.0, 215.0)) -> np.ndarray:
    """The network's beat times (s, :data:`NET_LAG` added) over every whole-frame period of ``bpm_range``."""
    beats = decode_beats(act[:, 0], FPS, bpm_range, n_tempi=_n_periods(FPS, bpm_range))
    return beats + NET_LAG if beats.size else beats


def thirds_switch(act: np.ndarray, dsp_beats: np.ndarray, bpm_range=(55.0, 215.0)) -> np.ndarray | None:
    """The network's beats where their tempo is 3 : 2 of the DSP tracker's (:data:`THIRDS_SWITCH`), else None.

    Parameters
    ----------
    act : ndarray of float, shape (T, 2)
        The network's activations at :data:`FPS`.
    dsp_beats : ndarray of float, shape (n,)
        The DSP tracker's beat times, seconds.
    bpm_range : (float, float)
        Tempi the network's beats may take.
    """
    if dsp_beats.size < 3:
        return None
    beats = net_beats(act, bpm_range)
    if beats.size < 3:
        return None
    ratio = float(np.median(np.diff(dsp_beats)) / np.median(np.diff(beats)))
    return beats if THIRDS_SWITCH[0] < ratio < THIRDS_SWITCH[1] else None


def downbeat_evidence(act: np.ndarray, beats: np.ndarray) -> np.ndarray:
    """(n,) how much the network says "beat 1" at each beat: the logit of its downbeat activation near the
    beat (:func:`~gpchoreo.music.beat_decode.beat_values`), z-scored over the song (0 where it is flat)."""
    x = logit(beat_values(act[:, 1], np.asarray(beats) - NET_LAG, FPS))
    sd = float(x.std())
    return (x - x.mean()) / sd if sd > 1e-9 else np.zeros_like(x)
