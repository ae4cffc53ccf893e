"""A second sign of music, independent of onset periodicity: pitches that hold.

The tracker refuses audio whose onsets are no more periodic than noise (:data:`.confidence.Z_REFUSE`).
Some music has a beat too soft for that test (a string waltz without drums, a rubato orchestral passage),
so before refusing it asks this module whether the audio holds *pitches*: spectral peaks that stay at
one frequency for :data:`HOLD_SECONDS` or longer (a held note, a chord), several at once (a note's
partials, a chord's notes). Noise of any colour has no such peaks (its periodogram's peaks move frame by
frame), clicks have none, and speech has none worth counting (its pitch glides through each syllable and
stops between them); silence has no peaks at all.

Only called on the refusal path, so it costs nothing on music whose beat is clear.
"""

from __future__ import annotations

import numpy as np

BIN_HZ = 5.4          # STFT bin width aimed at (n_fft 4096 at 22.05 kHz): resolves partials from 80 Hz
HOP_SECONDS = 0.046   # frame step
F_LO, F_HI = 80.0, 4000.0  # where partials of notes are looked for
PEAK_DB = 8.0         # a peak stands this far above the spectrum's running mean over BACKGROUND_HZ
BACKGROUND_HZ = 80.0
HOLD_SECONDS = 0.4    # a pitch held this long (within one bin either way) counts
MIN_PEAKS = 2         # ... when at least this many are held at once
SOUND_DB = 40.0       # frames within this many dB of the loud level (95th percentile) count as sound


#: music: held pitches in at least this share of the sounding frames (speech-like signals and espeak-ng
#: speech in benchmarks/refusal.py: at most 0.22; the TUNE part's string waltzes W_1, W_4, W_15 and the
#: annotated waltz clip: 0.82 or more in every 30-s excerpt and its first 5 s)
MUSIC_SHARE = 0.5
#: ... on at least this many semitones (a constant hum with its harmonics: 7 at most; those TUNE waltz
#: excerpts: 27 or more, 5-s cuts included); a semitone counts when a peak is held on it in 1 % of the sounding frames
MUSIC_NOTES = 14
NOTE_PRESENCE = 0.01


def held_pitches(samples: np.ndarray, sr: int) -> tuple[float, int]:
    """Share of the sounding frames in which at least :data:`MIN_PEAKS` spectral peaks hold their
    frequency for :data:`HOLD_SECONDS`, and on how many semitones such held peaks lie.

    Parameters
    ----------
    samples : ndarray of float, shape (n,)
        Mono audio.
    sr : int
        Sample rate in Hz.

    Returns
    -------
    share : float
        In [0, 1]: music with held notes scores high, noise, clicks and speech near 0 (0 for silence
        or audio shorter than two holds).
    notes : int
        Semitones (MIDI numbers) held in at least :data:`NOTE_PRESENCE` of the sounding frames: a melody
        and its chords cover dozens, a hum or a test tone the few of its harmonics.
    """
    from scipy.ndimage import maximum_filter1d, minimum_filter1d, uniform_filter1d

    from .spectrum import power_chunks

    y = np.asarray(samples, dtype=np.float32).reshape(-1)
    n_fft = int(2 ** np.round(np.log2(sr / BIN_HZ)))
    hop = max(1, int(round(HOP_SECONDS * sr)))
    hold = max(2, int(round(HOLD_SECONDS * sr / hop)))
    if y.size < n_fft + 2 * hold * hop:
        return 0.0, 0
    freqs = np.fft.rfftfreq(n_fft, 1.0 / sr)
    band = (freqs >= F_LO) & (freqs <= min(F_HI, 0.45 * sr))
    semitone = np.round(12 * np.log2(freqs[band] / 440.0) + 69).astype(int)
    width = max(3, int(round(BACKGROUND_HZ / (sr / n_fft))) | 1)
    held_frames, levels, notes = [], [], []
    for _, _, spec in power_chunks(y, sr, n_fft, hop, 60.0):  # spec: (frames, bins)
        levels.append(10.0 * np.log10(np.maximum(spec.sum(axis=1), 1e-10)))
        db = 10.0 * np.log10(np.maximum(spec[:, band], 1e-10))
        background = uniform_filter1d(db, size=width, axis=1, mode="nearest")
        # a peak: a local maximum standing PEAK_DB above its neighbourhood (in a flat spectrum, none)
        peak = (db - background > PEAK_DB) & (db >= maximum_filter1d(db, size=3, axis=1, mode="nearest"))
        # held: a peak with a peak within one bin of it in every frame of the HOLD window around it
        near = maximum_filter1d(peak, size=3, axis=1, mode="constant")
        kept = minimum_filter1d(near, size=hold, axis=0, mode="constant") & peak
        held_frames.append(kept.sum(axis=1))
        notes.append(kept)
        del spec, db, background
    held = np.concatenate(held_frames)
    level = np.concatenate(levels)
    sound = level > np.percentile(level, 95) - SOUND_DB
    if not np.any(sound):
        return 0.0, 0
    kept = np.concatenate(notes)[sound]
    per_note = np.zeros(semitone.max() + 1)
    np.add.at(per_note, semitone, kept.sum(axis=0))
    per_note /= sound.sum()
    return float(np.mean(held[sound] >= MIN_PEAKS)), int(np.sum(per_note >= NOTE_PRESENCE))


def sounds_tonal(share: float, notes: int) -> bool:
    """Whether :func:`held_pitches`' result is music's: many held pitches, on many notes."""
    return share >= MUSIC_SHARE and notes >= MUSIC_NOTES
