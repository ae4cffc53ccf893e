"""Figures of `gpchoreo dance` (issue 5), in one run.

Makes: README, Figures: the rows "4-minute song end to end", "wavefile (style without WAVEFILE), seed 0: accel p99
joins / inside", "... feet below floor", "... motion energy, seeds 0-2" and "... distinct clusters used".

::

    python benchmarks/dance.py
    python benchmarks/dance.py --face [--no-synthetic]    # the face's figures only (benchmarks/_face.py)

1. A 4-minute song end to end (decode + beats + synthesis + write), target < 15 s; the synthesis
   step alone, target < 2 s; peak memory (ru_maxrss). The song is real music: WAVEFILE's song,
   the T_5 and C_2 ballroom songs concatenated into a temporary 44.1 kHz wav, cut at 240 s.
2. On wavefile_short.mp3 with the style trained without the WAVEFILE dance (cached by
   benchmarks/quality.py in out/): joint acceleration p99 at bar joins vs inside bars, feet below
   the floor / sliding while planted, motion energy — each against the real WAVEFILE dance — and
   the distinct clusters used.
3. Members (default) vs sharp / medoid / centroid rendering: motion energy of each against the real dances'.

With ``--face``: the README's table "the face, measured" (section "The face") instead, from benchmarks/_face.py:
the lip sync against WAVEFILE's real track (tuned and held-out halves) and against espeak-ng mixes with a known
vocal timeline, blinks, vowels, and the face's cost on a 4-minute song.

"""

from __future__ import annotations

import argparse
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import quality as Q  # noqa: E402  (shares the cached leave-one-out style)

SR = 44100
MINUTES = 4.0
SLIDE_SPEED = 2.0  # units/s (~16 cm/s): a planted foot moving faster than this slides

def four_minute_song(path: Path) -> float:
    import soundfile as sf

    from gpchoreo.io.audio import load_audio

    parts = []
    for p in (Q.WAVEFILE_SONG, Q.DATA / "ballroom_songs/T_5/audio.mp3", Q.DATA / "ballroom_songs/C_2/audio.mp3"):
        y, _ = load_audio(p, sr=SR)
        parts.append(y)
    y = np.concatenate(parts)[: int(MINUTES * 60 * SR)]
    sf.write(path, y, SR)
    return len(y) / SR

def end_to_end(style_path: Path, song: Path, out: Path) -> dict:
    from gpchoreo.music.tracking import track_beats
    from gpchoreo.io.audio import load_audio
    from gpchoreo.io.vmd import write_vmd
    from gpchoreo.body.export import dance_to_vmd
    from gpchoreo.learn.style import load_style
    from gpchoreo.make.options import DanceOptions
    from gpchoreo.make.synth import synthesize

    t = {}
    t0 = time.perf_counter()
    style = load_style(style_path)
    t["load style"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    samples, sr = load_audio(song)
    t["decode"] = time.perf_counter() - t1
    t1 = time.perf_counter()
    grid = track_beats(samples, sr, name=str(song))
    t["beats"] = time.perf_counter() - t1
    t1 = time.perf_counter()
    motion, clusters = synthesize(style, grid, len(samples) / sr, DanceOptions(seed=0))
    t["synthesis"] = time.perf_counter() - t1
    t1 = time.perf_counter()
    write_vmd(dance_to_vmd(motion, "gpchoreo"), out)
    t["write"] = time.perf_counter() - t1
    t["total"] = time.perf_counter() - t0
    t["_bars"] = grid.n_bars
    t["_frames"] = motion.n_frames
    return t

def slide_share(motion) -> tuple[float, float]:
    """Share of frames with a foot below the floor, share of planted foot samples that slide."""
    from gpchoreo.measure.evaluate import FEET, world_positions
    from gpchoreo.body.skeleton import standard_skeleton

    sk = standard_skeleton()
    pos, names, _ = world_positions(motion, sk)
    idx = [names.index(n) for foot in FEET for n in foot]
    h = np.array([sk.rest_positions[sk.index(names[i]), 1] for i in idx])
    rel = pos[:, idx, 1] - h
    vel = np.gradient(pos[:, idx], axis=0) * motion.fps
    planted = (np.abs(rel) < 0.5) & (np.abs(vel[..., 1]) < 2.0)
    hs = np.linalg.norm(vel[..., [0, 2]], axis=-1)
    below = float((rel < -0.1).any(axis=1).mean())
    return below, float((planted & (hs > SLIDE_SPEED)).sum() / max(planted.sum(), 1))

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--retrain", action="store_true", help="retrain the cached leave-one-out style")
    ap.add_argument("--face", action="store_true", help="the face's figures only (benchmarks/_face.py)")
    ap.add_argument("--no-synthetic", action="store_true", help="with --face: skip the espeak-ng mixes")
    args = ap.parse_args(argv)
    if args.face:
        import _face
        return _face.run(synthetic_mixes=not args.no_synthetic)
    Q.cached_style(args.retrain)
    style_path = Q.STYLE_CACHE

    # ---- 1. timing
    with tempfile.TemporaryDirectory() as tmp:
        song = Path(tmp) / "four_minutes.wav"
        dur = four_minute_song(song)
        t = end_to_end(style_path, song, Path(tmp) / "dance.vmd")
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"1. a {dur / 60:.1f}-minute song ({t['_bars']} bars, {t['_frames']} frames), end to end:")
    print(f"   total {t['total']:.2f} s (target < 15 s) = load style {t['load style']:.2f} + decode {t['decode']:.2f}"
          f" + beats {t['beats']:.2f} + synthesis {t['synthesis']:.2f} (target < 2 s) + write {t['write']:.2f}")
    print(f"   peak memory (ru_maxrss, whole process incl. making the test song): {peak_mb:.0f} MB")

    # ---- 2. WAVEFILE, leave one out
    from gpchoreo.measure.baselines import real_dance
    from gpchoreo.music.tracking import track_beats
    from gpchoreo.measure.evaluate import evaluate_motion
    from gpchoreo.io.audio import load_audio
    from gpchoreo.learn.style import load_style
    from gpchoreo.make.options import DanceOptions
    from gpchoreo.make.synth import synthesize

    style = load_style(style_path)
    samples, sr = load_audio(Q.WAVEFILE_SONG)
    duration = len(samples) / sr
    grid = track_beats(samples, sr)
    asf = Q.WAVEFILE_START
    real = real_dance(Q.held_out_entries()[0].motion)
    r_real = evaluate_motion(real, grid, asf, duration=duration)
    b_real, s_real = slide_share(real.frames(asf, real.n_frames))
    rows = {"real WAVEFILE": (r_real, b_real, s_real)}
    energy = {"members": [], "sharp": [], "medoid": [], "centroid": []}
    for render in energy:
        for seed in (0, 1, 2):
            m, clusters = synthesize(style, grid, duration, DanceOptions(seed=seed, render=render, audio_start_frame=asf))
            r = evaluate_motion(m, grid, asf, duration=duration, clusters=clusters)
            energy[render].append(r["energy"])
            if render == "members" and seed == 0:
                b, s = slide_share(m.frames(asf, m.n_frames))
                rows["gpchoreo (seed 0)"] = (r, b, s)
    print(f"\n2. wavefile_short.mp3 ({grid.n_bars} bars), style trained without the WAVEFILE dance "
          f"({style.n_clusters} clusters); the real dance with audio_start_frame {asf}:")
    print(f"   {'':<18}{'acc p99 join':>13}{'inside':>9}{'ratio':>7}{'below floor':>13}{'planted slides':>16}"
          f"{'energy':>8}{'clusters':>10}{'lag':>6}{'BAS':>7}")
    for name, (r, b, s) in rows.items():
        print(f"   {name:<18}{r['accel_join_p99']:>13.0f}{r['accel_inside_p99']:>9.0f}{r['accel_ratio_p99']:>7.2f}"
              f"{b:>13.3f}{s:>16.3f}{r['energy']:>8.2f}{r.get('distinct_clusters', '-'):>10}"
              f"{r['beat_lag']:>+6d}{r['beat_align']:>7.3f}")
    print(f"   (below floor: share of frames with an ankle/toe > 0.1 unit under its standing height; planted slides:"
          f" share of planted foot samples moving > {SLIDE_SPEED} units/s horizontally)")

    # ---- 3. medoid vs centroid energy
    ref = Q.cached_reference()
    real_train = float(ref[:, -2].mean())  # per-bar mean joint speed of the training dances' bars
    print("\n3. motion energy (mean joint speed, units/s) on wavefile_short.mp3, seeds 0-2:")
    print(f"   real WAVEFILE dance {r_real['energy']:.2f}; real training dances (mean over {len(ref)} bars) "
          f"{real_train:.2f}")
    for render, e in energy.items():
        print(f"   render={render:<9} {np.mean(e):.2f} ({np.mean(e) / r_real['energy']:.0%} of WAVEFILE, "
              f"{np.mean(e) / real_train:.0%} of the training dances)")
    return 0

if __name__ == "__main__":
    sys.exit(main())
