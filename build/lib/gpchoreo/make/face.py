"""A face for a dance: lip sync, blinks and expressions as VMD morph keys.

Reads the dance's timeline (its frames' audio times, its grid and the music's repeats; never the body), the song's
voice (:func:`gpchoreo.music.voice.analyse_voice`) and the style's face (:class:`~gpchoreo.learn.face_stats.FaceStats`),
and writes keys only where a shape changes:

- **mouth**: every syllable opens one vowel (あ い う え お) from closed to its peak in two frames, holds it a little
  lower to the syllable's end and closes it; a rest closes the mouth. The peak follows the voice's loudness. The
  vowel is the one whose formant balance is nearest the syllable's (see :data:`VOWEL_PLACES`), weighed by how often
  the style's dancers use it, and never the previous syllable's (a new syllable is a new shape).
- **blinks**: まばたき closes in two frames, holds one, opens in three (the shape of real tracks); the intervals are
  drawn from a gamma distribution with the style's rate and irregularity, and a blink due near a rest of the voice
  waits for (or comes forward to) it: dancers blink at phrase ends. A style that winks turns that share of blinks
  into winks.
- **expressions**: each of the style's expressions is on for its share of the bars, in the loudest bars (an
  expression its dancers hold while dancing hardest, such as a smile in the chorus) or the quietest (one that
  goes with calm moves); a bar that repeats earlier music repeats its expression. Fades over :data:`FADE` frames.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..body.face import VOWELS, smooth
from ..errors import ParameterError
from ..io.morphs import make_morph_keys
from ..learn.face_stats import NEUTRAL, FaceStats

__all__ = ["FACE_MODES", "FaceOptions", "FaceCues", "make_face", "face_for_dance", "face_for_song", "song_face",
           "big_move_ends"]

FACE_MODES = ("off", "eyes", "full")
#: Each vowel's place in (first-formant, second-formant) balance, in the song's own standard units: あ opens
#: widest (high F1), い and え spread (high F2), う and お round (low F2).
VOWEL_PLACES = np.array([[1.0, 0.0], [-1.0, 1.0], [-0.8, -0.5], [0.0, 0.8], [0.3, -1.0]])
#: A syllable's peak weight: from PEAK_MIN (the voice's quietest) to PEAK_MAX (its loudest); it holds HOLD x the peak.
PEAK_MIN, PEAK_MAX = 0.45, 0.6
HOLD = 0.9
#: Blink shape, frames from its start: (frame offset, weight).
BLINK_SHAPE = ((0, 0.0), (2, 1.0), (3, 1.0), (6, 0.0))
#: Blinks at least this far apart, seconds; a blink moves to a rest of the voice within SNAP seconds.
MIN_BLINK_GAP = 0.6
SNAP = 0.8
#: Expression fade in / out, frames.
FADE = 6


@dataclass(frozen=True)
class FaceOptions:
    """What face a dance gets.

    Parameters
    ----------
    mode : {"off", "eyes", "full"}
        No morph keys; blinks only; blinks, expressions and lip sync (the default).
    seed : int
        Seeds the blinks (same song + seed = the same face, byte for byte).
    """

    mode: str = "full"
    seed: int = 0

    def __post_init__(self):
        if self.mode not in FACE_MODES:
            raise ParameterError(f"face must be one of {', '.join(FACE_MODES)}, got {self.mode!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or not 0 <= self.seed < 2 ** 63:
            raise ParameterError(f"the face's seed must be a whole number in 0 .. 2**63 - 1, got {self.seed!r}")


@dataclass(frozen=True)
class FaceCues:
    """What a face follows besides the voice: the music's bars and the body's big moves.

    Attributes
    ----------
    bars : ndarray, shape (n_bars, 2), or None
        The grid's bars, audio seconds (the expressions follow them; none without).
    bar_loudness : ndarray, shape (n_bars,), or None
        The song's loudness in every bar, dB (:func:`gpchoreo.music.voice.bar_loudness`).
    repeats : dict of int -> int
        Bar j -> the earlier bar whose music it repeats.
    move_ends : ndarray of int, shape (n,)
        Output frames where a big move of the body ends (blinks come there too); empty without a body.
    """

    bars: np.ndarray | None = None
    bar_loudness: np.ndarray | None = None
    repeats: dict = field(default_factory=dict)
    move_ends: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))


class _Keys:
    """Morph keys being collected: (name, frame, weight), the last one written for a (name, frame) wins."""

    def __init__(self, n_frames: int):
        self.n_frames = n_frames
        self.keys: dict = {}

    def add(self, name: str, frame: int, weight: float) -> None:
        if 0 <= frame < self.n_frames:
            self.keys[(name, int(frame))] = float(np.clip(weight, 0.0, 1.0))

    def array(self) -> np.ndarray:
        items = sorted(self.keys.items(), key=lambda kv: (kv[0][1], kv[0][0]))
        return make_morph_keys([k[0] for k, _ in items], [k[1] for k, _ in items], [w for _, w in items])


def make_face(times: np.ndarray, voice, stats: FaceStats | None = None, cues: FaceCues | None = None,
              options: FaceOptions | None = None) -> np.ndarray:
    """Morph keys of a face for the frames of a dance.

    Parameters
    ----------
    times : ndarray, shape (n_frames,)
        Audio time of every output frame, seconds, at 30 fps (frame ``i`` is VMD frame ``i``).
    voice : VoiceAnalysis
        The song's voice (:func:`gpchoreo.music.voice.analyse_voice`).
    stats : FaceStats, optional
        The style's face (default :data:`~gpchoreo.learn.face_stats.NEUTRAL`).
    cues : FaceCues, optional
        Bars, their loudness and repeats (for the expressions), the body's big moves (for blinks).
    options : FaceOptions, optional

    Returns
    -------
    ndarray of MORPH_DTYPE, shape (n_keys,)
        Sorted by frame; empty for ``mode="off"``.
    """
    o = options if options is not None else FaceOptions()
    stats = stats if stats is not None else NEUTRAL
    cues = cues if cues is not None else FaceCues()
    times = np.asarray(times, dtype=np.float64)
    keys = _Keys(len(times))
    if o.mode == "off" or not len(times):
        return keys.array()
    fps = 1.0 / float(np.median(np.diff(times))) if len(times) > 1 else 30.0
    frame0 = -times[0] * fps                      # the frame that plays at audio time 0

    def frame_of(t):
        return np.rint(np.asarray(t, dtype=np.float64) * fps + frame0).astype(np.int64)

    moments = np.union1d(_rest_starts(voice, frame_of), np.asarray(cues.move_ends, dtype=np.int64))
    _blinks(keys, stats, moments, fps, np.random.default_rng(o.seed))
    keys.add("まばたき", len(times) - 1, 0.0)      # the face spans the dance's frames, as its body does
    if o.mode == "full":
        _mouth(keys, voice, stats, frame_of)
        if cues.bars is not None and cues.bar_loudness is not None and stats.expressions:
            _expressions(keys, stats, frame_of(np.asarray(cues.bars, dtype=np.float64).reshape(-1, 2)),
                         np.asarray(cues.bar_loudness, dtype=np.float64), cues.repeats)
    return keys.array()


def face_for_song(stereo, sr: int, times, grid=None, repeats: dict | None = None, stats: FaceStats | None = None,
                  options: FaceOptions | None = None, move_ends=None) -> np.ndarray:
    """:func:`make_face` from the song's samples: its voice found, its bars' loudness measured.

    Parameters
    ----------
    stereo : ndarray of float32, shape (n, channels) or (n,)
        The song (two channels let the voice be found in the centre of the mix).
    sr : int
        Sample rate, Hz.
    times : ndarray, shape (n_frames,)
        Audio time of every output frame, seconds.
    grid : BeatGrid, optional
        The song's grid (for the expressions).
    repeats, stats, options
        As :class:`FaceCues` and :func:`make_face`.
    move_ends : ndarray of int, optional
        Frames where the body's big moves end (:func:`big_move_ends`).
    """
    from ..music.voice import analyse_voice, bar_loudness

    o = options if options is not None else FaceOptions()
    if o.mode == "off":
        return make_face(times, None, stats, options=o)
    voice = analyse_voice(stereo, sr)
    bars = np.asarray(grid.bars, dtype=np.float64).reshape(-1, 2) if grid is not None else None
    cues = FaceCues(bars=bars, bar_loudness=bar_loudness(stereo, sr, bars) if bars is not None else None,
                    repeats=dict(repeats or {}),
                    move_ends=np.zeros(0, np.int64) if move_ends is None else np.asarray(move_ends, np.int64))
    return make_face(times, voice, stats, cues, o)


def face_for_dance(dance, stereo, sr: int, stats: FaceStats | None = None,
                   options: FaceOptions | None = None) -> np.ndarray:
    """The face of a :class:`~gpchoreo.make.pipeline.Dance`: on its plan's frames, bars and the music's repeats,
    blinking also where its body's big moves end."""
    return face_for_song(stereo, sr, dance.plan.times, dance.grid, dance.repeats, stats, options,
                         move_ends=big_move_ends(dance.motion))


#: Bones whose turning makes a move big, and the share of the dance's frames that count as moving big.
MOVE_BONES = ("上半身", "下半身", "頭", "左腕", "右腕", "左ひじ", "右ひじ")
BIG_MOVE_QUANTILE = 0.9


def big_move_ends(motion) -> np.ndarray:
    """Frames (indices of the motion) where a big move ends: the body's turning speed, smoothed over 0.3 s,
    falls back below its 90th percentile. Dancers blink as a big move settles."""
    idx = [i for i in (motion.bone_index(b) for b in MOVE_BONES) if i is not None]
    if not idx or motion.n_frames < 3:
        return np.zeros(0, dtype=np.int64)
    q = motion.quaternions[:, idx]
    turn = 1.0 - np.clip(np.abs(np.sum(q[1:] * q[:-1], axis=-1)), 0.0, 1.0)
    speed = smooth(np.r_[0.0, turn.sum(axis=1)], max(1, int(round(0.3 * motion.fps))))
    big = speed > np.quantile(speed, BIG_MOVE_QUANTILE)
    return (np.nonzero(big[:-1] & ~big[1:])[0] + 1).astype(np.int64)


def song_face(samples, stereo, sr: int, grid, *, audio_start_frame: int = 0, fps: float = 30.0,
              stats: FaceStats | None = None, options: FaceOptions | None = None) -> tuple[np.ndarray, int]:
    """A face for a song alone (for a dance made elsewhere), on the frames and bars ``gpchoreo dance`` would use.

    Parameters
    ----------
    samples : ndarray of float32, shape (n,)
        The song, mono (the music's repeats are found in it, as for a dance).
    stereo : ndarray of float32, shape (n, channels)
        The same song with its channels (the voice).
    sr : int
    grid : BeatGrid
        The song's beats, audio seconds.
    audio_start_frame : int
        The VMD frame that plays at audio time 0.
    fps : float
    stats, options
        As :func:`make_face`.

    Returns
    -------
    keys : ndarray of MORPH_DTYPE
    n_frames : int
        Frames the face spans (as the dance's).
    """
    from ..music.structure import repeated_bars
    from .timeline import fit_grid_to_song, output_times

    duration = len(samples) / sr
    grid = fit_grid_to_song(grid, -audio_start_frame / fps, duration)
    repeats = repeated_bars(samples, sr, grid) if options is None or options.mode == "full" else {}
    times = output_times(duration, audio_start_frame, fps)
    return face_for_song(stereo, sr, times, grid, repeats, stats, options), len(times)


def _rest_starts(voice, frame_of) -> np.ndarray:
    """Output frames where the voice stops singing (a phrase ends), shape (n,)."""
    sung = voice.sung
    ends = np.nonzero(sung[:-1] & ~sung[1:])[0] + 1
    return frame_of(ends / voice.fps)


def _syllables(voice, frame_of):
    """Every syllable: its onset and end in output frames, and in analysis frames (an end is the next onset or the
    end of the sung run, whichever comes first)."""
    sung, onsets = voice.sung, voice.onsets
    not_sung = np.nonzero(~sung)[0]
    idx = np.searchsorted(not_sung, onsets)
    padded = np.r_[not_sung, len(sung)]
    run_end = padded[idx]
    end = np.minimum(np.r_[onsets[1:], len(sung)], run_end)
    return frame_of(onsets / voice.fps), frame_of(end / voice.fps), onsets, end


def _vowels(voice, onsets, ends, stats: FaceStats) -> np.ndarray:
    """A vowel (index into VOWELS) per syllable: the nearest formant place, weighed by the style's use, never the
    previous syllable's."""
    n = len(onsets)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    f = np.zeros((n, 2))
    for i, (a, b) in enumerate(zip(onsets, ends)):
        b = max(a + 1, min(b, a + int(0.15 * voice.fps)))      # the syllable's vowel, not its tail
        f[i] = voice.f1[a:b].mean(), voice.f2[a:b].mean()
    med = np.median(f, axis=0)
    spread = np.median(np.abs(f - med), axis=0) * 1.4826
    z = (f - med) / np.where(spread > 1e-9, spread, 1.0)
    prior = np.log(np.asarray(stats.vowel_shares, dtype=np.float64) + 0.03)
    cost = ((z[:, None, :] - VOWEL_PLACES[None]) ** 2).sum(axis=2) - 2.0 * prior[None, :]
    out = np.zeros(n, dtype=np.int64)
    prev = -1
    for i in range(n):
        order = np.argsort(cost[i], kind="stable")
        v = int(order[0]) if order[0] != prev else int(order[1])
        out[i] = prev = v
    return out


def _mouth(keys: _Keys, voice, stats: FaceStats, frame_of) -> None:
    """Lip-sync keys: a vowel per syllable, open on its onset, closed at its end.

    Closing fully between the syllables of a line measured better than fading one shape into the next
    (mouth correlation 0.705 against 0.692-0.703 on WAVEFILE's first half): the creators' tracks close too."""
    start, end, a_on, a_end = _syllables(voice, frame_of)
    vowels = _vowels(voice, a_on, a_end, stats)
    for v in VOWELS:                      # every vowel starts closed: a model's own default may not be
        keys.add(v, 0, 0.0)
    for s, e, a, v in zip(start, end, a_on, vowels):
        if e - s < 2:
            continue
        level = float(voice.level[a:a + max(1, int(0.1 * voice.fps))].max())
        peak = PEAK_MIN + (PEAK_MAX - PEAK_MIN) * level
        top = s + min(2, (e - s) // 2)
        name = VOWELS[v]
        keys.add(name, s - 1, 0.0)
        keys.add(name, top, peak)
        if e - 2 > top:
            keys.add(name, e - 2, HOLD * peak)
        keys.add(name, e, 0.0)


def _blinks(keys: _Keys, stats: FaceStats, rests: np.ndarray, fps: float, rng: np.random.Generator) -> None:
    """まばたき keys: a gamma renewal process at the style's rate and irregularity, drawn to ``rests`` (frames
    where the voice rests or a big move ends)."""
    n = keys.n_frames
    rate = max(stats.blinks_per_min, 1.0) / 60.0          # blinks a second
    cv = float(np.clip(stats.blink_cv, 0.2, 1.5))
    shape = 1.0 / cv ** 2
    scale = 1.0 / (rate * shape)
    keys.add("まばたき", 0, 0.0)
    t = rng.uniform(0.5, 1.0 / rate) * fps
    last = -np.inf
    wink_share = float(np.clip(stats.wink_share, 0.0, 1.0))
    while t < n - BLINK_SHAPE[-1][0]:
        f = int(t)
        if len(rests):
            j = int(np.argmin(np.abs(rests - f)))
            if abs(rests[j] - f) <= SNAP * fps:
                f = int(rests[j])
        f = int(max(f, last + MIN_BLINK_GAP * fps))
        if f >= n - BLINK_SHAPE[-1][0]:
            break
        name = "ウィンク" if wink_share > 0 and rng.random() < wink_share else "まばたき"
        for off, w in BLINK_SHAPE:
            keys.add(name, f + off, w)
        last = f
        t = f + rng.gamma(shape, scale) * fps


def _expressions(keys: _Keys, stats: FaceStats, bar_frames: np.ndarray, loudness: np.ndarray,
                 repeats: dict) -> None:
    """Expression keys: each expression on in its share of the bars, the loudest or the quietest ones."""
    n_bars = len(bar_frames)
    if n_bars == 0 or len(loudness) != n_bars:
        return
    order = np.argsort(-loudness, kind="stable")
    taken = np.zeros(n_bars, dtype=bool)
    for e in stats.expressions:
        k = int(round(e["share"] * n_bars))
        if k == 0:
            continue
        ranked = order if e["energy_corr"] >= 0 else order[::-1]
        on = np.zeros(n_bars, dtype=bool)
        on[[b for b in ranked if not taken[b]][:k]] = True
        for j, i in sorted(repeats.items()):         # a repeated bar repeats its source's face
            if 0 <= i < n_bars and 0 <= j < n_bars:
                on[j] = on[i] and not taken[j]
        taken |= on
        name, w = e["name"], float(e["weight"])
        keys.add(name, 0, 0.0)
        edges = np.diff(np.r_[0, on.astype(np.int8), 0])
        for a, b in zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]):
            f0, f1 = int(bar_frames[a, 0]), int(bar_frames[b - 1, 1])
            keys.add(name, f0 - FADE // 2, 0.0)
            keys.add(name, f0 + FADE // 2, w)
            keys.add(name, f1 - FADE // 2, w)
            keys.add(name, f1 + FADE // 2, 0.0)
