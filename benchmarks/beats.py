"""Beat tracker figures: F-measures vs human annotations, tempo/meter on real songs, speed and memory.

Run: /work/venv/bin/python benchmarks/beats.py
"""

from __future__ import annotations

import resource
import time
from pathlib import Path

import mir_eval
import numpy as np

from gpchoreo.beats import compute_features, estimate_tempo, track_beats
from gpchoreo.io.audio import load_audio
from gpchoreo.io.beats import read_beats

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
CLIPS = [("Ballroom Media-105901 (waltz)", "beats/ballroom/Media-105901.wav", "beats/ballroom/Media-105901.beats"),
         ("GTZAN country.00000", "beats/gtzan/country.00000.wav", "beats/gtzan/gtzan_country_00000.beats"),
         ("madmom sample (2.8 s)", "beats/madmom_tests/sample.wav", "beats/madmom_tests/sample.beats")]
SONGS = [("wavefile_short", "songs/wavefile_short.mp3", None),
         ("C_2 cha-cha", "ballroom_songs/C_2/audio.mp3", 4), ("R_2 rumba", "ballroom_songs/R_2/audio.mp3", 4),
         ("T_5 tango", "ballroom_songs/T_5/audio.mp3", 4), ("W_1 waltz", "ballroom_songs/W_1/audio.mp3", 3)]


def regression_bpm(times):
    k = np.arange(times.size)
    return 60.0 / np.polyfit(k, times, 1)[0]


def main():
    print("== beat / downbeat F-measure vs human annotations (mir_eval, ±70 ms, no trimming)")
    for label, audio, beats in CLIPS:
        y, sr = load_audio(DATA / audio)
        ref = read_beats(DATA / beats)
        try:
            est = track_beats(y, sr)
        except Exception as exc:  # report, don't stop the benchmark
            print(f"  {label:32s} {type(exc).__name__}: {exc}")
            continue
        fb = mir_eval.beat.f_measure(ref.times, est.times)
        fd = mir_eval.beat.f_measure(ref.downbeats, est.downbeats) if ref.downbeats.size else float("nan")
        print(f"  {label:32s} beat F {fb:.3f}  downbeat F {fd:.3f}  meter {est.meter} (ref {ref.meter})  "
              f"tempo {est.tempo:.1f} (ref {ref.tempo:.1f})")

    print("== tempo and meter on the real songs (BPM: tracked median IBI / regression over all beats / "
          "onset-ACF peak; ACF value at the tempo, its 4/3 and 3/2 multiples)")
    songs = []
    for label, path, meter_expected in SONGS:
        y, sr = load_audio(DATA / path)
        songs.append(y)
        t0 = time.perf_counter()
        est, info = track_beats(y, sr, return_info=True)
        dt = time.perf_counter() - t0
        f = info["features"]
        env = f.onset + f.low
        from gpchoreo.beats import _acf
        r = _acf(env, int(f.fps * 3))
        acf_at = lambda bpm: float(np.interp(60 * f.fps / bpm, np.arange(r.size), r))  # noqa: E731
        b = est.tempo
        m = f"meter {est.meter}" + ("" if meter_expected is None else f" (expected {meter_expected})")
        print(f"  {label:16s} {est.tempo:6.1f} / {regression_bpm(est.times):6.1f} / {info['bpm_acf']:6.1f} BPM  {m}"
              f"  bars {est.n_bars:3d}  ACF {acf_at(b):.2f} x4/3 {acf_at(b * 4 / 3):.2f} x3/2 {acf_at(b * 1.5):.2f}"
              f"  ACF@180 {acf_at(180):.2f}  {dt:.2f} s")

    print("== speed and memory on a 4-minute input (real songs concatenated)")
    y4 = np.concatenate(songs)[: 240 * 22050]
    t0 = time.perf_counter()
    est = track_beats(y4, 22050)
    dt = time.perf_counter() - t0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"  {y4.size / 22050:.0f} s of audio: tracked in {dt:.2f} s ({len(est)} beats), "
          f"peak RSS of this process so far {rss:.0f} MB")
    import tracemalloc
    tracemalloc.start()
    compute_features(y4, 22050)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    print(f"  feature extraction peak allocation {peak / 2**20:.0f} MB (audio itself {y4.nbytes / 2**20:.0f} MB)")
    _ = estimate_tempo


if __name__ == "__main__":
    main()
