"""The stored filter banks are librosa's, and a song's analysis no longer imports librosa (nor numba)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from gpchoreo.music import filterbanks


@pytest.mark.parametrize("sr,n_fft,n_mels", filterbanks.SETTINGS)
def test_the_stored_banks_are_librosas_to_the_bit(sr, n_fft, n_mels):
    import librosa

    fmax = min(8000.0, sr / 2)
    mel = filterbanks.mel(sr, n_fft, n_mels, fmax)
    assert mel.dtype == np.float32 and np.array_equal(
        mel, librosa.filters.mel(sr=sr, n_fft=n_fft, n_mels=n_mels, fmax=fmax))
    assert np.array_equal(filterbanks.mel_frequencies(sr, n_fft, n_mels, fmax),
                          librosa.mel_frequencies(n_mels=n_mels + 2, fmax=fmax))
    assert np.array_equal(filterbanks.chroma(sr, n_fft), librosa.filters.chroma(sr=sr, n_fft=n_fft))


def test_another_setting_still_comes_from_librosa():
    import librosa

    assert np.array_equal(filterbanks.mel(16000, 1024, 32, 8000.0),
                          librosa.filters.mel(sr=16000, n_fft=1024, n_mels=32, fmax=8000.0))


def test_tracking_and_structure_import_neither_librosa_nor_numba(data_dir):
    code = (
        "import sys\n"
        "from gpchoreo.io.audio import load_audio\n"
        "from gpchoreo.music.tracking import track_beats\n"
        "from gpchoreo.music.structure import analyse_structure\n"
        f"y, sr = load_audio({str(data_dir / 'songs' / 'wavefile_short.mp3')!r}, max_duration=40)\n"
        "grid = track_beats(y, sr)\n"
        "analyse_structure(y, sr, grid)\n"
        "print(sorted(m for m in ('librosa', 'numba') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
