"""On the beat? The lag of generated dances on every shared song that has a reference grid.

Makes: README, Figures: the rows "dances from the built-in style: songs with |median lag| > 1 frame", "... from a
style trained on the whole shared corpus" and "each move played alone" (``--moves``).

::

    python benchmarks/lag.py                                        # README: 50 s
    python benchmarks/lag.py --styles corpus --retrain --seeds 0,1  # README: 75 s
    python benchmarks/lag.py --moves                                # README: 470 s

For every song of ../shared/data with a madmom grid in ../shared/data/reference_beats (wavefile_short,
the four ballroom songs, the 17 songs of songs_more), a dance is made with ``synthesize``'s defaults
(seeds 0 and 1) from

- the built-in style (``styles/default.npz``), and
- a style trained on the whole shared corpus (cached in the git-ignored ``out/``; ``--retrain``),

once on the reference grid (as ``gpchoreo dance --beats FILE``) and once on gpchoreo's own tracker's grid,
and measured with :func:`gpchoreo.measure.beat_metrics.beat_lag` against the grid it was made for
(negative lag = the dance hits before the music). With the tracker, the song counts only when the
tracker's grid agrees with the reference (beat F >= 0.8 at +-70 ms, mir_eval's F-measure): a wrong grid is
the beat tracker's problem, not this one. Prints one row per song and the count of dances with
|lag| > 1 frame.

"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import DATA, OUT, cached_style, manifest  # noqa: E402

CORPUS_STYLE = OUT / "style_whole_corpus.npz"

def songs_with_reference():
    """(name, audio path, reference .beats path) for every shared song with a reference grid."""
    out = []
    ref = DATA / "reference_beats"
    for f in sorted(ref.glob("*.beats")):
        parts = f.stem.split("__")
        if parts[0] == "beats":  # the annotated clips are for the beat tracker, too short to dance
            continue
        folder = DATA.joinpath(*parts[:-1])
        cands = sorted(folder.glob(parts[-1] + ".*"))
        audio = [c for c in cands if c.suffix in (".mp3", ".ogg", ".wav", ".flac")]
        if audio:
            name = parts[-1] if parts[0] != "ballroom_songs" else parts[1]
            out.append((name, audio[0], f))
    return out

def corpus_style(retrain: bool):
    """The style trained on the whole shared corpus, cached in out/."""
    return cached_style(CORPUS_STYLE, manifest(), retrain=retrain, label="the whole-corpus style")

def beat_f(est, ref) -> float:
    """F-measure of beat times at +-70 ms (as mir_eval.beat.f_measure, which the tests cross-check)."""
    est, ref = np.asarray(est), np.asarray(ref)
    if est.size == 0 or ref.size == 0:
        return 0.0
    used = np.zeros(est.size, bool)
    hit = 0
    for r in ref:
        d = np.abs(est - r)
        d[used] = np.inf
        j = int(np.argmin(d))
        if d[j] <= 0.07:
            used[j] = True
            hit += 1
    p, rc = hit / est.size, hit / ref.size
    return 0.0 if p + rc == 0 else 2 * p * rc / (p + rc)

def lag_of(style, grid, duration, seed):
    from gpchoreo.make.options import DanceOptions
    from gpchoreo.make.synth import synthesize
    from gpchoreo.measure.evaluate import evaluate_motion
    motion, _ = synthesize(style, grid, duration, DanceOptions(seed=seed))
    r = evaluate_motion(motion, grid, 0, duration=duration)
    return r["beat_lag"], r["beat_align"], r["beat_align_at_lag"]

def main(argv=None) -> int:
    from gpchoreo.io.audio import load_audio
    from gpchoreo.music.beatgrid import read_grid
    from gpchoreo.learn.style import load_default_style
    from gpchoreo.music.tracking import track_beats
    from gpchoreo.errors import NoBeatError

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--retrain", action="store_true")
    ap.add_argument("--seeds", default="0,1")
    ap.add_argument("--styles", default="default,corpus",
                    help="comma-separated: default (built-in), corpus (whole shared corpus) or STYLE.npz files")
    ap.add_argument("--songs", default="", help="comma-separated song names (default: all)")
    ap.add_argument("--moves", action="store_true",
                    help="instead: the lag of each move of each style played alone on 60 s of C_2 (reference grid)")
    args = ap.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",")]
    styles = {}
    for s in args.styles.split(","):
        if s.endswith(".npz"):  # any style file, e.g. one trained on a subset
            from gpchoreo.learn.style import load_style
            styles[Path(s).stem] = load_style(s)
        else:
            styles[s] = load_default_style() if s == "default" else corpus_style(args.retrain)
    if args.moves:
        return moves(styles)
    t0 = time.perf_counter()
    rows = []
    wanted = set(filter(None, args.songs.split(",")))
    for name, audio, ref_path in songs_with_reference():
        if wanted and name not in wanted:
            continue
        samples, sr = load_audio(audio)
        duration = len(samples) / sr
        ref = read_grid(ref_path)
        try:
            ours = track_beats(samples, sr, name=str(audio))
            f = beat_f(ours.times, ref.times)
        except NoBeatError:  # the tracker's problem (issue 9); the reference grid still counts
            ours, f = None, 0.0
        row = {"song": name, "F": f}
        for sname, style in styles.items():
            for gname, grid in (("ref", ref), ("ours", ours)):
                if gname == "ours" and f < 0.8:
                    row[f"{sname}/{gname}"] = None
                    continue
                res = [lag_of(style, grid, duration, s) for s in seeds]
                row[f"{sname}/{gname}"] = (float(np.median([r[0] for r in res])), float(np.mean([r[1] for r in res])),
                                           float(np.mean([r[2] for r in res])), [r[0] for r in res])
        rows.append(row)
        print(f"... {name} done ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    cols = [f"{s}/{g}" for s in styles for g in ("ref", "ours")]
    print(f"lag (frames, median over seeds {seeds}; < 0 = early) / BAS / BAS at the lag, per grid the dance was made for")
    print(f"{'song':<26}{'F':>6}" + "".join(f"{c:>26}" for c in cols))
    bad = {c: 0 for c in cols}
    n = {c: 0 for c in cols}
    for row in rows:
        cells = []
        for c in cols:
            v = row[c]
            if v is None:
                cells.append(f"{'(tracker wrong)':>26}")
                continue
            n[c] += 1
            bad[c] += abs(v[0]) > 1
            cells.append(f"{v[0]:>+8.1f} {v[1]:.3f} {v[2]:.3f} {str(v[3]):>7}")
        print(f"{row['song']:<26}{row['F']:>6.2f}" + "".join(cells))
    print("dances with |median lag| > 1 frame: " + ", ".join(f"{c}: {bad[c]}/{n[c]}" for c in cols))
    allv = {c: [row[c][0] for row in rows if row[c] is not None] for c in cols}
    print("median lag over songs: " + ", ".join(f"{c}: {np.median(v):+.1f}" for c, v in allv.items() if v))
    print(f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    return 0

def moves(styles) -> int:
    """Each move (cluster) alone: every bar pinned to it. Where a style's dances hit is a mix of these."""
    from collections import Counter

    from gpchoreo.music.beatgrid import read_grid
    from gpchoreo.make.options import DanceOptions
    from gpchoreo.make.synth import synthesize
    from gpchoreo.measure.evaluate import evaluate_motion
    grid = read_grid(DATA / "reference_beats" / "ballroom_songs__C_2__audio.beats").crop(0.0, 60.0)
    for sname, style in styles.items():
        sources = style.metadata["sources"]
        lags = {True: [], False: []}
        print(f"== {sname}: lag of each move alone (frames, < 0 = early) as learned / put in phase "
              f"(synthesize's default), its size and its main dances")
        for k in range(style.n_clusters):
            pins = {b + 1: k for b in range(grid.n_bars)}
            r = {}
            for align in (False, True):
                motion, _ = synthesize(style, grid, 60.0, DanceOptions(pins=pins, max_repeat=grid.n_bars,
                                                                      align_moves=align))
                r[align] = evaluate_motion(motion, grid, 0, duration=60.0)
                lags[align].append(r[align]["beat_lag"])
            members = np.asarray(style.member_source)[np.asarray(style.member_cluster) == k]
            top = Counter(sources[i]["path"] for i in members).most_common(2)
            print(f"  move {k:2d}: lag {r[False]['beat_lag']:+3d} / {r[True]['beat_lag']:+3d}  BAS at lag "
                  f"{r[False]['beat_align_at_lag']:.2f} / {r[True]['beat_align_at_lag']:.2f}  "
                  f"{members.size:4d} bars  {', '.join(f'{p} ({n})' for p, n in top)}")
        for align, name in ((False, "as learned"), (True, "in phase")):
            v = lags[align]
            print(f"  {name}: lags from {min(v):+d} to {max(v):+d}, median {np.median(v):+.1f}, "
                  f"{sum(abs(x) > 1 for x in v)} of {len(v)} moves off by more than a frame")
    return 0

if __name__ == "__main__":
    sys.exit(main())
