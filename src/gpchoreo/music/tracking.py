"""Beat, downbeat and meter tracking from audio: the default tracker's path from a song to its BeatGrid.

The default tracker needs no trained model (so nothing is downloaded and no non-commercial licence is
involved):

1. **Features** (:mod:`.features`), computed in chunks so a long song keeps memory bounded: a log-mel
   spectrogram's onset envelope (spectral flux), the same flux from the low bands only (kick drum, bass),
   and a chroma vector per frame (harmony).
2. **Tempo** (:mod:`.tempo`): one tempo for the song, from a comb over the onset envelope's autocorrelation
   weighted by a prior on dance tempi, with checks of the metrical level. Its steadiness is the first test
   against silence, noise and speech; audio below it is refused only when it also holds no notes
   (:mod:`.tonality`). A song is cut into tempo windows only where a window's tempo clearly differs.
3. **Beats**: dynamic-programming beat tracking (librosa's algorithm, :mod:`.beat_path`) at that tempo, then a
   second, tighter path against the first one's own local period (measured over 32 beats, so it follows
   tempo drift but not a half-beat slip through a syncopated stretch), then an off-beat check (beats
   must carry more low-band onset than the points half-way between them, so hi-hats between the beats do
   not capture the tracker; for the whole song, then per stretch where the path itself moved half a beat:
   :func:`.offbeat.offbeat_check`), then the beats across each quiet stretch (a break without onsets) are
   spaced evenly at the tempo of the beats around it (:func:`bridge_quiet`: the path runs free there at a
   period rounded to whole frames and came out a beat short), then a local straight-line fit of beat time
   against beat index, which undoes the frame quantisation so tempo is accurate to well under 1 %.
4. **Meter and bar phase** from beat-synchronous accent and harmony cues (:mod:`.meter`); the bar phase is
   one for the song unless the cues pay for a change mid-song (:func:`.meter.bar_positions`: a beat lost
   or gained, a 2/4 bar).
5. **Confidence** of tempo, meter and bar phase (:mod:`.confidence`), on the returned grid as
   ``grid.confidence``, with the tempo level (how close the level check came to the other level: its
   tempo is kept for the warning, as are the other bar lines, best first).

Which grid a song gets (a beat file, a fixed tempo, this tracker or madmom's, :mod:`.madmom_tracker`) is
chosen in :mod:`.grid_options`.
"""

from __future__ import annotations

import numpy as np

from .beat_path import beat_frames, steady_beat_frames
from .beatgrid import BeatGrid
from ..errors import NoBeatError, ParameterError
from .confidence import (METER_SCALE, PHASE_SCALE, PHASE_SCALE_NET, GridConfidence, Z_REFUSE, tempo_confidence,
                         unsure_beats)
from .features import Features, compute_features
from .meter import beat_sync, infer_meter_phase, sample_at, signed_shift
from .net_cues import DOWNBEAT_WEIGHT, downbeat_evidence, thirds_switch
from .offbeat import offbeat_check
from .speech import speech_signs
from .tempo import BPM_RANGE, local_tempo, tempo_estimate
from .tonality import MUSIC_NOTES, MUSIC_SHARE, held_pitches, sounds_tonal

TIGHTNESS = 100         # librosa DP: how strongly beat intervals keep to the tempo
STEADY_TIGHTNESS = 400  # the second path's, against the first path's own local period (beat_path.steady_beat_frames)
STEADY_WINDOW = 32      # beats (8 bars of 4/4) over which that local period is measured
MIN_BEATS = 4
MIN_BEATS_FOR_METER = 12  # three bars of 4/4, four of 3/4


# ---------------------------------------------------------------------------------------------- beats
def _smooth_times(t: np.ndarray, half: int = 4) -> np.ndarray:
    """Local straight-line fit of beat time vs. index (window 2*half+1); keeps tempo changes.

    A Savitzky-Golay filter of order 1: each beat gets the value at its own index of the least-squares line
    through the ``2 * half + 1`` beats around it, and the first and last ``half`` beats that of the line
    through the first and last window. The same numbers, bit for bit, as ``scipy.signal.savgol_filter(t,
    2 * half + 1, 1, mode="interp")`` (``tests/test_beats.py``), without importing scipy.signal: that took
    1.27 s, more than half of a ``gpchoreo beats`` run, for one small filter.

    Parameters
    ----------
    t : ndarray (n_beats,)
        Beat times, seconds.
    half : int
        Beats on each side of the window's centre.

    Returns
    -------
    ndarray (n_beats,)
    """
    n = t.size
    if n < 2 * half + 1:
        if n >= 3:
            k = np.arange(n)
            p = np.polyfit(k, t, 1)
            return np.polyval(p, k)
        return t.copy()
    import scipy.linalg
    from scipy.ndimage import convolve1d

    width = 2 * half + 1
    offsets = np.arange(-half, half + 1, dtype=float)[::-1]       # reversed: convolve1d flips its weights
    # the weights that give a window's line at its centre: the first row of the pseudo-inverse of [1, x]
    weights = scipy.linalg.lstsq(np.vstack([np.ones(width), offsets]), np.array([1.0, 0.0]))[0]
    out = convolve1d(t, weights, mode="constant")
    k = np.arange(float(width))
    out[:half] = np.polyval(np.polyfit(k, t[:width], 1), k[:half])
    out[-half:] = np.polyval(np.polyfit(k, t[-width:], 1), k[-half:])
    return out


def _track_beat_times(feat: Features, bpm) -> np.ndarray:
    """Beat times (seconds) at ``bpm`` (scalar, or per frame: the path follows a varying tempo)."""
    env = feat.onset + feat.low  # kick/bass count twice: beats sit on them more than on hi-hats
    frames = beat_frames(env, bpm, feat.fps, tightness=TIGHTNESS, trim=True)
    # the first path slips half a beat through syncopated stretches (a few intervals a little short cost
    # little at TIGHTNESS); a second, tighter path against the first one's local period keeps the phase
    steady = steady_beat_frames(env, frames, STEADY_TIGHTNESS, STEADY_WINDOW, trim=True)
    if steady.size >= 2:
        frames = steady
    t = frames.astype(np.float64) / feat.fps
    if t.size < 2:
        return t
    t = offbeat_check(feat, t)
    t = bridge_quiet(t, env, feat.fps)
    # a centred frame's flux rises as the onset enters the window, a little before the onset itself
    return _smooth_times(t, half=2) + 0.5 / feat.fps


QUIET = 0.1          # a beat whose onset is below this share of the song's median beat onset has no evidence
QUIET_BEATS = 4      # this many quiet beats in a row are a quiet stretch (a break) to be bridged
BRIDGE_FIT = 8       # beats on each side whose period is continued across it


def bridge_quiet(t: np.ndarray, env: np.ndarray, fps: float) -> np.ndarray:
    """The beats across each quiet stretch re-placed at the tempo of the beats around it.

    Where a break holds no onsets (a held chord, a pad, near silence) the beat path runs free at its
    period rounded to whole frames (at 105 BPM and 43 frames/s, 25 frames for 24.6: 1.6 % slow), so
    over eight bars it falls half a beat behind, and the music after the break finds it a beat short;
    every later bar line moved by a beat. Here the beats of each run of at least :data:`QUIET_BEATS`
    beats whose onset is below :data:`QUIET` of the song's median beat onset, between beats that have
    onsets, are replaced by evenly spaced beats from the last heard beat before to the first heard beat
    after, as many as the mean period of the :data:`BRIDGE_FIT` heard beats on each side fits into the
    gap: the beat count across the break is the one the song's tempo gives, and both ends keep their
    phase.

    Parameters
    ----------
    t : ndarray (n_beats,)
        Beat times, seconds, increasing.
    env : ndarray (n_frames,)
        The onset envelope the beats were tracked on.
    fps : float
        Its frame rate.

    Returns
    -------
    ndarray (n_beats2,)
        Beat times, seconds, increasing (``t`` itself when there is no inner quiet stretch).
    """
    if t.size < 2 * BRIDGE_FIT + QUIET_BEATS:
        return t
    on = sample_at(env, t, fps)
    quiet = on < QUIET * np.median(on)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], quiet.astype(np.int8), [0]])))
    pieces, last = [], 0
    for a, b in zip(edges[0::2], edges[1::2]):  # quiet beats a .. b - 1; heard beats a - 1 and b
        if b - a < QUIET_BEATS or a < BRIDGE_FIT or b + BRIDGE_FIT > t.size:
            continue
        # the mean period over the span (a median of whole-frame intervals would be rounded like the path)
        period = 0.5 * ((t[a - 1] - t[a - BRIDGE_FIT]) + (t[b + BRIDGE_FIT - 1] - t[b])) / (BRIDGE_FIT - 1)
        k = max(1, int(round((t[b] - t[a - 1]) / period)))  # intervals across the break
        pieces += [t[last:a - 1], np.linspace(t[a - 1], t[b], k + 1)[:-1]]
        last = b
    if not pieces:
        return t
    return np.concatenate(pieces + [t[last:]])


SOUND_DB = 30.0  # "still sound": within this many dB of the song's loud level (95th percentile)


def sound_span(feat: Features) -> tuple[float, float]:
    """First and last time (seconds) with audible sound: the level, smoothed over 0.5 s, within
    ``SOUND_DB`` of the song's loud level (so a fade-out counts, trailing silence or hiss does not)."""
    from scipy.ndimage import uniform_filter1d

    level = uniform_filter1d(feat.level.astype(np.float64), size=max(1, int(0.5 * feat.fps)), mode="nearest")
    loud = np.flatnonzero(level > np.percentile(level, 95) - SOUND_DB)
    if loud.size == 0:
        return 0.0, feat.duration
    return loud[0] / feat.fps, min(feat.duration, (loud[-1] + 1) / feat.fps)


def extend_to_sound(t: np.ndarray, feat: Features, n_fit: int = 8) -> tuple[np.ndarray, int]:
    """Continue the beats at the tracked tempo over the sound before the first and after the last.

    The dynamic-programming tracker trims beats where the onsets grow weak (an intro, a fade-out, a
    sustained last chord), yet the music still plays there and a dance must go on; beats are added at
    the local period of the first / last ``n_fit`` beats while they fall inside :func:`sound_span`.

    Returns
    -------
    times : ndarray (n_before + n + n_after,)
    n_before : int
        How many beats were added at the start.
    """
    if t.size < 2:
        return t, 0
    start, end = sound_span(feat)
    k = min(n_fit, t.size)
    p_head = float(np.median(np.diff(t[:k])))
    p_tail = float(np.median(np.diff(t[-k:])))
    # a beat needs half a period of sound after it to be heard at all
    n_after = max(0, int(np.floor((end - 0.5 * p_tail - t[-1]) / p_tail))) if p_tail > 0 else 0
    n_before = max(0, int(np.floor((t[0] - max(0.0, start - 0.05)) / p_head))) if p_head > 0 else 0
    before = t[0] - p_head * np.arange(n_before, 0, -1)
    after = t[-1] + p_tail * np.arange(1, n_after + 1)
    return np.concatenate([before, t, after]), n_before


# ---------------------------------------------------------------------------------------------- API
def _refuse(name: str, why: str) -> NoBeatError:
    return NoBeatError(f"no steady beat found in {name}: {why}; if it is music, give its tempo with --bpm "
                       f"(and --offset) or its beats with --beats")


#: Shorter clips cannot show a steady beat (every tracker refuses them).
MIN_SECONDS = 2.0


def screen_samples(samples, sr: int, name: str = "<audio>") -> np.ndarray:
    """The mono float32 samples a beat tracker may work on, shape (n,); the one refusal of every tracker.

    Raises
    ------
    ParameterError
        NaN or infinite samples (files are screened by io.audio; arrays from the Python API are not).
    NoBeatError
        Silence, or a clip shorter than :data:`MIN_SECONDS`.
    """
    y = np.asarray(samples, dtype=np.float32).reshape(-1)
    if not np.all(np.isfinite(y)):
        raise ParameterError(f"{name}: the samples contain NaN or infinite values")
    if y.size == 0 or not np.any(np.abs(y) > 1e-4):
        raise _refuse(name, "the audio is silent")
    if y.size / float(sr) < MIN_SECONDS:
        raise _refuse(name, f"{y.size / float(sr):.1f} s is too short (at least {MIN_SECONDS:.0f} s needed)")
    return y


def track_beats(samples, sr: int, meter: int | None = None, bpm_range=BPM_RANGE, name: str = "<audio>",
                return_info: bool = False, offbeat: bool = False, net=None):
    """Beats, downbeats and meter of a song, with the tracker's confidence.

    Parameters
    ----------
    samples : ndarray of float, shape (n,)
        Mono audio.
    sr : int
        Sample rate in Hz.
    meter : int, optional
        Beats per bar; inferred (3 or 4) when None.
    bpm_range : (float, float)
        Tempi to consider.
    name : str
        The song's name for error messages.
    return_info : bool
        Also return a dict of intermediate results (features, scores).
    offbeat : bool
        The user heard the tracked beats fall between the song's beats: move every tracked beat to the
        half-way point to the next one before the bar lines are inferred (``--offbeat``; the tracker's own
        off-beat check, :mod:`.offbeat`, cannot tell some songs' lanes apart, see ``docs/beats.md``).
    net : beat_net.BeatNet, optional
        The beat network (:func:`gpchoreo.music.net_cues.default_net` for the default tracker; None:
        the DSP tracker alone, ``--tracker dsp``). Its beats replace the DSP's where the two tempi stand
        3 : 2 (:func:`~gpchoreo.music.net_cues.thirds_switch`; not under a tempo hint, ``bpm_range``
        other than the default), and its downbeat output joins the bar-phase cues
        (:func:`~gpchoreo.music.net_cues.downbeat_evidence`).

    Returns
    -------
    BeatGrid (and the info dict if ``return_info``)
        The grid carries a :class:`~gpchoreo.music.confidence.GridConfidence` as ``grid.confidence``
        (see :func:`confidence_of`). Music whose beat is faint is tracked anyway, with a low confidence.

    Raises
    ------
    NoBeatError
        Silence, noise or speech (no periodicity above that of noise and no held notes, or the signs of
        speech of :mod:`.speech`), or a clip too short for a tempo.
    """
    if meter is not None and int(meter) < 1:
        raise ParameterError(f"meter must be >= 1, got {meter}")
    y = screen_samples(samples, sr, name)
    duration = y.size / float(sr)
    feat = compute_features(y, sr)
    env = feat.onset + feat.low
    tempo = tempo_estimate(env, feat.fps, bpm_range)
    bpm, steady = tempo.bpm, tempo.steadiness
    if not np.isfinite(bpm):
        raise _refuse(name, f"{duration:.1f} s is too short for a tempo")
    share = None
    if steady < Z_REFUSE:
        # a faint beat: music still holds pitches (notes, chords); noise, clicks and speech do not
        share, notes = held_pitches(y, sr)
        if not sounds_tonal(share, notes):
            raise _refuse(name, f"its onsets are no more periodic than noise (steadiness {steady:.1f}, music > "
                                f"{Z_REFUSE}) and it holds no notes (held-pitch share {share:.2f} on {notes} "
                                f"semitones, music >= {MUSIC_SHARE} on >= {MUSIC_NOTES})")
    # speech can be as periodic as a drum (a chant, words on a beat): a third sign, at any steadiness
    speech = speech_signs(y, sr, feat.level, feat.fps, held=share)
    if speech.is_speech:
        raise _refuse(name, f"it sounds like speech, not music ({speech.describe()})")
    t = _track_beat_times(feat, local_tempo(env, feat.fps, bpm, bpm_range))
    act, switched = None, False
    if net is not None:
        act = net.activations(y, sr)
        if tuple(bpm_range) == tuple(BPM_RANGE):  # a --bpm-hint is the user's choice of level
            nb = thirds_switch(act, t, bpm_range)
            if nb is not None:
                t, switched = nb, True
    if t.size < MIN_BEATS:
        raise _refuse(name, f"only {t.size} beats")
    if np.any(np.diff(t) <= 0):
        t = t[np.concatenate([[True], np.diff(t) > 0])]
    if offbeat:
        # the other lane: one beat fewer, which extend_to_sound gives back where there is still sound
        t = 0.5 * (t[:-1] + t[1:])
    sync = beat_sync(feat, t)  # bar phase from the tracked beats only, not the extrapolated ones
    if meter is None and t.size < MIN_BEATS_FOR_METER:
        meter = 4  # too few bars to compare meters: take the common one (the phase is still inferred)
        meter_sure = 0.0
    else:
        meter_sure = None
    extra = None
    if act is not None:
        extra = DOWNBEAT_WEIGHT * downbeat_evidence(act, t)
    choice = infer_meter_phase(sync, meter, extra_cue=extra)
    t_all, n_before = extend_to_sound(t, feat)
    numbers = choice.numbers(t_all.size, n_before)  # per stretch where the bar phase changes
    grid = BeatGrid(t_all, numbers)
    if meter_sure is None:
        meter_sure = 1.0 if meter is not None else float(1.0 - np.exp(-abs(choice.meter_margin) / METER_SCALE))
    conf = GridConfidence(tempo=tempo_confidence(steady), meter=meter_sure,
                          phase=float(1.0 - np.exp(-choice.phase_margin / (PHASE_SCALE if act is None
                                                                            else PHASE_SCALE_NET))),
                          unsure=unsure_beats(env, feat.fps, t_all),
                          level=tempo.level if not switched else 1.0,
                          other_bpm=tempo.other_bpm if not switched else float(bpm),
                          downbeat_shifts=_downbeat_shifts(choice))
    attach_confidence(grid, conf)
    if return_info:
        return grid, {"features": feat, "bpm_acf": bpm, "steadiness": steady, "tempo": tempo, "meter": choice,
                      "sync": sync,
                      "confidence": conf, "beats": t, "net_activations": act, "net_tempo": switched}
    return grid


def _downbeat_shifts(choice) -> tuple:
    """The ``--downbeat-shift`` values (bar lines that many beats later, each within ``-meter/2 ..
    meter/2``) that put beat 1 on each other place of the bar, best score first (``choice.shift_scores``,
    which follow the bar phase's stretches where it changes mid-song)."""
    sc = np.asarray(choice.shift_scores)
    return tuple(signed_shift(int(k), choice.meter) for k in np.argsort(-sc[1:], kind="stable") + 1)


def attach_confidence(grid: BeatGrid, conf) -> BeatGrid:
    """Put ``conf`` on ``grid`` as ``grid.confidence`` (BeatGrid is frozen; the attribute is not compared)."""
    object.__setattr__(grid, "confidence", conf)
    return grid


def confidence_of(grid: BeatGrid):
    """The tracker's :class:`~gpchoreo.music.confidence.GridConfidence` of a grid, or None (a beat file,
    --bpm, madmom, or a grid changed since)."""
    return getattr(grid, "confidence", None)

