"""Mel and chroma filter banks, read from a table built with librosa (no numba compile on a first run).

librosa's utilities compile about twenty numba functions when they are imported, and on the first
run after an install (an empty numba cache) that took longer than the dance itself. The banks the
analyses use (:data:`SETTINGS`) are librosa's own arrays, stored at build time in ``filterbanks.npz``
(``scripts/build_filterbanks.py``; ``tests/test_filterbanks.py`` checks them against librosa); other
settings are computed by librosa as before.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

TABLE = Path(__file__).with_name("filterbanks.npz")
#: (sample rate, FFT size, mel bands) of the stored banks: beat tracking's and the structure analysis's.
SETTINGS = ((22050, 2048, 64), (22050, 2048, 40))


def key(kind: str, *params) -> str:
    """Name of a bank in the table."""
    return "_".join([kind] + [f"{float(p):g}" for p in params])


@functools.lru_cache(maxsize=1)
def _table() -> dict:
    try:
        with np.load(TABLE, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except OSError:      # a source tree without the built table: librosa computes every bank
        return {}


def _stored(name: str):
    a = _table().get(name)
    return None if a is None else a.copy()


def mel(sr: int, n_fft: int, n_mels: int, fmax: float) -> np.ndarray:
    """``librosa.filters.mel(sr=sr, n_fft=n_fft, n_mels=n_mels, fmax=fmax)``, shape (n_mels, n_fft // 2 + 1)."""
    a = _stored(key("mel", sr, n_fft, n_mels, fmax))
    if a is not None:
        return a
    import librosa
    return librosa.filters.mel(sr=sr, n_fft=n_fft, n_mels=n_mels, fmax=fmax)


def mel_frequencies(sr: int, n_fft: int, n_mels: int, fmax: float) -> np.ndarray:
    """``librosa.mel_frequencies(n_mels=n_mels + 2, fmax=fmax)``: the band edges of :func:`mel`, shape (n_mels + 2,)."""
    a = _stored(key("mel_frequencies", sr, n_fft, n_mels, fmax))
    if a is not None:
        return a
    import librosa
    return librosa.mel_frequencies(n_mels=n_mels + 2, fmax=fmax)


def chroma(sr: int, n_fft: int) -> np.ndarray:
    """``librosa.filters.chroma(sr=sr, n_fft=n_fft)``, shape (12, n_fft // 2 + 1)."""
    a = _stored(key("chroma", sr, n_fft))
    if a is not None:
        return a
    import librosa
    return librosa.filters.chroma(sr=sr, n_fft=n_fft)
