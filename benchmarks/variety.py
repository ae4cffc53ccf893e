"""A dancer's variety, leave one dance out: near copies, pose / kinetic variety, energy, joins.

Makes: README, the table "Variety (leave one dance out)" and the Figures row "near-copy bars, built-in corpus";
docs/variety.md's tables.

::

    python benchmarks/variety.py --songs --systems moves,exact,off
    python benchmarks/variety.py --real
    python benchmarks/variety.py --builtin --dances wavefile,glass_bead,rough,roly_poly,tricolor,suki_yuki_maji_magic,tokino_kakera --systems before,members
    python benchmarks/variety.py --small --systems before,members,members+mirror

For every held-out dance D, a style is trained on every shared dance except D (cached in the
git-ignored ``out/``), and dances are generated on D's own bar grid (WAVEFILE: its song's reference
grid, ``reference_beats/songs__wavefile_short.beats``, audio_start_frame 155; the others: the grid
``gpchoreo train`` finds for them, in motion time). Each generated dance is compared with D itself on
the same grid, so every figure has a real dance at the same tempo beside it, and no figure is measured
on a dance its style was trained on.

Systems (``--systems``):

- ``before``: the defaults before issue 11: a style without mirrored bars, one sharp representative
  per cluster (``render="sharp"``);
- ``sharp+mirror``: mirrored bars, sharp representatives;
- ``members``: the member level (the new defaults; training without mirrored bars);
- ``members+mirror``: the member level with mirrored bars (``gpchoreo train --mirror``).

Dances are split: ``TUNE`` were used to choose the member weights, ``HELD_OUT`` were not; the
summary is given for each split separately, with the number of dances that miss each target.

``--builtin``: the styles are trained on the built-in style's corpus (the derivatives_ok dances, five
dances) instead of all fifteen, as a new user's default style is.

``--small``: styles trained on ONE dance (each of ``SMALL``), dancing WAVEFILE's song on its reference
grid, against the real WAVEFILE dance.

``--amplitude A --max-gain G``: the tempo amplitude rule measured (``DanceOptions.amplitude`` /
``max_gain``: a member learned at tempo T plays ``(T / song tempo) ** A`` bigger, within [1/G, G]).

``--energy X``: ``DanceOptions.energy`` (the dance moves X times as much as its style's typical dancer;
``off``: no energy normalisation, the default).

``--real``: only the real dances: every shared dance on its own grid (its song's where it has one),
copies and variety, the figures a generated dance is held to.

``--songs``: the whole ``gpchoreo dance`` path, music-structure repeats included
(:func:`gpchoreo.make.pipeline.dance_song`), on songs with a reference grid (``reference_beats/``):
WAVEFILE's song (style: the built-in corpus without WAVEFILE, compared with the real dance) and the
ballroom songs (style: the whole built-in corpus; no real dance exists for them). Systems are the
``--structure`` modes: ``moves`` (default), ``exact``, ``off``.

"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import DATA, OUT, WAVEFILE_BEATS, WAVEFILE_SONG, WAVEFILE_START, manifest  # noqa: E402
from _common import cached_style as _cached_style  # noqa: E402

TUNE = ["galaxias", "magic_of_xyz", "kimiiro", "kiss_me_aishiteru"]
HELD_OUT = ["wavefile", "glass_bead", "rough", "roly_poly", "tricolor", "suki_yuki_maji_magic", "tokino_kakera"]
#: One-dance styles for --small: (dance id, motion file name); the first is the tuning case.
SMALL = [("kiss_me_aishiteru", "kiss_me_aishiteru_modified_L.vmd"), ("tricolor", None), ("glass_bead", None),
         ("roly_poly", None)]
SYSTEMS = {"before": (False, "sharp"), "sharp+mirror": (True, "sharp"),
           "members": (False, "members"), "members+mirror": (True, "members")}
KEYS = ["near_copy_share", "pose_variety", "kinetic_variety", "energy", "accel_ratio_p99"]
SHORT = {"near_copy_share": "copies", "pose_variety": "pose var", "kinetic_variety": "kin var",
         "energy": "energy", "accel_ratio_p99": "acc j/i"}

def entries():
    return manifest()

def cached_style(name: str, train_entries, mirror: bool):
    path = OUT / f"variety_{name}_{'mirror' if mirror else 'plain'}.npz"
    return _cached_style(path, train_entries, mirror=mirror)

def target(dance_id: str):
    """(real motion, grid, audio_start_frame, duration) of a held-out dance."""
    from gpchoreo.body.motion import load_motion
    from gpchoreo.music.beatgrid import read_grid
    from gpchoreo.learn.training import grid_for_entry

    e = next(e for e in entries() if e.dance_id == dance_id)
    motion = load_motion(e.motion)
    if dance_id == "wavefile":
        from gpchoreo.io.audio import load_audio
        samples, sr = load_audio(WAVEFILE_SONG)
        return motion, read_grid(WAVEFILE_BEATS), WAVEFILE_START, len(samples) / sr
    grid, _ = grid_for_entry(e, motion)
    return motion, grid, 0, motion.duration

def measure(motion, grid, asf, duration) -> dict:
    from gpchoreo.measure.evaluate import evaluate_motion
    r = evaluate_motion(motion, grid, asf, duration=duration)
    return {k: r[k] for k in KEYS} | {"tempo": float(grid.tempo)}

#: DanceOptions that every generated dance gets (set from --amplitude / --max-gain).
EXTRA: dict = {}

def run_system(style, system, grid, asf, duration, seeds, **kw) -> dict:
    from gpchoreo.make.options import DanceOptions
    from gpchoreo.make.synth import synthesize
    rows = []
    for seed in seeds:
        motion, _ = synthesize(style, grid, duration, DanceOptions(seed=seed, render=SYSTEMS[system][1],
                                                                   audio_start_frame=asf, **EXTRA, **kw))
        rows.append(measure(motion, grid, asf, duration))
    return {k: float(np.mean([r[k] for r in rows])) for k in rows[0]}

def fmt_row(label, r, real=None) -> str:
    cells = []
    for k in KEYS:
        v = r[k]
        if real is not None and k in ("pose_variety", "kinetic_variety", "energy"):
            cells.append(f"{v:7.3f} ({v / real[k]:4.2f}x)")
        else:
            cells.append(f"{v:16.3f}")
    return f"{label:<34}" + "".join(f"{c:>17}" for c in cells)

def header() -> str:
    return f"{'dance / system':<34}" + "".join(f"{SHORT[k]:>17}" for k in KEYS)

def leave_one_out(dances, systems, seeds, builtin: bool = False) -> dict:
    all_entries = entries()
    if builtin:   # the built-in style's corpus: the dances whose terms allow derived data
        all_entries = [e for e in all_entries if e.derivatives_ok]
    pool = "builtin" if builtin else "all"
    results = {}
    print(f"styles trained on {'the built-in style corpus (derivatives_ok)' if builtin else 'every shared dance'}"
          " except the dance danced")
    print(header())
    for d in dances:
        motion, grid, asf, duration = target(d)
        real = measure(motion, grid, asf, duration)
        print(fmt_row(f"{d} real ({real['tempo']:.0f} BPM)", real))
        train = [e for e in all_entries if e.dance_id != d]
        for system in systems:
            style = cached_style(f"{pool}_no_{d}", train, SYSTEMS[system][0])
            r = run_system(style, system, grid, asf, duration, seeds)
            results[(d, system)] = (r, real)
            print(fmt_row(f"  {system}", r, real))
        sys.stdout.flush()
    return results

def summary(results, dances, systems, split: str) -> None:
    ds = [d for d in dances if any((d, s) in results for s in systems)]
    if not ds:
        return
    print(f"\n{split} ({len(ds)} dances: {', '.join(ds)}): mean, and dances missing each target")
    for s in systems:
        rs = [results[(d, s)] for d in ds if (d, s) in results]
        copies = np.mean([r["near_copy_share"] for r, _ in rs])
        pose = np.mean([r["pose_variety"] / real["pose_variety"] for r, real in rs])
        kin = np.mean([r["kinetic_variety"] / real["kinetic_variety"] for r, real in rs])
        en = [r["energy"] / real["energy"] for r, real in rs]
        acc = np.mean([r["accel_ratio_p99"] for r, _ in rs])
        miss_c = sum(r["near_copy_share"] > 0.30 for r, _ in rs)
        miss_p = sum(r["pose_variety"] < 0.8 * real["pose_variety"] for r, real in rs)
        miss_k = sum(r["kinetic_variety"] < 0.8 * real["kinetic_variety"] for r, real in rs)
        miss_e = sum(not 0.8 <= e <= 1.2 for e in en)
        print(f"  {s:<18} copies {copies:5.1%} (>30 %: {miss_c})  pose {pose:4.2f}x (<0.8: {miss_p})  "
              f"kinetic {kin:4.2f}x (<0.8: {miss_k})  energy {np.mean(en):4.2f}x (outside 0.8-1.2: {miss_e})  "
              f"acc j/i {acc:4.2f}")

def small_corpora(systems, seeds) -> None:
    from gpchoreo.music.beatgrid import read_grid
    from gpchoreo.io.audio import load_audio

    all_entries = entries()
    samples, sr = load_audio(WAVEFILE_SONG)
    duration = len(samples) / sr
    grid = read_grid(WAVEFILE_BEATS)
    real_motion, _, asf, _ = target("wavefile")
    real = measure(real_motion, grid, asf, duration)
    print("\nstyles from ONE dance, dancing WAVEFILE's song (reference grid), against the real WAVEFILE dance")
    print(header())
    print(fmt_row("wavefile real", real))
    for dance_id, motion_name in SMALL:
        one = [e for e in all_entries if e.dance_id == dance_id and (motion_name is None or e.motion.name == motion_name)]
        one = one[:1]
        tag = "tuned on" if dance_id in TUNE else "held out"
        for system in systems:
            style = cached_style(f"only_{dance_id}", one, SYSTEMS[system][0])
            r = run_system(style, system, grid, asf, duration, seeds)
            print(fmt_row(f"  {dance_id} ({tag}, K={style.n_clusters}) {system}", r, real))
        sys.stdout.flush()

def real_dances() -> None:
    """Copies and variety of every shared real dance (first motion of each), on its own grid."""
    from gpchoreo.body.motion import load_motion
    from gpchoreo.errors import ParameterError
    from gpchoreo.learn.training import grid_for_entry

    print("real dances, each on its own grid (the song's when the corpus has it, else the motion's)")
    print(header())
    rows = []
    seen = set()
    for e in entries():
        if e.dance_id in seen:
            continue
        seen.add(e.dance_id)
        motion = load_motion(e.motion)
        grid, _ = grid_for_entry(e, motion)        # motion time already
        try:
            r = measure(motion, grid, 0, None)
        except ParameterError as exc:              # a loop of one bar has no bar to copy
            print(f"{e.dance_id}: left out ({exc})")
            continue
        rows.append(r)
        print(fmt_row(f"{e.dance_id} ({r['tempo']:.0f} BPM)", r))
        sys.stdout.flush()
    c = np.array([r["near_copy_share"] for r in rows])
    print(f"\n{len(rows)} real dances: near copies mean {c.mean():.1%}, max {c.max():.1%}, "
          f"{int(np.sum(c > 0))} with any, {int(np.sum(c > 0.3))} above 30 %")
    band_shares(np.array([r["energy"] for r in rows]))

def band_shares(real: np.ndarray, lo: float = 0.8, hi: float = 1.2) -> None:
    """Print which generated energy E falls within lo..hi x of the most real dancers' energies.

    For a hidden dance drawn from the same dancers, that share is the chance that E is in the band.
    """
    grid = np.round(np.arange(3.0, 12.0001, 0.05), 2)
    share = np.array([np.mean((e >= lo * real) & (e <= hi * real)) for e in grid])
    best = grid[share >= share.max() - 1e-12]
    print(f"energy E within {lo}-{hi} x of a real dancer's: best {share.max():.0%} of the {len(real)} dances "
          f"for E in {best.min():.2f}..{best.max():.2f} units/s (real median {np.median(real):.2f})")
    print("  " + ", ".join(f"E {e:.1f}: {s:.0%}" for e, s in zip(grid, share) if abs(e * 2 - round(e * 2)) < 1e-9))

#: Songs with a reference grid for --songs: (name, audio, beat file).
def reference_songs():
    ref = DATA / "reference_beats"
    out = [("wavefile", WAVEFILE_SONG, WAVEFILE_BEATS)]
    out += [(p.parent.name, p, ref / f"ballroom_songs__{p.parent.name}__audio.beats")
            for p in sorted((DATA / "ballroom_songs").glob("*/audio.mp3"))]
    out += [(p.stem.replace("ballroom_", ""), p, ref / f"songs_more__{p.stem}.beats")
            for p in sorted((DATA / "songs_more").glob("ballroom_*.mp3"))]
    return [s for s in out if s[2].is_file()]

def songs_with_structure(modes, seeds, names=None) -> None:
    """``gpchoreo dance`` with each --structure mode on the reference-grid songs: copies and variety."""
    from gpchoreo.io.audio import load_audio
    from gpchoreo.make.options import DanceOptions
    from gpchoreo.make.pipeline import dance_song
    from gpchoreo.music.beatgrid import read_grid

    builtin = [e for e in entries() if e.derivatives_ok]
    print("gpchoreo dance (music structure on) with the song's reference grid; style: the built-in corpus "
          "(without WAVEFILE for its song)")
    print(header() + f"{'repeats':>10}")
    per_mode = {m: [] for m in modes}
    for name, audio, beats in reference_songs():
        if names and name not in names:
            continue
        samples, sr = load_audio(audio)
        grid = read_grid(beats)
        asf = WAVEFILE_START if name == "wavefile" else 0
        if name == "wavefile":
            style = cached_style("builtin_no_wavefile", [e for e in builtin if e.dance_id != "wavefile"], False)
            real_motion, _, _, _ = target("wavefile")
            real = measure(real_motion, grid, asf, len(samples) / sr)
            print(fmt_row(f"{name} real ({real['tempo']:.0f} BPM)", real))
        else:
            style, real = cached_style("builtin_all", builtin, False), None
            print(f"{name} ({grid.tempo:.0f} BPM, {grid.meter}/4, {grid.n_bars} bars)")
        for mode in modes:
            rows = []
            for seed in seeds:
                d = dance_song(samples, sr, style, grid, DanceOptions(seed=seed, audio_start_frame=asf,
                                                                      structure=mode, **EXTRA))
                rows.append(measure(d.motion, d.grid, asf, d.song_duration))
            r = {k: float(np.mean([x[k] for x in rows])) for k in rows[0]}
            per_mode[mode].append(r["near_copy_share"])
            print(fmt_row(f"  structure {mode}", r, real) + f"{len(d.repeats):>5}/{d.grid.n_bars}")
        sys.stdout.flush()
    for mode, c in per_mode.items():
        c = np.array(c)
        if c.size:
            print(f"structure {mode}: near copies mean {c.mean():.1%}, max {c.max():.1%}, "
                  f"songs above 30 %: {int(np.sum(c > 0.3))} of {c.size}")

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dances", default=",".join(TUNE + HELD_OUT))
    ap.add_argument("--systems", default=",".join(SYSTEMS))
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--small", action="store_true", help="only the one-dance styles")
    ap.add_argument("--builtin", action="store_true",
                    help="train on the built-in style's corpus (derivatives_ok dances) instead of every dance")
    ap.add_argument("--amplitude", type=float, help="DanceOptions.amplitude (default: the package's)")
    ap.add_argument("--max-gain", type=float, help="DanceOptions.max_gain (default: the package's)")
    ap.add_argument("--join-scale", type=float, help="DanceOptions.join_scale (default: the package's)")
    ap.add_argument("--energy", help="DanceOptions.energy: a factor, or 'off' for no energy normalisation "
                                     "(default: the package's)")
    ap.add_argument("--real", action="store_true", help="only the real dances' copies and variety")
    ap.add_argument("--songs", nargs="?", const="", metavar="NAMES",
                    help="gpchoreo dance with structure on the reference-grid songs (optionally only NAMES, "
                         "comma-separated, e.g. wavefile,R_8); --systems then lists structure modes")
    args = ap.parse_args(argv)
    systems = [s for s in args.systems.split(",") if s]
    seeds = [int(s) for s in args.seeds.split(",")]
    if args.amplitude is not None:
        EXTRA["amplitude"] = args.amplitude
    if args.join_scale is not None:
        EXTRA["join_scale"] = args.join_scale
    if args.energy is not None:
        EXTRA["energy"] = None if args.energy == "off" else float(args.energy)
    if args.max_gain is not None:
        EXTRA["max_gain"] = args.max_gain
    t0 = time.perf_counter()
    if args.real:
        real_dances()
    elif args.songs is not None:
        modes = [s for s in systems if s in ("moves", "exact", "off")] or ["moves", "exact", "off"]
        songs_with_structure(modes, seeds, [n for n in args.songs.split(",") if n])
    elif args.small:
        small_corpora(systems, seeds)
    else:
        dances = [d for d in args.dances.split(",") if d]
        results = leave_one_out(dances, systems, seeds, builtin=args.builtin)
        summary(results, [d for d in dances if d in TUNE], systems, "tuned on")
        summary(results, [d for d in dances if d not in TUNE], systems, "held out")
    print(f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    return 0

if __name__ == "__main__":
    sys.exit(main())
