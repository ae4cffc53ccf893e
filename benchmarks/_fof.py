"""Beat figures on 8 real recorded songs with charted tempo maps, nobody's tuning set (issue 21, part C).

A helper of ``benchmarks/beats.py`` (mido needed: the ``train`` extra, or a venv with it)::

    python benchmarks/beats.py --fof [--weights W.npz] [--fof-root /work/beatdata/fof]

The songs are Debian's ``fretsonfire-songs-sectoid`` (MIT-style licence) and ``fretsonfire-songs-muldjord``
(CC BY-SA 3.0): metal and rock recordings made for the game Frets on Fire, each with a ``notes.mid`` chart
whose tempo map the charter synchronised to the audio. ``--root`` is where ``dpkg-deb -x`` unpacked them
(``apt-get download`` both, as ``scripts/make_beat_data.py`` does for its packages). They are never used
for training or tuning: they are a held-out check on real recordings, against a grid no tracker made.

The reference grid is the chart's tempo map from tick 0 (``beat_arrange.midi_grid``; the charts have no
``delay`` in song.ini). A chart's beat level can be twice or half the one a listener taps (fast metal), so
besides beat F (mir_eval, +-70 ms) the table gives F at the best of the chart's level, double and half
(``F any``). The charts have no real bar lines (no or one 4/4 signature), so downbeats are not scored.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import mir_eval
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import beat_arrange  # noqa: E402
import mido  # noqa: E402

from gpchoreo.errors import GpchoreoError  # noqa: E402
from gpchoreo.io.audio import load_audio  # noqa: E402
sys.path.insert(0, str(Path(__file__).resolve().parent))  # benchmarks/: _common
from _common import tracker  # noqa: E402

SONGS = "usr/share/games/fretsonfire/data/songs"


def song_audio(folder: Path, sr: int = 22050):
    """The song's stems (song.ogg and guitar.ogg, where present) mixed to mono."""
    parts = [load_audio(folder / name, sr=sr)[0] for name in ("song.ogg", "guitar.ogg") if (folder / name).exists()]
    n = max(p.size for p in parts)
    y = np.zeros(n, np.float32)
    for p in parts:
        y[:p.size] += p
    return y / max(1e-9, float(np.max(np.abs(y)))) * 0.9, sr


def levels(ref: np.ndarray):
    """The reference at its own level, doubled (a beat between each pair) and halved (both phases)."""
    double = np.sort(np.concatenate([ref, (ref[:-1] + ref[1:]) / 2]))
    return [ref, double, ref[::2], ref[1::2]]


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--root", type=Path, default=Path("/work/beatdata/fof"))
    ap.add_argument("--weights", help="also score the beat network with these exported weights")
    a = ap.parse_args(argv)
    kinds = ("dsp", "default") + (("net", "hybrid") if a.weights else ())
    trackers = {k: tracker(k, a.weights) for k in kinds}
    folders = sorted(p.parent for p in (a.root / SONGS).glob("*/*/notes.mid"))
    if not folders:
        sys.exit(f"no Frets on Fire songs under {a.root / SONGS}")
    print(f"{'song':40s} {'chart BPM':>9s} " + " ".join(f"{n + ' F':>7s} {n + ' Fany':>8s} {n + ' s':>6s}"
                                                   for n in trackers))
    table = {n: [] for n in trackers}
    for folder in folders:
        y, sr = song_audio(folder)
        ref, _ = beat_arrange.midi_grid(mido.MidiFile(folder / "notes.mid"), end_seconds=y.size / sr)
        ref = ref[ref >= 5.0]  # the first 5 s are not scored (as mir_eval.beat.trim_beats)
        row = f"{folder.parent.name + '/' + folder.name:40s} {60 / np.median(np.diff(ref)):9.1f} "
        for name, track in trackers.items():
            t0 = time.perf_counter()
            try:
                est = track(y, sr).times
            except GpchoreoError as exc:
                row += f"REFUSED ({exc}) "
                table[name].append((0.0, 0.0))
                continue
            dt = time.perf_counter() - t0
            est = est[est >= 5.0]
            f = mir_eval.beat.f_measure(ref, est, f_measure_threshold=0.07)
            fany = max(mir_eval.beat.f_measure(r, est, f_measure_threshold=0.07) for r in levels(ref))
            table[name].append((f, fany))
            row += f"{f:7.3f} {fany:8.3f} {dt:6.1f} "
        print(row, flush=True)
    for name, rows in table.items():
        r = np.array(rows)
        print(f"{name}: median beat F {np.median(r[:, 0]):.3f}, median F at any of the three levels "
              f"{np.median(r[:, 1]):.3f}; F any >= 0.9 on {int(np.sum(r[:, 1] >= 0.9))}/{len(rows)} songs")


if __name__ == "__main__":
    main()
