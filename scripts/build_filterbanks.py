"""Write src/gpchoreo/music/filterbanks.npz: librosa's mel and chroma filter banks for the analyses' settings.

A song's analysis needs two fixed matrices per setting (mel and chroma filter banks). Computing them
imports librosa, whose utilities compile about twenty numba functions on import: 20-30 s on the first
dance after an install (an empty numba cache), against a few seconds for the next one. Stored here at
build time, they are read with numpy; any other setting still asks librosa (music/filterbanks.py).

    python scripts/build_filterbanks.py
"""

from __future__ import annotations

import io
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))


def main() -> int:
    import librosa

    from gpchoreo.music.filterbanks import SETTINGS, TABLE, key

    arrays = {}
    for sr, n_fft, n_mels in SETTINGS:
        fmax = min(8000.0, sr / 2)
        arrays[key("mel", sr, n_fft, n_mels, fmax)] = librosa.filters.mel(sr=sr, n_fft=n_fft, n_mels=n_mels, fmax=fmax)
        arrays[key("mel_frequencies", sr, n_fft, n_mels, fmax)] = librosa.mel_frequencies(n_mels=n_mels + 2,
                                                                                           fmax=fmax)
        arrays[key("chroma", sr, n_fft)] = librosa.filters.chroma(sr=sr, n_fft=n_fft)
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    TABLE.write_bytes(buf.getvalue())
    print(f"wrote {TABLE} ({len(arrays)} arrays, librosa {librosa.__version__})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
