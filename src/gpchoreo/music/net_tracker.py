"""Beats from the project's own beat network (issue 21): features, numpy forward pass, HMM decoding.

Not wired into the command line yet: no weights are shipped until they are measured on songs nobody tuned
on (``src/gpchoreo/music/model/MODEL_CARD.md``). ``benchmarks/beats.py --tracker net --weights W.npz``
measures exported weights.
"""

from __future__ import annotations

import numpy as np

from ..errors import NoBeatError
from .beat_decode import decode
from .beat_net import FPS, BeatNet, load_net
from .beatgrid import BeatGrid

MIN_SECONDS = 2.0


def track_beats_net(samples, sr: int, net: BeatNet | str, meter: int | None = None, name: str = "<audio>",
                    bpm_range=(55.0, 215.0)) -> BeatGrid:
    """Beats and bar lines of a song from the beat network's activations.

    Parameters
    ----------
    samples : ndarray of float, shape (n,)
        Mono audio.
    sr : int
        Sample rate, Hz.
    net : BeatNet or path
        Loaded weights, or the ``.npz`` to load them from.
    meter : int, optional
        Beats per bar; chosen from 3 and 4 by the bar decoder when None.
    name : str
        The song's name for error messages.
    bpm_range : (float, float)
        Tempi the beat decoder may choose from.

    Raises
    ------
    NoBeatError
        Silence, a clip shorter than ``MIN_SECONDS``, or fewer than two beats found.
    """
    y = np.asarray(samples, dtype=np.float32).reshape(-1)
    if y.size == 0 or not np.any(np.abs(y) > 1e-4):
        raise NoBeatError(f"no steady beat found in {name}: the audio is silent")
    if y.size / sr < MIN_SECONDS:
        raise NoBeatError(f"no steady beat found in {name}: {y.size / sr:.1f} s is too short "
                          f"(at least {MIN_SECONDS:.0f} s needed)")
    if not isinstance(net, BeatNet):
        net = load_net(net)
    act = net.activations(y, sr)
    return decode(act, FPS, meters=(int(meter),) if meter else (3, 4), bpm_range=bpm_range, name=name)
