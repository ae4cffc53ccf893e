"""Beat grids read from motions alone, checked against what we know.

Makes: README, Figures: the rows "tempo from the motion alone", "beats from the motion alone vs the song" and
"downbeats from the motion alone".

::

    python benchmarks/motion_beats.py

Prints, in one run:
- WAVEFILE (both model fits): the motion's tempo and grid against its song's grids from
  gpchoreo.music.tracking.track_beats and, when the optional extra is installed, madmom's downbeat tracker
  (motion time = audio time + 155/30 s): tempo error %, beat offset, the share of motion downbeats
  within 1/3/5 frames of an audio downbeat, and the audio beat number at each motion downbeat.
- The dance loops (120 BPM, one bar of 60 frames from a downbeat), tiled 8 times: bar phase and
  beat parity right, and how mirror-symmetric each loop is at half a bar.
- Every other real dance: tempo, meter, confidence, downbeat margin, dancing span.
- The two halves of every real dance analysed apart: do they put beat 1 on the same beat?
- The non-dances: the error or the grid.
Writes out/motion_beats_wavefile.png (speed with beats and downbeats) — look at it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import DATA, OUT  # noqa: E402

def tiled(m, reps=8, length=60):
    from gpchoreo.body.motion import Motion
    pos = np.concatenate([np.tile(m.positions[:length], (reps, 1, 1)), m.positions[:1]])
    qua = np.concatenate([np.tile(m.quaternions[:length], (reps, 1, 1)), m.quaternions[:1]])
    return Motion(m.bone_names, pos, qua, m.fps)

def main(argv=None) -> int:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args(argv)  # no options; --help
    from gpchoreo.music import motion_beats as mb
    from gpchoreo.errors import NoBeatError
    from gpchoreo.body.motion import load_motion

    OUT.mkdir(parents=True, exist_ok=True)
    fps = 30.0
    # ------------------------------------------------------------------ wavefile
    from gpchoreo.music.tracking import track_beats
    from gpchoreo.io.audio import load_audio
    song = DATA / "songs" / "wavefile_short.mp3"
    samples, sr = load_audio(song)
    refs = {"gpchoreo.music.tracking.track_beats": track_beats(samples, sr, name=str(song))}
    from gpchoreo.music.beatgrid import read_grid
    refs["madmom's grid in reference_beats/"] = read_grid(DATA / "reference_beats" / "songs__wavefile_short.beats")
    try:
        from gpchoreo.music.madmom_tracker import track_beats_madmom
        refs["madmom (optional extra)"] = track_beats_madmom(samples, sr, name=str(song))
    except Exception as e:  # the optional extra may be missing
        print(f"(madmom reference skipped: {e})")
    shift = 155 / fps  # corpus.toml: the song starts at motion frame 155
    print("== WAVEFILE motion grid vs the audio grids of wavefile_short.mp3 (motion time = audio + 155/30 s)")
    r = None
    for wf in ("wavefile_v2.vmd", "wavefile_lat.vmd"):
        m = load_motion(DATA / "dances" / "wavefile" / wf)
        r = mb.analyze_motion(m, name=wf)
        g = r.grid
        print(f"{wf}: motion tempo {r.tempo:.2f} BPM, confidence {r.confidence:.2f}, downbeat margin "
              f"{r.downbeat_margin:.2f}, dancing {r.active[0]:.1f}-{r.active[1]:.1f} s")
        for ref_name, ref in refs.items():
            at = ref.times + shift
            k = np.arange(at.size)
            line_bpm = 60.0 / np.polyfit(k, at, 1)[0]
            lo, hi = max(r.active[0], at[0]), min(r.active[1], at[-1])
            bt = g.times[(g.times > lo) & (g.times < hi)]
            bd = np.array([(x - at)[np.argmin(np.abs(x - at))] for x in bt]) * fps
            db = g.downbeats[(g.downbeats > lo) & (g.downbeats < hi)]
            adb = ref.downbeats + shift
            dd = np.array([(x - adb)[np.argmin(np.abs(x - adb))] for x in db]) * fps
            nums = ref.beat_numbers[[np.argmin(np.abs(x - at)) for x in db]]
            phase = np.bincount((nums - 1) % ref.meter, minlength=ref.meter)
            print(f"  vs {ref_name}: audio tempo {line_bpm:.2f} BPM (line fit), motion tempo error "
                  f"{100 * (r.tempo / line_bpm - 1):+.2f} %; beats median {np.median(bd):+.1f} fr; downbeats within "
                  f"1/3/5 frames: {np.mean(np.abs(dd) <= 1):.0%}/{np.mean(np.abs(dd) <= 3):.0%}/"
                  f"{np.mean(np.abs(dd) <= 5):.0%}; bar phase = audio beat 1 in {phase[0]}/{phase.sum()} bars "
                  f"(audio beat numbers at the motion downbeats: {phase.tolist()})")
    beats_a = next(iter(refs.values())).times + shift
    plot_wavefile(m, r, beats_a, OUT / "motion_beats_wavefile.png")

    # ------------------------------------------------------------------ loops
    print("\n== dance loops (120 BPM, one bar = 60 frames from a downbeat), tiled 8x")
    n_db = n_par = n_bar = 0
    loops = sorted((DATA / "dances" / "dance_loops").glob("*.vmd"))
    for f in loops:
        rl = mb.analyze_motion(tiled(load_motion(f)), min_confidence=0.0, name=f.name)
        beat_err = (rl.grid.times * fps + 7.5) % 15 - 7.5
        down = rl.grid.downbeats * fps
        down_err = (down + 30) % 60 - 30
        ok = np.all(np.abs(down_err) <= 1)
        n_db += ok
        half_err = (down + 15) % 30 - 15
        n_par += np.all(np.abs(half_err) <= 1)
        bar_ok = np.all(np.abs(down_err) < 7.5)
        n_bar += bar_ok
        print(f"{f.name:22s} tempo {rl.tempo:7.2f}  conf {rl.confidence:.2f}  beat err {np.median(beat_err):+5.1f} fr  "
              f"downbeat at {down[0]:5.1f} fr (mod 60: {down_err[0]:+5.1f}) "
              f"{'ok' if ok else 'on beat 1, off by > 1 frame' if bar_ok else 'WRONG'}"
              f"{'  (onset prior)' if rl.downbeat_from_start else ''}")
    print(f"downbeats within 1 frame of multiples of 60 frames: {n_db}/{len(loops)}; on beat 1 (within half a beat): "
          f"{n_bar}/{len(loops)}; within 1 frame of multiples of 30 (beat 1 or 3, parity right): {n_par}/{len(loops)}")
    print("mirror symmetry (pose at t vs the left/right mirror of the pose at t + 30 frames; 0 = beats 1 and 3 are "
          "mirror images, so no motion cue can tell them apart):")
    for f in loops:
        print(f"  {f.name:22s} {mirror_residual(load_motion(f)):.2f}")

    # ------------------------------------------------------------------ all dances
    print("\n== all real dances")
    for f in sorted((DATA / "dances").rglob("*.vmd")):
        if f.parent.name == "dance_loops":
            continue
        try:
            rr = mb.analyze_motion(load_motion(f), name=f.name)
            print(f"{f.parent.name + '/' + f.name:60.60s} {rr.tempo:7.2f} BPM  meter {rr.grid.meter}  "
                  f"conf {rr.confidence:.2f}  margin {rr.downbeat_margin:.2f}  bars {rr.grid.n_bars:4d}  "
                  f"dancing {rr.active[0]:6.1f}-{rr.active[1]:6.1f} s{'  downbeat: onset prior' if rr.downbeat_from_start else ''}")
        except NoBeatError as e:
            print(f"{f.parent.name + '/' + f.name:60.60s} NoBeatError: {e}")
    print("\n== the two halves of each real dance: same bar phase? (each half analysed alone at the dance's tempo;"
          " its downbeats read as beat numbers of the whole dance's grid)")
    n_agree = n_dances = 0
    for f in sorted((DATA / "dances").rglob("*.vmd")):
        if f.parent.name == "dance_loops":
            continue
        n_dances += 1
        ok, what = halves_agree(load_motion(f), f.name)
        n_agree += ok
        print(f"  {f.parent.name + '/' + f.name:60.60s} {'agree' if ok else 'DIFFER'}  {what}")
    print(f"halves agree on the bar phase: {n_agree} of {n_dances} dances")
    print("\n== non-dances")
    for f in sorted((DATA / "non_dance").glob("*.vmd")):
        try:
            rr = mb.analyze_motion(load_motion(f), name=f.name)
            print(f"{f.name:40s} grid {rr.tempo:.1f} BPM conf {rr.confidence:.2f}")
        except NoBeatError as e:
            print(f"{f.name:40s} NoBeatError: {e}")
    return 0

def halves_agree(m, name):
    """Whether the first and second half of a dance, each analysed alone, put beat 1 on the same beat.

    Both halves are analysed at the whole dance's tempo; each half's downbeats inside its span are
    read as beat numbers of the whole dance's grid, and the most common number is that half's bar
    phase. Returns (agree, description).
    """
    from gpchoreo.music import motion_beats as mb
    from gpchoreo.errors import NoBeatError
    r = mb.analyze_motion(m, name=name)
    a, b = r.active
    mid = 0.5 * (a + b)
    phases = []
    for s, e in ((a, mid), (mid, b)):
        try:
            rh = mb.analyze_motion(m, bpm=r.tempo, start=s, end=e, name=name)
        except NoBeatError as err:
            return False, f"half {s:.0f}-{e:.0f} s: {err}"
        db = rh.grid.downbeats[(rh.grid.downbeats >= s) & (rh.grid.downbeats < e)]
        nums = r.grid.beat_numbers[[int(np.argmin(np.abs(r.grid.times - x))) for x in db]]
        phases.append(f"{int(np.bincount(nums).argmax())}{' (onset prior)' if rh.downbeat_from_start else ''}")
    return phases[0][0] == phases[1][0], f"beat 1 of each half = beat {phases[0]} / {phases[1]} of the whole grid"

def mirror_residual(m, half=30):
    """Mean distance between body poses (relative to the centre) at t and mirrored at t + half,
    over the mean distance between poses at t and t + half unmirrored (both over one bar)."""
    from gpchoreo.music import motion_beats as mb
    from gpchoreo.body.skeleton import standard_skeleton
    sk = standard_skeleton()
    names = [j for j in mb.BODY_JOINTS if j in sk.names]
    p = mb.world_joints(m)
    rel = p - p[:, :1]
    swap = [names.index(n.replace("左", "#").replace("右", "左").replace("#", "右")) for n in names]
    mir = rel[:, swap] * np.array([-1.0, 1.0, 1.0])
    t = np.arange(2 * half)
    a, b, c = rel[t], mir[(t + half) % (2 * half)], rel[(t + half) % (2 * half)]
    return float(np.linalg.norm(a - b, axis=2).mean() / max(np.linalg.norm(a - c, axis=2).mean(), 1e-9))

def plot_wavefile(m, r, beats_a, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from gpchoreo.music import motion_beats as mb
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
    axes[0].set_title("WAVEFILE: speed; blue = audio beats (+155 frames); red dashed = motion grid "
                      "(thick = downbeat)")
    axes[-1].set_xlabel("motion time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=70)
    plt.close(fig)
    print(f"wrote {path}")

if __name__ == "__main__":
    sys.exit(main())
