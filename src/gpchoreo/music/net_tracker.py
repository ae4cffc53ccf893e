"""The project's beat network alone (:func:`track_beats_net`) and in the older hybrid with the DSP tracker
(:func:`track_beats_hybrid`: the DSP's tempo octave, meter and bar-phase cues, the network's beats), for
studies: ``benchmarks/beats.py --tracker net|hybrid --weights W.npz``. What the default tracker takes from
the network is in :mod:`.net_cues`; the weights, their data and figures in
``src/gpchoreo/music/model/MODEL_CARD.md``.
"""

from __future__ import annotations

import numpy as np

from ..errors import NoBeatError, ParameterError
from .beat_decode import beat_values, decode, decode_bars, decode_beats
from .beat_net import FPS, BeatNet, load_net
from .beatgrid import BeatGrid
from .net_cues import NET_LAG, logit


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
        Silence, a clip shorter than ``tracking.MIN_SECONDS``, or fewer than two beats found.
    """
    from .tracking import screen_samples

    y = screen_samples(samples, sr, name)
    if not isinstance(net, BeatNet):
        net = load_net(net)
    act = net.activations(y, sr)
    grid = decode(act, FPS, meters=(int(meter),) if meter else (3, 4), bpm_range=bpm_range, name=name)
    return BeatGrid(grid.times + NET_LAG, grid.beat_numbers)


# ---------------------------------------------------------------------------------------------- hybrid
#: The network's beats are decoded within this factor of the DSP tracker's tempo: the DSP's metrical-level
#: checks choose the tempo octave, the network the beats within it. Chosen on the TUNE part of
#: ``benchmarks/beats.py`` and its excerpts (``benchmarks/studies/net_hybrid.py --grid``: 1.15 and 1.25 tie,
#: 1.4 loses one or two).
OCTAVE_WINDOW = 1.25
#: Weights of the network's downbeat evidence (its logit at each beat, less its mean) and of the DSP's
#: bar-phase cues (:func:`gpchoreo.music.meter.downbeat_cue`, z units) in the bar decoder. Chosen on TUNE as
#: above: with the weights of data v2 the network's downbeat output only loses songs and excerpts there
#: (62 of 65 right at 0, 61 at 0.5, 58 at 1 against the DSP's 0.5), so it is off; the DSP's cues decide.
NET_WEIGHT = 0.0
DSP_WEIGHT = 0.5


def hybrid_numbers(act: np.ndarray, sync: dict, beats: np.ndarray, meter: int, net_weight: float = NET_WEIGHT,
                   dsp_weight: float = DSP_WEIGHT) -> np.ndarray:
    """Beat numbers from the network's downbeat activation and the DSP's bar-phase cues together.

    Parameters
    ----------
    act : ndarray of float, shape (T, 2)
        The network's beat and downbeat activations at :data:`FPS`.
    sync : dict
        :func:`gpchoreo.music.meter.beat_sync` of ``beats``.
    beats : ndarray of float, shape (n,)
        Beat times, seconds.
    meter : int
        Beats per bar.

    Returns
    -------
    ndarray of int64, shape (n,)
        Position of each beat in its bar (the bar decoder may cut a bar short where the evidence says so).
    """
    from .meter import downbeat_cue

    net = logit(beat_values(act[:, 1], beats, FPS))
    net = net - np.mean(net)
    cue = downbeat_cue(sync, meter)
    s = net_weight * net + dsp_weight * cue
    return decode_bars(1.0 / (1.0 + np.exp(-s)), meters=(meter,))


def track_beats_hybrid(samples, sr: int, net: BeatNet | str, meter: int | None = None, name: str = "<audio>",
                       bpm_range=None, beats_from: str = "best") -> BeatGrid:
    """Beats and bar lines from the DSP tracker and the beat network together.

    The DSP tracker (:func:`gpchoreo.music.tracking.track_beats`) gives the tempo octave, the meter and its
    bar-phase cues (and its refusals: silence, noise, speech); the network gives its beats, decoded within
    :data:`OCTAVE_WINDOW` of the DSP's tempo, and continued over the sound before and after them as the
    DSP's are. ``beats_from="best"`` keeps, of the network's and the DSP's beats, those with the larger
    :func:`beat_contrast` (``"net"``, ``"dsp"``: always those). The bar lines come from the bar decoder
    over the DSP's cues and the network's downbeat activation (:func:`hybrid_numbers`), the meter from the
    DSP's cues on the chosen beats.

    Raises
    ------
    NoBeatError
        Whatever the DSP tracker refuses, or fewer than two beats from the network.
    """
    from .tempo import BPM_RANGE
    from .tracking import track_beats

    y = np.asarray(samples, dtype=np.float32).reshape(-1)
    grid, info = track_beats(y, sr, meter=meter, bpm_range=bpm_range or BPM_RANGE, name=name, return_info=True)
    if not isinstance(net, BeatNet):
        net = load_net(net)
    act = net.activations(y, sr)
    return hybrid_from(act, info["features"], grid, info, meter=meter, beats_from=beats_from, name=name)


def beat_contrast(act: np.ndarray, beats: np.ndarray) -> float:
    """How much more the network's beat activation says "beat" at ``beats`` than half-way between them
    (mean over the beats; the beats of the other lane, or a path that slips, score lower)."""
    if beats.size < 2:
        return -np.inf
    mid = 0.5 * (beats[:-1] + beats[1:])
    return float(np.mean(beat_values(act[:, 0], beats, FPS)) - np.mean(beat_values(act[:, 0], mid, FPS)))


def hybrid_from(act, feat, grid: BeatGrid, info: dict, meter: int | None = None, beats_from: str = "best",
                name: str = "<audio>", octave_window: float = OCTAVE_WINDOW, net_weight: float = NET_WEIGHT,
                dsp_weight: float = DSP_WEIGHT) -> BeatGrid:
    """:func:`track_beats_hybrid` from its parts (the network's activations and the DSP tracker's grid and
    info), so that a study can try its constants without running either again."""
    from .meter import beat_sync, infer_meter_phase
    from .tracking import extend_to_sound

    if beats_from not in ("best", "net", "dsp"):
        raise ParameterError(f"beats_from must be 'best', 'net' or 'dsp', got {beats_from!r}")
    bpm = float(info["tempo"].bpm)
    if beats_from in ("net", "best"):
        beats = decode_beats(act[:, 0], FPS, (bpm / octave_window, bpm * octave_window))
        if beats.size < 2 and beats_from == "net":
            raise NoBeatError(f"no steady beat found in {name}: the network found {beats.size} beats")
        if beats_from == "best" and beat_contrast(act, grid.times) >= beat_contrast(act, beats):
            beats, beats_from = grid.times, "dsp"
        else:  # the network's beats stop where its activation fades; the DSP's go on while there is sound
            beats = extend_to_sound(beats + NET_LAG, feat)[0]
    else:
        beats = grid.times
    sync = beat_sync(feat, beats)
    m = int(meter) if meter else (grid.meter if beats_from == "dsp" else infer_meter_phase(sync).meter)
    return BeatGrid(beats, hybrid_numbers(act, sync, beats, m, net_weight, dsp_weight))
