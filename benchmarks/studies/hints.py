"""Do the grid warnings name the fix? A study of the tempo-level and bar-phase hints, per song.

Makes: README, Figures: the rows "what a user who knows the tempo gets: --bpm-hint", "the bar-line fix a warning
names" and "--offbeat"; docs/beats.md (column ``offF``). Needs the fresh set of ``benchmarks/fresh.py``.

::

    python benchmarks/studies/hints.py b   # also a, d, tune

For every song of a set this prints what the tracker weighed and what would have made the grid right:

- the tempo ratio ours / reference, the metrical-level check's ratio (``divided``: the double of the prior's
  tempo is taken at ``SUBDIVISION`` and above), the dotted check's figure (``thirds``: above ``THIRDS`` the
  level is doubtful and the warning names its 3/2) and the other level the less sure check weighed
  (``other``, as a ratio to the reference tempo: 1.00 means the other level was the reference's);
- whether ``--bpm-hint`` at the reference's tempo makes the grid right (``hint right``): what a user who
  knows the song's tempo gets;
- for songs whose beats are right (beat F >= 0.9) and bar lines wrong: the bar-line shift that fixes them
  (best downbeat F over ``K``) and where it comes in the shifts the warning names, best first
  (``downbeat_shifts``: 1 = the runner-up);
- for songs tracked on the off-beats at the right tempo (beat F < 0.3, and the half-way points between our
  beats at beat F 0.6 or more against the reference): what ``--offbeat`` gives (``offF``), and whether it is
  right as it is or after the bar-line shift its warning names first.

Sets: ``tune`` (``benchmarks/beats.py``'s TUNE songs, against madmom's grids) or a fresh part
(``benchmarks/fresh.py``: ``a``, ``b``, ``d``; part ``c`` is scored against madmom here, not the charts).

"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import mir_eval
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: beats.py, fresh.py

import beats as bench  # noqa: E402  (benchmarks/beats.py: the TUNE list and madmom's grids)
import fresh  # noqa: E402

from gpchoreo.errors import GpchoreoError  # noqa: E402
from gpchoreo.io.audio import load_audio  # noqa: E402
from gpchoreo.music.beatgrid import read_grid  # noqa: E402
from gpchoreo.music.confidence import LEVEL_WEAK  # noqa: E402
from gpchoreo.music.grid_options import GridOptions  # noqa: E402
from gpchoreo.music.tempo import THIRDS  # noqa: E402
from gpchoreo.music.tracking import track_beats  # noqa: E402

def songs(which: str, root: Path):
    """(name, audio path, reference grid) of the set."""
    if which == "tune":
        for rel, _, _ in bench.TUNE:
            if rel not in bench.DOUBT:
                yield rel, bench.DATA / rel, bench.reference_of(rel)
        return
    for p in fresh.tracks(root, which.upper()):
        g = fresh.grid_path(root, p)
        if g.exists():
            yield p.name, p, read_grid(g)

def fs(ref, est):
    return (mir_eval.beat.f_measure(ref.times, est.times), mir_eval.beat.f_measure(ref.downbeats, est.downbeats))

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("set", choices=("tune", "a", "b", "c", "d"))
    ap.add_argument("--root", type=Path, default=Path("/work/fresh"))
    a = ap.parse_args(argv)
    rows = []
    print(f"  {'song':44s} {'beatF':>6s} {'downF':>6s} {'ratio':>6s} {'divided':>7s} {'thirds':>6s} {'other':>6s} "
          f"{'level':>5s} {'hintF':>11s} {'fixK':>4s} {'rank':>5s} {'offF':>9s}")
    for name, path, ref in songs(a.set, a.root):
        y, sr = load_audio(path)
        try:
            est, info = track_beats(y, sr, name=name, return_info=True)
        except GpchoreoError as exc:
            print(f"  {name:44s} REFUSED {exc}")
            continue
        fb, fd = fs(ref, est)
        tempo = info["tempo"]
        ratio = est.tempo / ref.tempo
        other = tempo.other_bpm / ref.tempo if tempo.other_bpm else float("nan")
        conf = est.confidence
        row = {"name": name, "fb": fb, "fd": fd, "right": fb >= 0.9 and fd >= 0.8, "ratio": ratio,
               "divided": tempo.divided, "thirds": tempo.thirds, "other": other, "level": conf.level,
               "warned": conf.doubtful,
               "weakest": conf.weakest(), "meter": est.meter}
        hint = ""
        if abs(np.log2(ratio)) > 0.4:
            try:
                h = track_beats(y, sr, name=name, bpm_range=GridOptions(bpm_hint=ref.tempo).bpm_range)
                hb, hd = fs(ref, h)
                row["hint_right"] = hb >= 0.9 and hd >= 0.8
                hint = f"{hb:.2f}/{hd:.2f}"
            except GpchoreoError:
                row["hint_right"] = False
                hint = "refused"
        fix_k = rank = ""
        if fb >= 0.9 and fd < 0.8:
            by_k = [mir_eval.beat.f_measure(ref.downbeats, est.shift_downbeat(k).downbeats) for k in range(est.meter)]
            row["fix_k"] = int(np.argmax(by_k))
            ranked = [k % est.meter for k in conf.downbeat_shifts]
            row["rank"] = ranked.index(row["fix_k"]) + 1 if row["fix_k"] in ranked else None
            fix_k, rank = str(row["fix_k"]), str(row["rank"])
        off = ""
        mids = 0.5 * (est.times[:-1] + est.times[1:])   # the other lane: where --offbeat puts the beats
        if abs(np.log2(ratio)) <= 0.4 and fb < 0.3 and mir_eval.beat.f_measure(ref.times, mids) >= 0.6:
            o = track_beats(y, sr, name=name, offbeat=True)
            ob, od = fs(ref, o)
            named = o.confidence.downbeat_shifts[:1]
            od_named = fs(ref, o.shift_downbeat(named[0]))[1] if named else od
            row.update(off_fb=ob, off_right=ob >= 0.9 and od >= 0.8, off_named=ob >= 0.9 and max(od, od_named) >= 0.8)
            off = f"{ob:.2f}/{od:.2f}"
        div = f"{tempo.divided:7.2f}" if tempo.divided is not None else "      -"
        thirds = f"{tempo.thirds:6.2f}" if tempo.thirds is not None else "     -"
        print(f"  {name:44s} {fb:6.3f} {fd:6.3f} {ratio:6.3f} {div} {thirds} {other:6.3f} {conf.level:5.2f} {hint:>11s} "
              f"{fix_k:>4s} {rank:>5s} {off:>9s}  {'right' if row['right'] else 'WRONG'}"
              f"{' warned (' + conf.weakest() + ')' if conf.doubtful else ''}", flush=True)
        rows.append(row)
    right = [r for r in rows if r["right"]]
    wrong = [r for r in rows if not r["right"]]
    level = [r for r in wrong if abs(np.log2(r["ratio"])) > 0.4]
    phase = [r for r in wrong if "fix_k" in r]
    print(f"== {a.set}: {len(right)} right, {len(wrong)} wrong; warned: {sum(r['warned'] for r in wrong)} wrong, "
          f"{sum(r['warned'] for r in right)} right")
    print(f"   tempo level wrong: {len(level)}; the other level weighed was the reference's on "
          f"{sum(abs(r['other'] - 1) < 0.04 for r in level)}; warned on {sum(r['warned'] for r in level)} "
          f"({sum(r['warned'] and r['weakest'] == 'tempo level' for r in level)} naming the tempo level); "
          f"--bpm-hint at the reference tempo makes {sum(r.get('hint_right', False) for r in level)} right")
    dotted = [r for r in rows if r["thirds"] is not None and r["thirds"] > THIRDS]
    at_two_thirds = [r for r in rows if abs(r["ratio"] / (2 / 3) - 1) < 0.04]
    near = sorted(round(r["thirds"], 2) for r in rows if r["thirds"] is not None and abs(r["ratio"] - 1) < 0.04)
    print(f"   dotted check: at 2/3 of the reference's tempo {len(at_two_thirds)}, figure above THIRDS on "
          f"{sum(r in dotted for r in at_two_thirds)} of them (naming the reference's tempo on "
          f"{sum(r in dotted and abs(r['other'] - 1) < 0.04 for r in at_two_thirds)}); above it on "
          f"{sum(abs(r['ratio'] - 1) < 0.04 for r in dotted)} songs at the reference's tempo "
          f"(their top 3: {near[-3:]})")
    print(f"   level confidence: wrong-level songs {sorted(round(r['level'], 2) for r in level)}")
    print(f"   level confidence: right songs below {LEVEL_WEAK}: {sum(r['level'] < LEVEL_WEAK for r in right)} "
          f"of {len(right)}")
    ranks = [r["rank"] for r in phase]
    print(f"   bar lines only wrong: {len(phase)}; the fix is named first (the runner-up) on {ranks.count(1)}, "
          f"second on {ranks.count(2)}, third on {ranks.count(3)}")
    lane = [r for r in rows if "off_fb" in r]
    print(f"   on the off-beats for the whole song: {len(lane)}; --offbeat puts the beats right (F >= 0.9) on "
          f"{sum(r['off_fb'] >= 0.9 for r in lane)}, at F >= 0.8 on {sum(r['off_fb'] >= 0.8 for r in lane)}; "
          f"the grid right on {sum(r['off_right'] for r in lane)}, with the bar-line shift its warning names "
          f"first on {sum(r['off_named'] for r in lane)}")
    return 0

if __name__ == "__main__":
    sys.exit(main())
