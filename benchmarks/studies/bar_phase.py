"""Which beat is beat 1: the bar-phase cues per beat position, against madmom's bar, with a plot.

Run: .venv/bin/python benchmarks/studies/bar_phase.py [--table] [--plot OUT.png] [--grids OUT.png] [SONG ...]

``--table`` prints, for every TUNE song of ``benchmarks/beats.py`` (never the REPORT ones) and each of its
excerpts (:func:`beats.excerpt_cuts`; only those whose tracked beats and meter match madmom's, as the bar
phase has no answer elsewhere), how far the chosen beat 1 is from madmom's (or the annotation's) as issue 9
round 2 chose it (the two-bar harmony change overruling the cues between beat 1 and beat 3 in 4/4) and now
(:data:`gpchoreo.music.meter.PHASE_WEIGHTS` alone, with the bar-unity cues), the margin of each choice and
the bar-phase confidence; then leave-one-song-out choices (the song and its excerpts left out together) of
the bar-unity weight (:data:`gpchoreo.music.meter.BAR_WEIGHT`, by the smallest margin), of the weight of the
upper-band onsets and of the share of the harmony changes read as pushed
(:data:`gpchoreo.music.meter.PUSHED`), with every value's count and margins. The margin is the score of
madmom's beat 1 minus the best other position, in units of the scores' standard deviation, negative = that
choice is wrong.

``--plot`` draws, for each SONG (paths under ``../shared/data``; default the jazz song of TUNE), the mean
z-score of every cue at each beat position of madmom's bar and both phase scores: where we and madmom
disagree, it shows which cue pulls the bar line where. ``--grids`` draws the first SONG's first 10 s: the
onsets below and above the bass edge and the bass chroma, under madmom's bar lines and ours.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import mir_eval
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: beats.py, _common.py
from beats import DATA, DOUBT, EXCERPT_EDGE, HUMAN, TUNE, excerpt_cuts, reference_of
from gpchoreo.errors import GpchoreoError
from gpchoreo.io.audio import load_audio
from gpchoreo.music import meter as M
from gpchoreo.music.beatgrid import read_grid
from gpchoreo.music.confidence import PHASE_SCALE
from gpchoreo.music.tracking import track_beats

#: the phase weights before the upper-band onsets counted against beat 1 (for comparison only)
EARLIER = {"low": 1.0, "onset": 0.5, "change": 1.0, "bass_change": 1.0, "loud": 0.25}
HIGH_WEIGHTS = (0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0)  # leave-one-out grid for -PHASE_WEIGHTS["high"]
PUSHED_SHARES = (0.0, 0.25, 0.5, 0.75, 1.0)  # leave-one-out grid for meter.PUSHED
BAR_WEIGHTS = (0.0, 0.1, 0.2, 0.3, 0.5, 1.0)  # leave-one-out grid for meter.BAR_WEIGHT


def song(rel: str, cut: tuple | None = None) -> dict | None:
    """Tracked beats, their cues, the meter, and madmom's (or the annotation's) beat 1 among them; for an
    excerpt (``cut`` = (start, length) s, :func:`beats.excerpt_cuts`) against madmom's grid restricted to
    it, and None where the bar phase has no answer there (tracked beats off madmom's, beat F < 0.9, or
    another meter)."""
    y, sr = load_audio(DATA / rel)
    ref = read_grid(DATA / HUMAN[rel]) if rel in HUMAN and cut is None else reference_of(rel)
    rt, rd = ref.times, ref.downbeats
    if cut is not None:
        a = int(round(cut[0] * sr))
        y = y[a:a + int(round(cut[1] * sr))]
        rt, rd = rt - cut[0], rd - cut[0]
        rt = rt[(rt >= EXCERPT_EDGE) & (rt <= cut[1] - EXCERPT_EDGE)]
        rd = rd[(rd >= EXCERPT_EDGE) & (rd <= cut[1] - EXCERPT_EDGE)]
    try:
        grid, info = track_beats(y, sr, return_info=True)
    except GpchoreoError:
        return None
    t, m = info["beats"], grid.meter
    if cut is not None and (m != ref.meter or mir_eval.beat.f_measure(rt, t) < 0.9):
        return None
    f = [mir_eval.beat.f_measure(rd, t[p::m]) for p in range(m)]
    return {"rel": rel, "cut": cut, "t": t, "meter": m, "sync": info["sync"], "target": int(np.argmax(f)), "f": f}


def round2_phase(sync: dict, m: int):
    """Beat 1 as issue 9 round 2 chose it (no bar-level cue; in 4/4 the two-bar harmony change,
    :func:`gpchoreo.music.meter.bar_novelty`, then overruling beat 1 against beat 3), and the scores."""
    w = dict(M.PHASE_WEIGHTS, bar_unity=0.0, bass_bar_unity=0.0)
    sc = M.phase_scores(sync, m, w)
    phase = int(np.argmax(sc))
    if m == 4:
        nov = M._z(M.bar_novelty(sync["chroma"], 4))
        if nov[(phase + 2) % 4::4].mean() > nov[phase::4].mean():
            phase = (phase + 2) % 4
    return phase, sc


def choose(sync: dict, m: int, weights: dict, full: bool = False):
    """Beat-1 position with ``weights`` in place of PHASE_WEIGHTS (the rest of infer_meter_phase as is);
    with ``full`` the whole MeterChoice."""
    saved = M.PHASE_WEIGHTS
    M.PHASE_WEIGHTS = weights
    try:
        c = M.infer_meter_phase(sync, m)
    finally:
        M.PHASE_WEIGHTS = saved
    return c if full else (c.phase, c.phase_scores)


def phase_confidence(choice) -> float:
    """The bar-phase confidence track_beats reports for a MeterChoice."""
    return float(1.0 - np.exp(-choice.phase_margin / PHASE_SCALE))


def margin(sc: np.ndarray, target: int) -> float:
    """Score of madmom's beat 1 minus the best other position, in units of the scores' standard deviation
    (negative = the choice is wrong)."""
    lead = sc[target] - np.max(np.delete(sc, target))
    return float(lead / max(sc.std(), 1e-9))


def with_pushed(share: float) -> dict:
    """PHASE_WEIGHTS with ``share`` of each harmony change's weight on its pushed reading."""
    w = dict(M.PHASE_WEIGHTS)
    for k in ("change", "bass_change"):
        total = w[k] + w[k + "_pushed"]
        w[k], w[k + "_pushed"] = total * (1.0 - share), total * share
    return w


def leave_one_out(counted: list, grid: tuple, weights_of, what: str, by_smallest: bool = False):
    """Choose the value of one weight from ``grid`` on all songs but one (most right, then the largest
    median margin, or with ``by_smallest`` the largest smallest margin), score the one left out (the
    song and its excerpts together); and every value on all songs."""
    def right(v, subset):
        out = []
        for s in subset:
            p, sc = choose(s["sync"], s["meter"], weights_of(v))
            out.append((p == s["target"], margin(sc, s["target"])))
        return out

    def key(v, subset):
        r = right(v, subset)
        return sum(ok for ok, _ in r), (min if by_smallest else np.median)([mg for _, mg in r])

    rels = sorted({s["rel"] for s in counted})
    hits, picks = 0, []
    for rel in rels:
        rest = [s for s in counted if s["rel"] != rel]
        held = [s for s in counted if s["rel"] == rel]
        best = max(grid, key=lambda v: key(v, rest))
        picks.append(best)
        hits += sum(ok for ok, _ in right(best, held))
    print(f"leave one song out ({what} from {grid}, chosen by the {'smallest' if by_smallest else 'median'} "
          f"margin on the other {len(rels) - 1} songs): beat 1 right on {hits} of {len(counted)}; values "
          f"picked {sorted(set(picks))}")
    for v in grid:
        r = right(v, counted)
        full = [mg for (_, mg), s in zip(r, counted) if s["cut"] is None]
        exc = [mg for (_, mg), s in zip(r, counted) if s["cut"] is not None]
        print(f"  {what} {v:5.2f}: right {sum(ok for ok, _ in r):2d}/{len(counted)}, smallest margin "
              f"{min(mg for _, mg in r):+.2f} (songs {min(full):+.2f}, excerpts {min(exc):+.2f}), median "
              f"{np.median([mg for _, mg in r]):+.2f}")


def table():
    cases = []
    for rel, _, _ in TUNE:
        cases.append(song(rel))
        y, sr = load_audio(DATA / rel)
        cases += [c for c in (song(rel, cut) for cut in excerpt_cuts(rel, y.size / sr)) if c is not None]
    print(f"{'TUNE song (excerpt start)':48s} meter   round 2: off, margin   now: off, margin, conf")
    for s in cases:
        p2, sc2 = round2_phase(s["sync"], s["meter"])
        c = choose(s["sync"], s["meter"], M.PHASE_WEIGHTS, full=True)
        mark = "*" if s["rel"] in DOUBT else " "
        name = s["rel"] + (f" ({s['cut'][0]:.0f} s)" if s["cut"] else "")
        print(f"{mark}{name:48s} {s['meter']:3d}     {(p2 - s['target']) % s['meter']:d}, {margin(sc2, s['target']):+.2f}"
              f"          {(c.phase - s['target']) % s['meter']:d}, {margin(c.phase_scores, s['target']):+.2f}, "
              f"{phase_confidence(c):.2f}")
    counted = [s for s in cases if s["rel"] not in DOUBT]
    for part, sub in (("songs", [s for s in counted if s["cut"] is None]),
                      ("excerpts", [s for s in counted if s["cut"] is not None])):
        r2 = sum(round2_phase(s["sync"], s["meter"])[0] == s["target"] for s in sub)
        now = sum(choose(s["sync"], s["meter"], M.PHASE_WEIGHTS)[0] == s["target"] for s in sub)
        print(f"TUNE {part}: beat 1 as madmom's on {now} of {len(sub)} now, {r2} with round 2's two-bar override")
    leave_one_out(counted, BAR_WEIGHTS, lambda v: dict(M.PHASE_WEIGHTS, bar_unity=v, bass_bar_unity=v),
                  "weight of each bar-unity cue", by_smallest=True)
    leave_one_out(counted, HIGH_WEIGHTS, lambda v: dict(M.PHASE_WEIGHTS, high=-v), "weight of the upper-band onsets")
    leave_one_out(counted, PUSHED_SHARES, with_pushed, "share of the harmony weight read as pushed")


def plot(rels, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = ("low", "high", "onset", "change", "change_pushed", "bass_change", "bass_change_pushed", "loud",
            "bar_unity", "bass_bar_unity")
    fig, axes = plt.subplots(1, len(rels), figsize=(6.5 * len(rels), 5.6), squeeze=False)
    for ax, rel in zip(axes[0], rels):
        s = song(rel)
        m, tgt = s["meter"], s["target"]
        cues = dict(s["sync"], bar_unity=M.bar_unity(s["sync"]["chroma"], m),
                    bass_bar_unity=M.bar_unity(s["sync"]["bass_chroma"], m))
        prof = {k: np.array([M._z(cues[k])[(tgt + p)::m].mean() for p in range(m)]) for k in keys}
        x = np.arange(m)
        for i, k in enumerate(keys):
            ax.bar(x + (i - 4.5) * 0.08, prof[k], 0.08, label=k)
        for w, style, name in ((EARLIER, "k--o", "earlier (onset +0.5)"), (with_pushed(0.0), "k:^", "on the beat (high -1)"),
                                 (M.PHASE_WEIGHTS, "k-s", f"now (pushed {M.PUSHED}, bar {M.BAR_WEIGHT})")):
            ax.plot(x, sum(v * prof[k] for k, v in w.items()) / 3, style, label=f"phase score / 3, {name}")
        ax.axhline(0, color="gray", lw=0.5)
        ax.set_xticks(x)
        ax.set_xticklabels([f"beat {p + 1}" for p in range(m)])
        ax.set_ylabel("mean z-score at the position")
        ax.set_title(f"{rel}\nbeats numbered in madmom's bar; ours: beat {(choose(s['sync'], m, M.PHASE_WEIGHTS)[0] - tgt) % m + 1}",
                     fontsize=9)
        print(rel, {k: np.round(v, 2).tolist() for k, v in prof.items()})
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=5, fontsize=7)
    fig.tight_layout(rect=(0, 0.14, 1, 1))
    fig.savefig(out, dpi=80)
    print("wrote", out)


def plot_grids(rel: str, out: str, seconds: float = 10.0):
    """The kick / bass (onsets below the bass edge), the sounds above it and the bass note (bass chroma)
    over the first ``seconds`` of a song, under madmom's bar lines and ours: where the two grids disagree,
    which sounds sit on which bar line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    y, sr = load_audio(DATA / rel)
    grid, info = track_beats(y, sr, return_info=True)
    feat = info["features"]
    ref = reference_of(rel)
    n = int(seconds * feat.fps)
    tt = np.arange(n) / feat.fps
    fig, axes = plt.subplots(3, 1, figsize=(13, 7), sharex=True)
    axes[0].plot(tt, feat.low[:n], lw=0.8, color="tab:brown")
    axes[0].set_ylabel("onsets below\nthe bass edge\n(kick, bass)")
    axes[1].plot(tt, feat.high[:n], lw=0.8, color="tab:green")
    axes[1].set_ylabel("onsets above it\n(snare, hats)")
    axes[2].imshow(feat.bass[:, :n], aspect="auto", origin="lower", cmap="Greys",
                   extent=(0, n / feat.fps, -0.5, 11.5), interpolation="nearest")
    axes[2].set_yticks(range(12))
    axes[2].set_yticklabels("C C# D D# E F F# G G# A A# B".split(), fontsize=7)
    axes[2].set_ylabel("bass note\n(bass chroma)")
    for ax in axes:
        for b in ref.times[ref.times < seconds]:
            ax.axvline(b, color="red", lw=0.4, alpha=0.4)
        for i, d in enumerate(ref.downbeats[ref.downbeats < seconds]):
            ax.axvline(d, color="red", lw=2.0, label="madmom's bar lines" if i == 0 else None)
        for i, d in enumerate(grid.downbeats[grid.downbeats < seconds]):
            ax.axvline(d, color="blue", lw=2.0, ls="--", label="ours" if i == 0 else None)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title(f"{rel}: madmom's beats (thin red), bar lines (red) and ours (blue, dashed)", fontsize=10)
    axes[2].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(out, dpi=80)
    print("wrote", out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("songs", nargs="*", default=["songs_more/vibe_ace.ogg"])
    ap.add_argument("--table", action="store_true")
    ap.add_argument("--plot", metavar="OUT.png")
    ap.add_argument("--grids", metavar="OUT.png", help="the first SONG's onsets and bass notes under both grids")
    a = ap.parse_args()
    if a.table:
        table()
    if a.plot:
        plot(a.songs, a.plot)
    if a.grids:
        plot_grids(a.songs[0], a.grids)
    if not (a.table or a.plot or a.grids):
        sys.exit("nothing to do: give --table, --plot OUT.png and/or --grids OUT.png")


if __name__ == "__main__":
    main()
