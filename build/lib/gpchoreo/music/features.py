"""Frame features of a song for the beat tracker, computed in chunks so a long song keeps memory bounded.

A log-mel spectrogram's onset envelope (spectral flux), the same flux from the low bands only (kick drum,
bass) and from the rest, a chroma vector per frame (harmony), the bass note's chroma and the frame level
(what tells sound from silence). :mod:`.tracking` turns them into beats, :mod:`.tempo` finds their tempo.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .spectrum import power_chunks

HOP = 512
N_FFT = 2048
N_MELS = 64
LOW_HZ = 180.0          # upper edge of the "bass" bands
CHUNK_SECONDS = 60.0    # audio per feature chunk


@dataclass
class Features:
    """Frame features of a song (frame rate ``sr / HOP``).

    Attributes
    ----------
    onset : ndarray (n_frames,)
        Spectral flux of the log-mel spectrogram, all bands.
    low : ndarray (n_frames,)
        Spectral flux of the bands below ``LOW_HZ``.
    high : ndarray (n_frames,)
        Spectral flux of the bands from ``LOW_HZ`` up (snare, claps, hi-hat, chords: all but kick and bass).
    chroma : ndarray (12, n_frames)
        Chroma energy per frame (normalised to a maximum of 1).
    bass : ndarray (12, n_frames)
        Chroma of the spectrum below ``LOW_HZ`` only: the bass note (normalised the same way).
    rms : ndarray (n_frames,)
        Mean log-mel level per frame (dB).
    level : ndarray (n_frames,)
        Frame power in dB (full scale sine ~ +50 dB, digital silence -100 dB): what tells sound from silence.
    fps : float
        Frames per second.
    duration : float
        Song length in seconds.
    """

    onset: np.ndarray
    low: np.ndarray
    high: np.ndarray
    chroma: np.ndarray
    bass: np.ndarray
    rms: np.ndarray
    level: np.ndarray
    fps: float
    duration: float


def compute_features(samples: np.ndarray, sr: int) -> Features:
    """Onset envelopes and chroma of a song, chunk by chunk (bounded memory).

    Parameters
    ----------
    samples : ndarray of float, shape (n,)
        Mono audio.
    sr : int
        Sample rate in Hz.
    """
    from . import filterbanks   # librosa's banks without importing librosa (numba compiles on import)

    y = np.asarray(samples, dtype=np.float32).reshape(-1)
    n = y.shape[0]
    n_frames = 1 + n // HOP
    mel_fb = filterbanks.mel(sr, N_FFT, N_MELS, min(8000.0, sr / 2))
    chroma_fb = filterbanks.chroma(sr, N_FFT)
    mel_freqs = filterbanks.mel_frequencies(sr, N_FFT, N_MELS, min(8000.0, sr / 2))[1:-1]
    low_bands = mel_freqs < LOW_HZ
    # the bass note: FFT bins from 30 Hz (below, rumble) up to LOW_HZ folded onto pitch classes
    fft_freqs = np.fft.rfftfreq(N_FFT, 1.0 / sr)
    bass_bins = (fft_freqs >= 30.0) & (fft_freqs <= LOW_HZ)
    bass_fb = chroma_fb[:, bass_bins]
    if low_bands.sum() < 2:
        low_bands[:2] = True
    logmel = np.empty((N_MELS, n_frames), dtype=np.float32)
    chroma = np.empty((12, n_frames), dtype=np.float32)
    bass = np.empty((12, n_frames), dtype=np.float32)
    level = np.empty(n_frames, dtype=np.float32)
    for f0, f1, spec in power_chunks(y, sr, N_FFT, HOP, CHUNK_SECONDS):  # spec: (frames, bins)
        mel = spec @ mel_fb.T
        level[f0:f1] = 10.0 * np.log10(np.maximum(mel.sum(axis=1), 1e-10))
        logmel[:, f0:f1] = 10.0 * np.log10(np.maximum(mel, 1e-10)).T
        c = spec @ chroma_fb.T
        chroma[:, f0:f1] = c.T
        bass[:, f0:f1] = (spec[:, bass_bins] @ bass_fb.T).T
        del spec, mel
    # clip the dynamic range per song (as power_to_db with top_db=80 would)
    np.maximum(logmel, logmel.max() - 80.0, out=logmel)
    flux = np.maximum(0.0, np.diff(logmel, axis=1, prepend=logmel[:, :1]))
    onset = flux.mean(axis=0)
    low = flux[low_bands].mean(axis=0)
    high = flux[~low_bands].mean(axis=0)
    rms = logmel.mean(axis=0)
    del flux
    cnorm = chroma.max(axis=0, keepdims=True)
    chroma = chroma / np.maximum(cnorm, 1e-10)
    bass /= np.maximum(bass.max(axis=0, keepdims=True), 1e-10)
    return Features(onset=_detrend(onset), low=_detrend(low), high=_detrend(high), chroma=chroma, bass=bass, rms=rms,
                    level=level, fps=sr / HOP, duration=n / sr)


def _detrend(x: np.ndarray) -> np.ndarray:
    """Subtract a running mean (about 1 s) so loud and quiet passages weigh alike; clip at 0."""
    from scipy.ndimage import uniform_filter1d

    m = uniform_filter1d(x.astype(np.float64), size=43, mode="nearest")
    out = np.maximum(0.0, x - m)
    s = out.std()
    return out / s if s > 0 else out

