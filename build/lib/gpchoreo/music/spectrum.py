"""Power spectrogram of a long signal, chunk by chunk, so memory stays bounded on hour-long songs."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np


def frame_chunks(y: np.ndarray, sr: int, n_fft: int, hop: int,
                 chunk_seconds: float = 60.0) -> Iterator[tuple[int, int, np.ndarray]]:
    """Yield ``(f0, f1, frames)``: consecutive blocks of STFT frames, windowed, before the FFT.

    Frame ``f`` is centred on sample ``f * hop`` (the signal is zero-padded by ``n_fft / 2`` on both
    sides, as librosa's ``center=True``), with a periodic Hann window; there are
    ``1 + len(y) // hop`` frames in all. The caller takes the FFT it needs (:func:`power_chunks`: the power
    spectrum; the voice analysis: the complex spectra of both channels).

    Parameters
    ----------
    y : ndarray of float32, shape (n,)
        Mono audio (one channel).
    sr : int
        Sample rate in Hz (sets how many frames a chunk holds).
    n_fft, hop : int
        Window length and hop, samples.
    chunk_seconds : float
        Audio per block.

    Yields
    ------
    f0, f1 : int
        The block holds frames ``[f0, f1)``.
    frames : ndarray of float32, shape (f1 - f0, n_fft)
        The windowed frames.
    """
    n = y.shape[0]
    n_frames = 1 + n // hop
    half = n_fft // 2
    window = np.hanning(n_fft + 1)[:-1].astype(np.float32)
    chunk = max(1, int(chunk_seconds * sr / hop))
    for f0 in range(0, n_frames, chunk):
        f1 = min(n_frames, f0 + chunk)
        # samples [f0*hop - half, (f1-1)*hop + half) of the signal, zeros outside it
        a, b = f0 * hop - half, (f1 - 1) * hop + half
        seg = np.zeros(b - a, dtype=np.float32)
        lo, hi = max(a, 0), min(b, n)
        if hi > lo:
            seg[lo - a:hi - a] = y[lo:hi]
        frames = np.lib.stride_tricks.sliding_window_view(seg, n_fft)[::hop][: f1 - f0]
        yield f0, f1, frames * window


def power_chunks(y: np.ndarray, sr: int, n_fft: int, hop: int,
                 chunk_seconds: float = 60.0) -> Iterator[tuple[int, int, np.ndarray]]:
    """Yield ``(f0, f1, power)`` for consecutive blocks of STFT frames: those of :func:`frame_chunks` (the same
    parameters), block ``[f0, f1)`` as its power spectrum.

    Yields
    ------
    f0, f1 : int
    power : ndarray of float32, shape (f1 - f0, n_fft // 2 + 1)
        |STFT|² of those frames.
    """
    for f0, f1, frames in frame_chunks(y, sr, n_fft, hop, chunk_seconds):
        yield f0, f1, np.abs(np.fft.rfft(frames, axis=1)).astype(np.float32) ** 2
