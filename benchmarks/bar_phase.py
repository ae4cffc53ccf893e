"""Which beat is beat 1: the bar-phase cues per beat position, against madmom's bar, with a plot.

Run: .venv/bin/python benchmarks/bar_phase.py [--table] [--plot OUT.png] [SONG ...]

``--table`` prints, for every TUNE song of ``benchmarks/beats.py`` (never the REPORT ones), how far the
chosen beat 1 is from madmom's (or the annotation's) with the earlier phase weights (the full-band onset
counting *for* beat 1) and with :data:`gpchoreo.music.meter.PHASE_WEIGHTS` (the onsets above the bass
counting against it), the margin of each choice, and a leave-one-song-out choice of the weight of those
upper-band onsets; also with the harmony changes read on the beat only (issue 9 round 1) against now (half
their weight read as pushed, :func:`gpchoreo.music.meter.pushed_change`), the bar-phase confidence, and a
leave-one-song-out choice of that share (:data:`gpchoreo.music.meter.PUSHED`). The margin is, in 4/4, the
best score of madmom's beats 1 and 3 minus the best of its beats 2 and 4 (the two-bar harmony change picks
between 1 and 3 afterwards), in 3/4 beat 1's score minus the best other; both in units of the scores'
standard deviation, negative = that choice is wrong.

``--plot`` draws, for each SONG (paths under ``../shared/data``; default the jazz song of TUNE), the mean
z-score of every cue at each beat position of madmom's bar and both phase scores: where we and madmom
disagree, it shows which cue pulls the bar line where.
"""

from __future__ import annotations

import argparse
import sys

import mir_eval
import numpy as np

from beats import DATA, DOUBT, HUMAN, TUNE, reference_of
from gpchoreo.io.audio import load_audio
from gpchoreo.music import meter as M
from gpchoreo.music.beatgrid import read_grid
from gpchoreo.music.confidence import PHASE_SCALE
from gpchoreo.music.tracking import track_beats

#: the phase weights before the upper-band onsets counted against beat 1 (for comparison only)
EARLIER = {"low": 1.0, "onset": 0.5, "change": 1.0, "bass_change": 1.0, "loud": 0.25}
HIGH_WEIGHTS = (0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0)  # leave-one-out grid for -PHASE_WEIGHTS["high"]
PUSHED_SHARES = (0.0, 0.25, 0.5, 0.75, 1.0)  # leave-one-out grid for meter.PUSHED


def song(rel: str) -> dict:
    """Tracked beats, their cues, the meter, and madmom's (or the annotation's) beat 1 among them."""
    y, sr = load_audio(DATA / rel)
    grid, info = track_beats(y, sr, return_info=True)
    t, m = info["beats"], grid.meter
    ref = read_grid(DATA / HUMAN[rel]) if rel in HUMAN else reference_of(rel)
    f = [mir_eval.beat.f_measure(ref.downbeats, t[p::m]) for p in range(m)]
    return {"rel": rel, "t": t, "meter": m, "sync": info["sync"], "target": int(np.argmax(f)), "f": f}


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
    m = sc.size
    if m == 4:
        lead = max(sc[target], sc[(target + 2) % 4]) - max(sc[(target + 1) % 4], sc[(target + 3) % 4])
    else:
        lead = sc[target] - np.max(np.delete(sc, target))
    return float(lead / max(sc.std(), 1e-9))


def with_pushed(share: float) -> dict:
    """PHASE_WEIGHTS with ``share`` of each harmony change's weight on its pushed reading."""
    w = dict(M.PHASE_WEIGHTS)
    for k in ("change", "bass_change"):
        total = w[k] + w[k + "_pushed"]
        w[k], w[k + "_pushed"] = total * (1.0 - share), total * share
    return w


def leave_one_out(counted: list, grid: tuple, weights_of, what: str):
    """Choose the value of one weight from ``grid`` on all songs but one (most right, then the largest
    median margin), score the one left out; and every value on all songs."""
    def right(v, subset):
        out = []
        for s in subset:
            p, sc = choose(s["sync"], s["meter"], weights_of(v))
            out.append((p == s["target"], margin(sc, s["target"])))
        return out

    hits, picks = 0, []
    for i, s in enumerate(counted):
        rest = counted[:i] + counted[i + 1:]
        best = max(grid, key=lambda v: (sum(ok for ok, _ in right(v, rest)),
                                        np.median([mg for _, mg in right(v, rest)])))
        picks.append(best)
        hits += right(best, [s])[0][0]
    print(f"leave one song out ({what} from {grid} on the other {len(counted) - 1}): beat 1 right on "
          f"{hits} of {len(counted)}; values picked {sorted(set(picks))}")
    for v in grid:
        r = right(v, counted)
        print(f"  {what} {v:5.2f}: right {sum(ok for ok, _ in r):2d}/{len(counted)}, smallest margin "
              f"{min(mg for _, mg in r):+.2f}, median {np.median([mg for _, mg in r]):+.2f}")


def table():
    songs = [song(rel) for rel, _, _ in TUNE]
    on_beat = with_pushed(0.0)  # round 1 of issue 9: the harmony changes read on the beat only
    print(f"{'TUNE song':40s} meter  earlier: off, margin  on the beat: off, margin, conf   now: off, margin, conf")
    for s in songs:
        row = []
        for w in (EARLIER, on_beat, M.PHASE_WEIGHTS):
            c = choose(s["sync"], s["meter"], w, full=True)
            conf = "" if w is EARLIER else f", {phase_confidence(c):.2f}"
            row.append(f"{(c.phase - s['target']) % s['meter']:d}, {margin(c.phase_scores, s['target']):+.2f}{conf}")
        mark = "*" if s["rel"] in DOUBT else " "
        print(f"{mark}{s['rel']:40s} {s['meter']:3d}     {row[0]:>12s}     {row[1]:>18s}     {row[2]:>18s}")
    counted = [s for s in songs if s["rel"] not in DOUBT]
    leave_one_out(counted, HIGH_WEIGHTS, lambda v: dict(M.PHASE_WEIGHTS, high=-v), "weight of the upper-band onsets")
    leave_one_out(counted, PUSHED_SHARES, with_pushed, "share of the harmony weight read as pushed")


def plot(rels, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = ("low", "high", "onset", "change", "change_pushed", "bass_change", "bass_change_pushed", "loud")
    fig, axes = plt.subplots(1, len(rels), figsize=(6.5 * len(rels), 4.8), squeeze=False)
    for ax, rel in zip(axes[0], rels):
        s = song(rel)
        m, tgt = s["meter"], s["target"]
        prof = {k: np.array([M._z(s["sync"][k])[(tgt + p)::m].mean() for p in range(m)]) for k in keys}
        x = np.arange(m)
        for i, k in enumerate(keys):
            ax.bar(x + (i - 3.5) * 0.09, prof[k], 0.09, label=k)
        for w, style, name in ((EARLIER, "k--o", "earlier (onset +0.5)"), (with_pushed(0.0), "k:^", "on the beat (high -1)"),
                                 (M.PHASE_WEIGHTS, "k-s", f"now (pushed {M.PUSHED})")):
            ax.plot(x, sum(v * prof[k] for k, v in w.items()) / 3, style, label=f"phase score / 3, {name}")
        ax.axhline(0, color="gray", lw=0.5)
        ax.set_xticks(x)
        ax.set_xticklabels([f"beat {p + 1}" for p in range(m)])
        ax.set_ylabel("mean z-score at the position")
        ax.set_title(f"{rel}\nbeats numbered in madmom's bar; ours: beat {(choose(s['sync'], m, M.PHASE_WEIGHTS)[0] - tgt) % m + 1}",
                     fontsize=9)
        print(rel, {k: np.round(v, 2).tolist() for k, v in prof.items()})
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=80)
    print("wrote", out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("songs", nargs="*", default=["songs_more/vibe_ace.ogg"])
    ap.add_argument("--table", action="store_true")
    ap.add_argument("--plot", metavar="OUT.png")
    a = ap.parse_args()
    if a.table:
        table()
    if a.plot:
        plot(a.songs, a.plot)
    if not (a.table or a.plot):
        sys.exit("nothing to do: give --table and/or --plot OUT.png")


if __name__ == "__main__":
    main()
