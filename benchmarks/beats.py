"""Beat tracker figures: F-measures vs human annotations, tempo/meter on real songs, speed and memory,
for the default tracker and (when installed: ``pip install gpchoreo[madmom]``) madmom's RNN tracker.

Run: /work/venv/bin/python benchmarks/beats.py [--hour] [--no-madmom]

``--hour`` also builds a one-hour input (the real songs concatenated, as .flac and, where PyAV has the
encoders, .mp3 and .m4a, in a temporary directory) and runs ``gpchoreo beats`` on each in a fresh process,
reporting wall time and peak RSS (slow: about 2 minutes to encode, ~20 s per run).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mir_eval
import numpy as np

from gpchoreo.music.tracking import _acf, track_beats, track_beats_madmom
from gpchoreo.io.audio import load_audio
from gpchoreo.io.beats import read_beats

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
CLIPS = [("Ballroom Media-105901 (waltz)", "beats/ballroom/Media-105901.wav", "beats/ballroom/Media-105901.beats"),
         ("GTZAN country.00000", "beats/gtzan/country.00000.wav", "beats/gtzan/gtzan_country_00000.beats"),
         ("madmom sample (2.8 s)", "beats/madmom_tests/sample.wav", "beats/madmom_tests/sample.beats")]
SONGS = [("wavefile_short", "songs/wavefile_short.mp3", 4),
         ("C_2 cha-cha", "ballroom_songs/C_2/audio.mp3", 4), ("R_2 rumba", "ballroom_songs/R_2/audio.mp3", 4),
         ("T_5 tango", "ballroom_songs/T_5/audio.mp3", 4), ("W_1 waltz", "ballroom_songs/W_1/audio.mp3", 3)]


def regression_bpm(times):
    """Tempo from a straight-line fit of beat time vs. index (not limited by the frame rate)."""
    k = np.arange(times.size)
    return 60.0 / np.polyfit(k, times, 1)[0]


def clips(trackers):
    print("== beat / downbeat F-measure vs human annotations (mir_eval, ±70 ms, no trimming)")
    for label, audio, beats in CLIPS:
        y, sr = load_audio(DATA / audio)
        ref = read_beats(DATA / beats)
        for tname, track in trackers.items():
            try:
                est = track(y, sr)
            except Exception as exc:  # report, don't stop the benchmark
                print(f"  {label:30s} {tname:8s} {type(exc).__name__}: {exc}")
                continue
            fb = mir_eval.beat.f_measure(ref.times, est.times)
            fd = mir_eval.beat.f_measure(ref.downbeats, est.downbeats) if ref.downbeats.size else float("nan")
            print(f"  {label:30s} {tname:8s} beat F {fb:.3f}  downbeat F {fd:.3f}  meter {est.meter} "
                  f"(ref {ref.meter})  tempo {regression_bpm(est.times):.1f} (ref {ref.tempo:.1f})")


def bar_phase_counts(est, ref, tol=0.1):
    """(ref.meter,) how many of ``est``'s downbeats fall on the reference's beat 1, 2, ... (within ``tol`` s)."""
    if len(ref) == 0 or est.downbeats.size == 0:
        return np.zeros(ref.meter, int)
    j = np.abs(ref.times[None, :] - est.downbeats[:, None]).argmin(axis=1)
    near = np.abs(ref.times[j] - est.downbeats) < tol
    return np.bincount(ref.beat_numbers[j[near]] - 1, minlength=ref.meter)[: ref.meter]


def bar_phase(trackers):
    """Which beat of the reference bar the default tracker's downbeats land on: madmom's on the real songs
    (and the real dance's motion downbeats on wavefile), the human annotation on the annotated clips."""
    from gpchoreo.body.motion import load_motion
    from gpchoreo.music.motion_beats import grid_from_motion
    from gpchoreo.music.beatgrid import BeatGrid

    print("== bar phase: default tracker's downbeats counted on the reference's beat 1, 2, ... "
          "(nearest reference beat within 0.1 s)")
    agree = total = 0
    for label, audio, beats in CLIPS[:2]:
        est = track_beats(*load_audio(DATA / audio))
        c = bar_phase_counts(est, read_beats(DATA / beats))
        print(f"  {label:30s} vs annotation: {c.tolist()}  majority beat {c.argmax() + 1}")
    for label, path, _ in SONGS:
        y, sr = load_audio(DATA / path)
        est = track_beats(y, sr)
        if label == "wavefile_short":
            mg = grid_from_motion(load_motion(DATA / "dances" / "wavefile" / "wavefile_v2.vmd"))
            c = bar_phase_counts(est, BeatGrid(mg.times - 155 / 30, mg.beat_numbers), tol=0.5 * est.period)
            print(f"  {label:30s} vs the dance's motion downbeats (audio = motion - 155/30 s): {c.tolist()}  "
                  f"majority beat {c.argmax() + 1}")
        if "madmom" not in trackers:
            continue
        c = bar_phase_counts(est, trackers["madmom"](y, sr))
        total += 1
        agree += int(c.argmax() == 0)
        print(f"  {label:30s} vs madmom: {c.tolist()}  majority beat {c.argmax() + 1}  "
              f"({100 * c[0] / max(c.sum(), 1):.0f} % on beat 1)")
    if total:
        print(f"  real songs whose majority bar phase agrees with madmom: {agree}/{total}")


def songs(trackers):
    print("== tempo and meter on the real songs (BPM from a line fit over all beats; last beat vs. duration; "
          "onset-ACF at the tempo's 4/3 and 3/2 multiples for the default)")
    tempos = {}
    for label, path, meter_expected in SONGS:
        y, sr = load_audio(DATA / path)
        for tname, track in trackers.items():
            t0 = time.perf_counter()
            est = track(y, sr)
            dt = time.perf_counter() - t0
            bpm = regression_bpm(est.times)
            tempos.setdefault(label, {})[tname] = bpm
            ok = "ok" if est.meter == meter_expected else f"WRONG (expected {meter_expected})"
            print(f"  {label:16s} {tname:8s} {bpm:6.1f} BPM  meter {est.meter} {ok:3s}  bars {est.n_bars:3d}  "
                  f"beats {est.times[0]:5.2f}..{est.times[-1]:6.2f} of {y.size / sr:6.1f} s  {dt:5.2f} s")
        if len(trackers) > 1:
            a, b = tempos[label]["default"], tempos[label]["madmom"]
            print(f"  {'':16s} tempo difference default vs madmom {100 * (a - b) / b:+.2f} %")
    y, sr = load_audio(DATA / SONGS[0][1])
    _, info = track_beats(y, sr, return_info=True)
    f = info["features"]
    r = _acf(f.onset + f.low, int(f.fps * 3))
    b = info["bpm_acf"]
    at = [float(np.interp(60 * f.fps / (b * m), np.arange(r.size), r)) for m in (1, 4 / 3, 1.5)]
    print(f"  wavefile onset ACF at {b:.1f} BPM {at[0]:.2f}, x4/3 {at[1]:.2f}, x3/2 {at[2]:.2f}")


def speed(trackers):
    print("== seconds per 4-minute song (real songs concatenated, 240 s)")
    y4 = np.concatenate([load_audio(DATA / p)[0] for _, p, _ in SONGS[:3]])[: 240 * 22050]
    for tname, track in trackers.items():
        t0 = time.perf_counter()
        est = track(y4, 22050)
        print(f"  {tname:8s} {time.perf_counter() - t0:6.2f} s  ({len(est)} beats)")


def _write_hour(tmp: Path) -> list[Path]:
    """One hour of the real songs (stereo 44.1 kHz) as flac, and mp3/m4a where PyAV can encode them."""
    import av
    import soundfile as sf

    sr, need = 44100, 3600 * 44100
    parts = []
    for _, p, _ in SONGS:
        x, _ = load_audio(DATA / p, sr=sr, mono=False)
        parts.append(x if x.ndim == 2 and x.shape[1] == 2 else np.repeat(x.reshape(-1, 1)[:, :1], 2, axis=1))
    cat = np.concatenate(parts)

    def blocks():
        n = 0
        while n < need:
            k = min(cat.shape[0], need - n)
            for a in range(0, k, 10 * sr):
                yield cat[a:min(k, a + 10 * sr)]
            n += k

    out = [tmp / "hour.flac"]
    with sf.SoundFile(out[0], "w", sr, 2, format="FLAC") as f:
        for b in blocks():
            f.write(b)
    for ext, codec in (("mp3", "libmp3lame"), ("m4a", "aac")):
        try:
            av.codec.Codec(codec, "w")
        except Exception:
            print(f"  (no {codec} encoder: no .{ext})")
            continue
        path = tmp / f"hour.{ext}"
        with av.open(str(path), "w") as c:
            st = c.add_stream(codec, rate=sr, layout="stereo")
            st.bit_rate = 128000
            pts = 0
            for b in blocks():
                fr = av.AudioFrame.from_ndarray(np.ascontiguousarray(b.T), format="fltp", layout="stereo")
                fr.sample_rate, fr.pts = sr, pts
                pts += b.shape[0]
                for pkt in st.encode(fr):
                    c.mux(pkt)
            for pkt in st.encode(None):
                c.mux(pkt)
        out.append(path)
    return out


def hour():
    print("== one-hour input: `gpchoreo beats FILE -o OUT` in a fresh process (wall time, peak RSS)")
    # VmHWM (peak RSS of this address space) starts afresh at exec; ru_maxrss of a child would start from
    # this benchmark's own peak at fork time
    code = ("import sys\nfrom gpchoreo.cli import main\nrc = main(sys.argv[1:])\n"
            "hwm = [l.split()[1] for l in open('/proc/self/status') if l.startswith('VmHWM')]\n"
            "print('MAXRSS', hwm[0] if hwm else 'nan', file=sys.stderr)\nsys.exit(rc)")
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        files = _write_hour(Path(d))
        print(f"  built {', '.join(p.name for p in files)} in {time.perf_counter() - t0:.0f} s")
        for p in files:
            t0 = time.perf_counter()
            r = subprocess.run([sys.executable, "-c", code, "-q", "beats", str(p), "-o", str(p) + ".beats"],
                               capture_output=True, text=True)
            dt = time.perf_counter() - t0
            rss = [ln for ln in r.stderr.splitlines() if ln.startswith("MAXRSS")]
            mb = float(rss[0].split()[1]) / 1024 if rss else float("nan")
            print(f"  {p.name:10s} {os.path.getsize(p) / 2**20:5.0f} MB file: {dt:5.1f} s, peak RSS {mb:4.0f} MB, "
                  f"exit {r.returncode}: {r.stdout.strip() or r.stderr.strip()[-200:]}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hour", action="store_true", help="also measure a one-hour input (slow)")
    ap.add_argument("--no-madmom", action="store_true", help="skip madmom even if installed")
    a = ap.parse_args()
    trackers = {"default": track_beats}
    if not a.no_madmom and importlib.util.find_spec("madmom") is not None:
        trackers["madmom"] = track_beats_madmom
    else:
        print("(madmom not installed or skipped: pip install gpchoreo[madmom] for the comparison)")
    clips(trackers)
    bar_phase(trackers)
    songs(trackers)
    speed(trackers)
    if a.hour:
        hour()


if __name__ == "__main__":
    main()
