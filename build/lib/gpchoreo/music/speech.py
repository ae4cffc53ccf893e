"""A third sign, independent of the other two: audio that sounds like speech.

The tracker's first test (:func:`.tempo.estimate_tempo`'s steadiness) asks whether onsets are periodic,
the second (:mod:`.tonality`) whether pitches hold. Speech can pass the first: its syllables come at 3-6 per
second and a reader, a chant or words counted on a beat can be as regular as a drum. This module asks three
questions that music of every kind in ``benchmarks/beats.py``'s TUNE part answers differently from speech:

* **Gaps.** Speech stops between words and on its unvoiced stops: many short stretches (0.1 s or longer)
  far quieter than the speech around them. Music sustains (notes ring, reverb fills, a band rarely stops
  together), so its quiet frames are few. Yet speech sounds most of the time: audio that is mostly silence
  (a click track, a metronome) is not taken for it.
* **Held pitches.** Speech's pitch glides through each syllable, so :func:`.tonality.held_pitches` finds
  few held peaks; most music holds notes.
* **No steady bass.** A voice puts little energy below 100 Hz; a drum kit's kick and a bass line put a lot.
  This keeps a drum loop with gaps between its hits (a drum-and-bass stem) from passing as speech.

Audio is taken for speech only when all three agree. The gaps come from the tracker's frame levels
and cost almost nothing; the spectra for the other two are computed only for audio with gaps, so
music that sustains pays nothing more.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

GAP_DB = 20.0          # a frame this far below the loudest level within LOUD_SECONDS around it is quiet
LOUD_SECONDS = 3.0
GAP_SECONDS = 0.1      # a gap: quiet frames for at least this long, with sound before and after
BASS_HZ = (30.0, 100.0)
BASS_TOP_HZ = 8000.0   # the bass share is of the power from BASS_HZ[0] to here
SOUND_DB = 30.0        # frames within this many dB of the loud level (95th percentile) count for the bass

#: speech: quiet gaps in at least this share of the frames (espeak-ng reading on without pauses, 7 voices at
#: 130-220 words a minute: 0.038 and up; with pauses between sentences, 12 s or more: 0.135 and up). Gaps alone
#: do not tell speech from music (a drum loop, a song's staccato intro have them), so this only asks that
#: there be some; the TUNE part's music with few held notes and no bass, the two signs below, has none
SPEECH_GAPS = 0.03
#: ... but in less than this share: a speaker pauses, yet sounds most of the time (speech of every kind in
#: benchmarks/refusal.py: gaps in 0.54 of the frames at most; music there: 0.48), while a click track or a
#: metronome (30-ms beeps, 0.78) is mostly silence
SPEECH_GAPS_MAX = 0.6
#: ... and held pitches in less than this share of the sounding frames (espeak-ng speech of every kind at most
#: 0.16, the synthetic speech-like 0.27; the TUNE part's music with bass under -10 dB: 0.21 in one 5-s cut
#: without gaps, 0.44 in one with gaps, else 0.48 and up)
SPEECH_HELD = 0.35
#: ... and the power below 100 Hz at least this far (dB) below the total (espeak-ng speech of every kind
#: -16.4 dB and lower; the TUNE part's music with gaps of 0.03 or more holding pitches in < 0.35 of its
#: frames: -6.8 dB and higher)
SPEECH_BASS_DB = -12.0


@dataclass(frozen=True)
class SpeechSigns:
    """The three measures, each against its speech limit.

    Attributes
    ----------
    gaps : float
        Share of the frames in quiet gaps (:func:`gap_share`).
    held : float
        Held-pitch share (:func:`.tonality.held_pitches`); NaN when not measured.
    bass_db : float
        Bass power relative to the total, dB (:func:`bass_level`); NaN when not measured.
    """

    gaps: float
    held: float = float("nan")
    bass_db: float = float("nan")

    @property
    def is_speech(self) -> bool:
        """All three signs point to speech."""
        return bool(SPEECH_GAPS <= self.gaps < SPEECH_GAPS_MAX and self.bass_db < SPEECH_BASS_DB
                    and self.held < SPEECH_HELD)

    def describe(self) -> str:
        """One clause with the three figures and their limits."""
        return (f"quiet gaps in {self.gaps:.0%} of it (speech {SPEECH_GAPS:.0%}-{SPEECH_GAPS_MAX:.0%}), held-pitch share "
                f"{self.held:.2f} (speech < {SPEECH_HELD}), bass {self.bass_db:.0f} dB (speech < "
                f"{SPEECH_BASS_DB:.0f} dB)")


def gap_share(level: np.ndarray, fps: float) -> float:
    """Share of the frames that lie in quiet gaps between sounds.

    A frame is quiet when its level is :data:`GAP_DB` below the loudest (lightly smoothed) level within
    :data:`LOUD_SECONDS` around it; a gap is a run of quiet frames at least :data:`GAP_SECONDS` long with
    sound on both sides (a song's silent lead-in and fade-out are not gaps).

    Parameters
    ----------
    level : ndarray of float, shape (n_frames,)
        Frame power in dB (:attr:`.features.Features.level`).
    fps : float
        Frames per second.

    Returns
    -------
    float
        In [0, 1]; 0 for fewer than three frames.
    """
    from scipy.ndimage import maximum_filter1d, uniform_filter1d

    lv = np.asarray(level, dtype=np.float64).reshape(-1)
    if lv.size < 3:
        return 0.0
    loud = maximum_filter1d(uniform_filter1d(lv, 5, mode="nearest"), int(LOUD_SECONDS * fps) | 1, mode="nearest")
    quiet = np.concatenate([[0], (lv < loud - GAP_DB).astype(np.int8), [0]])
    edge = np.diff(quiet)
    start, stop = np.flatnonzero(edge == 1), np.flatnonzero(edge == -1)
    length = stop - start
    ok = (length >= GAP_SECONDS * fps) & (start > 0) & (stop < lv.size)
    return float(length[ok].sum() / lv.size)


def bass_level(samples: np.ndarray, sr: int) -> float:
    """Power in :data:`BASS_HZ` relative to the power from there to :data:`BASS_TOP_HZ`, over the
    sounding frames, in dB.

    Parameters
    ----------
    samples : ndarray of float, shape (n,)
        Mono audio.
    sr : int
        Sample rate in Hz.

    Returns
    -------
    float
        dB, at most 0: about -3 for a drum kit with a bass, -18 or lower for a voice; -100 for silence.
    """
    from .spectrum import power_chunks

    y = np.asarray(samples, dtype=np.float32).reshape(-1)
    n_fft = 2048 if sr <= 24000 else 4096
    freqs = np.fft.rfftfreq(n_fft, 1.0 / sr)
    low = (freqs >= BASS_HZ[0]) & (freqs < BASS_HZ[1])
    total = (freqs >= BASS_HZ[0]) & (freqs < min(BASS_TOP_HZ, sr / 2))
    lows, totals = [], []
    for _, _, spec in power_chunks(y, sr, n_fft, n_fft // 4, 60.0):  # spec: (frames, bins)
        lows.append(spec[:, low].sum(axis=1, dtype=np.float64))
        totals.append(spec[:, total].sum(axis=1, dtype=np.float64))
    lo, tot = np.concatenate(lows), np.concatenate(totals)
    db = 10.0 * np.log10(np.maximum(tot, 1e-10))
    sound = db > np.percentile(db, 95) - SOUND_DB
    return float(10.0 * np.log10(max(lo[sound].sum() / max(tot[sound].sum(), 1e-10), 1e-10)))


def speech_signs(samples: np.ndarray, sr: int, level: np.ndarray, fps: float,
                 held: float | None = None) -> SpeechSigns:
    """The three signs of speech, the costly two only where the cheap one (gaps) points to speech.

    Parameters
    ----------
    samples : ndarray of float, shape (n,)
        Mono audio.
    sr : int
        Sample rate in Hz.
    level : ndarray of float, shape (n_frames,)
        Frame power in dB of the same audio (:attr:`.features.Features.level`).
    fps : float
        Its frame rate.
    held : float, optional
        The held-pitch share of the same audio when the caller already has it
        (:func:`.tonality.held_pitches`, which takes a long STFT), else computed here if needed.

    Returns
    -------
    SpeechSigns
        ``held`` and ``bass_db`` are NaN when the gaps alone rule speech out (``is_speech`` is then False),
        ``held`` also when the bass does.
    """
    from .tonality import held_pitches

    gaps = gap_share(level, fps)
    if not SPEECH_GAPS <= gaps < SPEECH_GAPS_MAX:
        return SpeechSigns(gaps)
    bass = bass_level(samples, sr)
    if bass >= SPEECH_BASS_DB:
        return SpeechSigns(gaps, bass_db=bass)
    if held is None:
        held = held_pitches(samples, sr)[0]
    return SpeechSigns(gaps, held=held, bass_db=bass)
