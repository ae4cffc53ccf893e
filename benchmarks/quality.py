"""Leave one dance out: four systems on five songs, one table of dance-quality metrics.

Makes: README, the table "Quality (leave one dance out)" and its per-song lag and BAS table; the Variety table's
quality-table figures (pose / kinetic variety, energy, feet).

::

    python benchmarks/quality.py --seeds 0,1,2,3,4,5   # README: 83 s with the style cached in out/

Trains a style on every shared dance except WAVEFILE (cached in the git-ignored ``out/``; pass
``--retrain`` to rebuild it), then for ../shared/data/songs/wavefile_short.mp3 and the four
ballroom songs generates a dance with each system of :mod:`gpchoreo.measure.baselines`:

- ``real``: the real WAVEFILE dance for its own song (audio_start_frame 155; wavefile only),
- ``random_bars``: random real training bars pasted onto the song's bars (no GP, no blending),
- ``paper``: the paper as written (centroids, 4th-beat blend, connectivity only),
- ``one-per-clus``: ``synthesize`` with one sharp representative per cluster (the defaults before issue 11),
- ``gpchoreo``: ``synthesize`` with its defaults (a member per bar),

and evaluates each with :func:`gpchoreo.measure.evaluate.evaluate_motion` (standard skeleton, Fréchet
distance against the training corpus' real bars). Prints one table: per song, and the mean
over songs (the mean of ``real`` is over wavefile only).

"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import DATA, OUT, WAVEFILE_SONG, WAVEFILE_START, manifest  # noqa: E402  (dance.py reads them here too)
from _common import cached_style as _cached_style  # noqa: E402

HELD_OUT = "wavefile"
STYLE_CACHE = OUT / "style_no_wavefile.npz"
REF_CACHE = OUT / "ref_features_no_wavefile.npz"
BALLROOM = ["C_2", "R_2", "T_5", "W_1"]

def training_entries():
    """Every corpus entry except the held-out dance."""
    return [e for e in manifest() if e.dance_id != HELD_OUT]

def held_out_entries():
    return [e for e in manifest() if e.dance_id == HELD_OUT]

def cached_style(retrain: bool = False):
    """The leave-WAVEFILE-out style, trained once and cached in out/."""
    return _cached_style(STYLE_CACHE, training_entries(), retrain=retrain,
                         label=f"the style without {HELD_OUT}")

def cached_reference():
    """Kinetic bar features of the training dances' real bars (standard skeleton), cached in out/."""
    from gpchoreo.commands.evaluate import reference_features

    if REF_CACHE.is_file():
        with np.load(REF_CACHE, allow_pickle=False) as z:
            return z["features"]
    t0 = time.perf_counter()
    feats = reference_features(training_entries())
    OUT.mkdir(exist_ok=True)
    np.savez(REF_CACHE, features=feats)
    print(f"reference: {len(feats)} real bars in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return feats

def songs(names):
    out = []
    for n in names:
        if n == "wavefile":
            out.append(("wavefile", WAVEFILE_SONG))
        else:
            out.append((n, DATA / "ballroom_songs" / n / "audio.mp3"))
    return out

#: Columns of the table (see gpchoreo.measure.evaluate.METRICS for their meaning).
COLUMNS = ["beat_lag", "beat_align", "beat_align_at_lag", "beat_align_fact", "accel_ratio_p99", "jerk_ratio_p99",
           "foot_below_floor", "foot_slide_mean", "pfc", "energy", "diversity", "fid_k", "distinct_clusters",
           "near_copy_share", "pose_variety", "kinetic_variety"]
SHORT = {"beat_lag": "lag", "beat_align_at_lag": "BAS@lag", "beat_align": "BAS", "beat_align_fact": "BAS-F",
         "accel_ratio_p99": "acc j/i", "jerk_ratio_p99": "jerk j/i",
         "foot_below_floor": "below", "foot_slide_mean": "slide", "pfc": "PFC", "energy": "energy",
         "diversity": "div", "fid_k": "FID_k", "distinct_clusters": "clus",
         "near_copy_share": "copies", "pose_variety": "pose var", "kinetic_variety": "kin var"}
SYSTEM_ROWS = ["real", "random-bars", "paper", "one-per-clus", "gpchoreo"]

def evaluate_all(style, ref, song_list, seeds):
    from gpchoreo.measure import baselines as B
    from gpchoreo.music.tracking import track_beats
    from gpchoreo.measure.evaluate import evaluate_motion
    from gpchoreo.io.audio import load_audio

    bars = B.corpus_bars_of(training_entries(), style.encoder())
    rows = {}
    for name, path in song_list:
        samples, sr = load_audio(path)
        duration = len(samples) / sr
        grid = track_beats(samples, sr, name=str(path))
        print(f"{name}: {duration:.1f} s, {grid.tempo:.1f} BPM, {grid.meter}/4, {grid.n_bars} bars", file=sys.stderr)
        asf = WAVEFILE_START if name == "wavefile" else 0
        if name == "wavefile":
            real = B.real_dance(held_out_entries()[0].motion)
            rows[(name, "real")] = evaluate_motion(real, grid, asf, duration=duration, reference_features=ref)
        for system in SYSTEM_ROWS[1:]:
            per_seed = []
            for seed in seeds:
                if system == "one-per-clus":   # the defaults before issue 11: one sharp curve per cluster
                    from gpchoreo.make.options import DanceOptions
                    from gpchoreo.make.synth import synthesize
                    motion, labels = synthesize(style, grid, duration, DanceOptions(
                        seed=seed, audio_start_frame=asf, render="sharp", amplitude=0.0))
                else:
                    motion, labels = B.generate(system, grid, duration, seed=seed, style=style, corpus=bars,
                                                audio_start_frame=asf)
                per_seed.append(evaluate_motion(motion, grid, asf, duration=duration, clusters=labels,
                                                reference_features=ref))
            rows[(name, system)] = {k: float(np.mean([r[k] for r in per_seed])) for k in per_seed[0]}
    return rows

def table(rows, song_names) -> str:
    head = f"{'song':<9} {'system':<12}" + "".join(f"{SHORT[c]:>9}" for c in COLUMNS)
    lines = [head, "-" * len(head)]

    def line(song, system, r):
        cells = []
        for c in COLUMNS:
            v = r.get(c)
            cells.append(f"{'-':>9}" if v is None else f"{v:>9.3f}" if abs(v) < 10 else f"{v:>9.1f}")
        return f"{song:<9} {system:<12}" + "".join(cells)

    for s in song_names:
        for system in SYSTEM_ROWS:
            if (s, system) in rows:
                lines.append(line(s, system, rows[(s, system)]))
        lines.append("")
    for system in SYSTEM_ROWS:
        rs = [rows[(s, system)] for s in song_names if (s, system) in rows]
        if rs:
            mean = {c: float(np.mean([r[c] for r in rs])) for c in COLUMNS if all(c in r for r in rs)}
            lines.append(line(f"mean({len(rs)})", system, mean))
    return "\n".join(lines)

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--retrain", action="store_true", help="retrain the cached style and reference bars")
    ap.add_argument("--songs", default=",".join(["wavefile"] + BALLROOM))
    ap.add_argument("--seeds", default="0,1,2", help="seeds averaged for the generating systems")
    ap.add_argument("--json", metavar="FILE", help="also write the rows as JSON")
    args = ap.parse_args(argv)
    if args.retrain and REF_CACHE.is_file():
        REF_CACHE.unlink()
    t0 = time.perf_counter()
    style = cached_style(args.retrain)
    ref = cached_reference()
    names = [s for s in args.songs.split(",") if s]
    seeds = [int(s) for s in args.seeds.split(",")]
    rows = evaluate_all(style, ref, songs(names), seeds)
    print(f"leave-one-out: style trained without '{HELD_OUT}' ({style.n_clusters} clusters, "
          f"{int(style.metadata.get('n_bars', 0))} bars); FID_k against {len(ref)} real training bars; "
          f"generating systems averaged over seeds {seeds}")
    print("lag: frames the dance's pauses are off the beats (< 0 = early; mean over songs of the per-song "
          "mean over seeds); BAS@lag: BAS with the beats shifted by the lag;")
    print("BAS/BAS-F: Beat Align Score (Bailando / FACT), higher better; acc/jerk j/i: p99 at bar joins / "
          "inside bars, 1 = seamless;\nbelow: share of frames with a foot under the floor; slide: planted-foot "
          "speed, units/s; PFC (EDGE, adapted), lower better;\nenergy: mean joint speed, units/s (closer to real "
          "is better); div: bar feature diversity; FID_k: lower = closer to real bars; clus: distinct clusters;\n"
          "copies: share of bars within 0.3 units RMS of another bar; pose var / kin var: mean distance between bars' "
          "joint trajectories (units) / per-joint mean speeds (units/s)")
    print(table(rows, names))
    print(f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    if args.json:
        OUT.mkdir(exist_ok=True)
        with open(args.json, "w") as f:
            json.dump({f"{k[0]}/{k[1]}": v for k, v in rows.items()}, f, indent=1)
    return 0

if __name__ == "__main__":
    sys.exit(main())
