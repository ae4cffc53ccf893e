"""Cache, for the bar-phase study, every tuning case's tracked beats, frame features and madmom's beat 1.

Run: python benchmarks/phase_cache.py OUT_DIR [--fresh-root /work/fresh]

Cases: the songs of fresh part A and 2 of their excerpts (``fresh.cuts``), the TUNE songs of
``benchmarks/beats.py`` and their excerpts (``beats.excerpt_cuts``). Never a REPORT song nor fresh part B.
Each case is one ``.npz``: the tracked beats (before extension to the sound), the tracker's frame features
(:class:`gpchoreo.music.features.Features`), the per-band log-mel flux (64 bands, float16, for trying cues
the features do not hold), madmom's beat times and downbeats (cut to the case), the meter of both, and the
group the case belongs to (fresh: the game's music folder; TUNE: the song) for leave-one-group-out choices.
``bar_phase.py --study OUT_DIR`` reads them.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import beats as B
import fresh as F
from gpchoreo.errors import GpchoreoError
from gpchoreo.io.audio import load_audio
from gpchoreo.music.beatgrid import read_grid
from gpchoreo.music.features import HOP, N_FFT, N_MELS
from gpchoreo.music.tracking import track_beats

import os

if os.environ.get("GPCHOREO_DATA"):  # a worktree's ../shared/data is not the data folder
    B.DATA = Path(os.environ["GPCHOREO_DATA"])


def mel_flux(y: np.ndarray, sr: int) -> np.ndarray:
    """(64, n_frames) float16 positive log-mel flux, the tracker's frames and bands."""
    import librosa

    mel = librosa.feature.melspectrogram(y=y, sr=sr, n_fft=N_FFT, hop_length=HOP, n_mels=N_MELS,
                                         fmax=min(8000.0, sr / 2), power=2.0, window="hann", center=True,
                                         pad_mode="constant")
    lm = 10.0 * np.log10(np.maximum(mel, 1e-10))
    lm = np.maximum(lm, lm.max() - 80.0)
    return np.maximum(0.0, np.diff(lm, axis=1, prepend=lm[:, :1])).astype(np.float16)


def one(out: Path, name: str, group: str, y: np.ndarray, sr: int, ref, start: float, length: float, edge: float):
    path = out / (name.replace("/", "__") + ".npz")
    if path.exists():
        return
    seg = y[int(round(start * sr)):int(round((start + length) * sr))]
    try:
        grid, info = track_beats(seg, sr, return_info=True)
    except GpchoreoError:
        return
    feat = info["features"]
    rt = ref.times - start
    keep = (rt >= edge) & (rt <= length - edge)
    rd = rt[keep][ref.beat_numbers[keep] == 1]
    np.savez_compressed(
        path, t=info["beats"], meter=grid.meter, ref_meter=ref.meter, ref_t=rt[keep], ref_d=rd, group=group,
        onset=feat.onset, low=feat.low, high=feat.high, chroma=feat.chroma, bass=feat.bass, rms=feat.rms,
        fps=feat.fps, flux=mel_flux(seg, sr), edge=edge, length=length)
    print(name, flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("out", type=Path)
    ap.add_argument("--fresh-root", type=Path, default=Path("/work/fresh"))
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    for p in F.tracks(a.fresh_root, "A"):
        gp = F.grid_path(a.fresh_root, p)
        if not gp.exists():
            continue
        if (a.out / ("A_" + p.stem + ".npz")).exists():
            continue
        ref = read_grid(gp)
        y, sr = load_audio(p)
        dur = y.size / sr
        group = "fresh:" + (p.parent.name if "supertux" in str(p) else "etr")
        one(a.out, "A_" + p.stem, group, y, sr, ref, 0.0, dur, 0.0)
        for start, length in F.cuts(p, dur, ref):
            one(a.out, f"A_{p.stem}@{start:.0f}", group, y, sr, ref, start, length, 0.3)
    for rel, _, _ in B.TUNE:
        if (a.out / ("T_" + rel.replace("/", "__") + ".npz")).exists():
            continue  # cached with its excerpts (or refused; then run again into a new folder)
        ref = read_grid(B.DATA / B.HUMAN[rel]) if rel in B.HUMAN else B.reference_of(rel)
        y, sr = load_audio(B.DATA / rel)
        dur = y.size / sr
        group = "tune:" + rel
        one(a.out, "T_" + rel, group, y, sr, ref, 0.0, dur, 0.0)
        excerpt_ref = B.reference_of(rel)
        for start, length in B.excerpt_cuts(rel, dur):
            one(a.out, f"T_{rel}@{start:.0f}", group, y, sr, excerpt_ref, start, length, B.EXCERPT_EDGE)
    return 0


if __name__ == "__main__":
    sys.exit(main())
