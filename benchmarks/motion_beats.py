"""Beat grids read from motions alone, checked against what we know.

Prints, in one run:
- WAVEFILE: the motion's tempo and grid against its song's grid (librosa's beat tracker on the mp3,
  tempo by a line fit through the tracked beats, motion time = audio time + 160/30 s); the beat
  offset in frames and, for each of the 4 possible bar phases of the audio beats, how far the motion
  downbeats are from them (the audio side has no downbeat tracker here: all four are listed).
- The dance loops (120 BPM, one bar of 60 frames from a downbeat), tiled 8 times.
- Every other real dance: tempo, meter, confidence, downbeat margin, dancing span.
- The non-dances: the error or the grid.
Writes out/motion_beats_wavefile.png (speed with beats and downbeats) — look at it.

Run: /work/venv/bin/python benchmarks/motion_beats.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DATA = REPO.parent / "shared" / "data"
OUT = REPO / "out"  # git-ignored


def tiled(m, reps=8, length=60):
    from gpchoreo.motion import Motion
    pos = np.concatenate([np.tile(m.positions[:length], (reps, 1, 1)), m.positions[:1]])
    qua = np.concatenate([np.tile(m.quaternions[:length], (reps, 1, 1)), m.quaternions[:1]])
    return Motion(m.bone_names, pos, qua, m.fps)


def audio_grid(path, start_frame=160, fps=30.0):
    """Beat times (motion seconds) and tempo of a song from librosa, tempo by a robust line fit."""
    import librosa
    y, sr = librosa.load(path, sr=22050)
    _, beats = librosa.beat.beat_track(y=y, sr=sr, units="time")
    k = np.arange(beats.size)
    keep = np.ones(beats.size, bool)
    for _ in range(3):  # drop tracker slips, refit
        a = np.polyfit(k[keep], beats[keep], 1)
        res = beats - np.polyval(a, k)
        keep = np.abs(res) < 2.5 * np.std(res[keep]) + 1e-9
    return beats + start_frame / fps, 60.0 / a[0], np.polyval(a, k) + start_frame / fps


def main() -> int:
    from gpchoreo import motion_beats as mb
    from gpchoreo.errors import NoBeatError
    from gpchoreo.motion import load_motion

    OUT.mkdir(parents=True, exist_ok=True)
    fps = 30.0
    # ------------------------------------------------------------------ wavefile
    wf = DATA / "dances" / "wavefile" / "wavefile_v2.vmd"
    m = load_motion(wf)
    r = mb.analyze_motion(m, name=wf.name)
    beats_a, tempo_a, fit_a = audio_grid(DATA / "songs" / "wavefile_short.mp3")
    g = r.grid
    print("== WAVEFILE (wavefile_v2.vmd vs librosa on wavefile_short.mp3, audio_start_frame=160)")
    print(f"audio tempo (line fit through {beats_a.size} librosa beats): {tempo_a:.2f} BPM")
    print(f"motion tempo: {r.tempo:.2f} BPM  error {100 * (r.tempo / tempo_a - 1):+.2f} %  "
          f"confidence {r.confidence:.2f}  downbeat margin {r.downbeat_margin:.2f}  "
          f"dancing {r.active[0]:.1f}-{r.active[1]:.1f} s")
    inside = (beats_a > r.active[0]) & (beats_a < r.active[1])
    d = np.array([(g.times - x)[np.argmin(np.abs(g.times - x))] for x in beats_a[inside]]) * fps
    print(f"motion beat - audio beat (frames): median {np.median(d):+.2f}  p10 {np.percentile(d, 10):+.2f}  "
          f"p90 {np.percentile(d, 90):+.2f}  first half {np.median(d[:d.size // 2]):+.2f}  "
          f"second half {np.median(d[d.size // 2:]):+.2f}")
    db = g.downbeats[(g.downbeats > r.active[0]) & (g.downbeats < r.active[1])]
    for j in range(4):
        cand = fit_a[j::4]
        dd = np.array([(x - cand)[np.argmin(np.abs(x - cand))] for x in db]) * fps
        print(f"  if audio beat {j} (mod 4) were the downbeat: motion downbeats off by median {np.median(dd):+.2f} "
              f"frames, within 1 frame {np.mean(np.abs(dd) <= 1):.0%}")
    plot_wavefile(m, r, beats_a, OUT / "motion_beats_wavefile.png")

    # ------------------------------------------------------------------ loops
    print("\n== dance loops (120 BPM, one bar = 60 frames from a downbeat), tiled 8x")
    n_db = 0
    loops = sorted((DATA / "dances" / "dance_loops").glob("*.vmd"))
    for f in loops:
        rl = mb.analyze_motion(tiled(load_motion(f)), min_confidence=0.0, name=f.name)
        beat_err = (rl.grid.times * fps + 7.5) % 15 - 7.5
        down = rl.grid.downbeats * fps
        down_err = (down + 30) % 60 - 30
        ok = np.all(np.abs(down_err) <= 1)
        n_db += ok
        print(f"{f.name:22s} tempo {rl.tempo:7.2f}  conf {rl.confidence:.2f}  beat err {np.median(beat_err):+5.1f} fr  "
              f"downbeat at {down[0]:5.1f} fr (mod 60: {down_err[0]:+5.1f}) {'ok' if ok else 'WRONG'}")
    print(f"downbeats on multiples of 60 frames: {n_db}/{len(loops)}")

    # ------------------------------------------------------------------ all dances
    print("\n== all real dances")
    for f in sorted((DATA / "dances").rglob("*.vmd")):
        if f.parent.name == "dance_loops":
            continue
        try:
            rr = mb.analyze_motion(load_motion(f), name=f.name)
            print(f"{f.parent.name + '/' + f.name:60.60s} {rr.tempo:7.2f} BPM  meter {rr.grid.meter}  "
                  f"conf {rr.confidence:.2f}  margin {rr.downbeat_margin:.2f}  bars {rr.grid.n_bars:4d}  "
                  f"dancing {rr.active[0]:6.1f}-{rr.active[1]:6.1f} s")
        except NoBeatError as e:
            print(f"{f.parent.name + '/' + f.name:60.60s} NoBeatError: {e}")
    print("\n== non-dances")
    for f in sorted((DATA / "non_dance").glob("*.vmd")):
        try:
            rr = mb.analyze_motion(load_motion(f), name=f.name)
            print(f"{f.name:40s} grid {rr.tempo:.1f} BPM conf {rr.confidence:.2f}")
        except NoBeatError as e:
            print(f"{f.name:40s} NoBeatError: {e}")
    return 0


def plot_wavefile(m, r, beats_a, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from gpchoreo import motion_beats as mb
    speed, fps = mb.motion_speed(m)
    t = np.arange(speed.size) / fps
    spans = [(12, 20), (40, 48), (70, 78)]
    fig, axes = plt.subplots(len(spans), 1, figsize=(15, 9))
    for ax, (s, e) in zip(axes, spans):
        sel = (t >= s) & (t < e)
        ax.plot(t[sel], speed[sel], "-", lw=1, color="k", label="mean joint speed")
        for x in beats_a[(beats_a >= s) & (beats_a < e)]:
            ax.axvline(x, color="tab:blue", lw=1, alpha=0.6)
        gt = r.grid.times
        for x, n in zip(gt, r.grid.beat_numbers):
            if s <= x < e:
                ax.axvline(x, color="tab:red", lw=2.5 if n == 1 else 1, ls="--")
        ax.set_xlim(s, e)
        ax.set_ylabel("units/s")
    axes[0].set_title("WAVEFILE: speed; blue = audio beats (librosa, +160 frames); red dashed = motion grid "
                      "(thick = downbeat)")
    axes[-1].set_xlabel("motion time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=70)
    plt.close(fig)
    print(f"wrote {path}")


if __name__ == "__main__":
    sys.exit(main())
