"""Bar lines that slip by a beat mid-song, and stretches of lost or extra beats (issue 21, round 3).

Run: python benchmarks/studies/slips.py [--part tune|report|all|none] [--fresh a,b,d] [--fof]
     [--trackers default,dsp] [--weights W.npz: also the older hybrid with those weights]

A song can score a fair downbeat F and still be useless to a dancer from some point on: one beat lost in a
quiet break, or one beat too many at a bridge, moves every later bar line by a beat, and every move that
should start on beat 1 starts on beat 2. F-measures average that away; this study finds it. Each song is
tracked and walked against a reference grid (madmom's, ``../shared/data/reference_beats/``, for the TUNE and
REPORT parts of ``benchmarks/beats.py``, and the grids ``benchmarks/fresh.py`` keeps for its parts, ``--fresh``;
the charted tempo map for the Frets on Fire recordings, ``--fof``,
whose bars simply count 4/4 from the chart's start, so only a *change* of our phase against them means
anything there):

- every tracked beat within ``TOL`` of a reference beat is matched to it, and carries the reference beat
  number that our beat 1 would then fall on (``on``: 1 = the same bar line as the reference);
- each of our bars gets the most common ``on`` of its matched beats; runs of bars with one ``on`` that last
  at least ``MIN_BARS`` bars are the song's *phases*, and a **slip** is where one phase gives way to another
  (the time of the first bar of the new one; shorter runs between them are glossed over);
- a window of two reference bars from each reference beat is *bad* when fewer than half its reference beats
  are matched, or when it holds under 0.75 or over 1.4 of our beats per reference beat; merged bad windows
  are the **gaps** (each at least two bars long), labelled ``missing``, ``extra`` or ``off`` (as many beats,
  but not on the reference's: between them, or elsewhere).

Only the span both grids cover is walked (madmom often starts a bar earlier than we do). Where the meters
differ, or (``--fof``) the tracked beat is at another level than the chart's, no phase is read (``meter``,
``level``); gaps are still counted, at the chart level nearest ours.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: beats.py, _common.py
from beats import DATA, DOUBT, REPORT, TUNE, reference_of  # noqa: E402
from gpchoreo.errors import GpchoreoError  # noqa: E402
from gpchoreo.io.audio import load_audio  # noqa: E402
from gpchoreo.music.tracking import track_beats  # noqa: E402

TOL = 0.07       # seconds: a tracked beat this close to a reference beat is on it (mir_eval's window)
MIN_BARS = 4     # a bar phase must hold this many bars to count as a phase (a slip must stay)
GAP_BARS = 2     # the window of the gap test, in reference bars


def _match(ref_t: np.ndarray, est_t: np.ndarray) -> np.ndarray:
    """(n_est,) index of the reference beat each tracked beat is on (within TOL), or -1."""
    if ref_t.size == 0:
        return np.full(est_t.size, -1)
    j = np.clip(np.searchsorted(ref_t, est_t), 1, ref_t.size - 1)
    j = np.where(np.abs(ref_t[j - 1] - est_t) < np.abs(ref_t[j] - est_t), j - 1, j)
    return np.where(np.abs(ref_t[j] - est_t) <= TOL, j, -1)


def phases(ref_t, ref_num, est_t, est_num, meter: int) -> list[tuple[float, int, int]]:
    """The runs of bars with one bar phase: (start time s, ``on``, bars), ``on`` the reference beat number
    our beat 1 falls on; runs shorter than MIN_BARS are dropped, neighbours with one ``on`` merged."""
    j = _match(ref_t, est_t)
    bar = np.cumsum(est_num == 1)
    runs: list[list] = []
    for b in np.unique(bar):
        sel = (bar == b) & (j >= 0)
        if sel.sum() < 2:
            continue
        on = ((ref_num[j[sel]] - est_num[sel]) % meter) + 1
        v = int(np.bincount(on).argmax())
        t0 = float(est_t[bar == b][0])
        if runs and runs[-1][1] == v:
            runs[-1][2] += 1
        else:
            runs.append([t0, v, 1])
    out: list[list] = []
    for r in runs:
        if r[2] < MIN_BARS:
            continue
        if out and out[-1][1] == r[1]:
            out[-1][2] += r[2]
        else:
            out.append(list(r))
    return [tuple(r) for r in out]


def gaps(ref_t, est_t, meter: int) -> list[tuple[float, float, str]]:
    """Stretches of at least GAP_BARS reference bars where beats are missing, extra or off: (start s,
    end s, kind)."""
    j = _match(ref_t, est_t)
    hit = np.zeros(ref_t.size, bool)
    hit[j[j >= 0]] = True
    w = GAP_BARS * meter
    bad = []
    for a in range(ref_t.size - w):
        lo, hi = ref_t[a], ref_t[a + w]
        n_est = np.count_nonzero((est_t >= lo - TOL) & (est_t < hi - TOL))
        ratio = n_est / w
        if hit[a:a + w].mean() < 0.5 or ratio < 0.75 or ratio > 1.4:
            kind = "missing" if ratio < 0.75 else ("extra" if ratio > 1.4 else "off")
            if bad and lo <= bad[-1][1]:
                bad[-1] = (bad[-1][0], float(hi), bad[-1][2] if bad[-1][2] == kind else "+".join(
                    sorted(set(bad[-1][2].split("+")) | {kind})))
            else:
                bad.append((float(lo), float(hi), kind))
    return bad


def walk(ref_t, ref_num, ref_meter, est_t, est_num, est_meter, phase_ok=True) -> dict:
    """Phases, slips and gaps of one tracked grid against a reference grid, over the span both cover."""
    lo, hi = max(ref_t[0], est_t[0]) - TOL, min(ref_t[-1], est_t[-1]) + TOL
    rk, ek = (ref_t >= lo) & (ref_t <= hi), (est_t >= lo) & (est_t <= hi)
    rt, rn, et, en = ref_t[rk], ref_num[rk], est_t[ek], est_num[ek]
    out = {"gaps": gaps(rt, et, ref_meter), "phases": [], "slips": [], "why": ""}
    if not phase_ok:
        out["why"] = "level"
    elif est_meter != ref_meter:
        out["why"] = "meter"
    else:
        ph = phases(rt, rn, et, en, ref_meter)
        out["phases"] = ph
        out["why"] = "" if ph else "no bar of matched beats"
        out["slips"] = [(b[0], a[1], b[1]) for a, b in zip(ph[:-1], ph[1:])]
    return out


def describe(r: dict) -> str:
    ph = " ".join(f"{t:.0f}s:on{on}x{n}" for t, on, n in r["phases"]) or f"(no phase: {r['why']})"
    sl = ", ".join(f"{t:.1f} s {a}->{b}" for t, a, b in r["slips"]) or "-"
    gp = ", ".join(f"{a:.1f}-{b:.1f} s {k}" for a, b, k in r["gaps"]) or "-"
    return f"phases {ph}; slips {sl}; gaps {gp}"


def run_part(name, songs, trackers):
    """``songs``: (name, audio path, madmom's grid, madmom in doubt) per song."""
    totals = {t: [0, 0, 0] for t in trackers}  # songs with a slip, songs with a gap, songs walked
    print(f"== {name}: {len(songs)} songs against madmom's grid (* = madmom in doubt)")
    for rel, path, ref, doubt in songs:
        y, sr = load_audio(path)
        for tname, track in trackers.items():
            t0 = time.perf_counter()
            try:
                est = track(y, sr)
            except GpchoreoError as exc:
                print(f"  {rel:40s} {tname:6s} REFUSED: {exc}")
                continue
            r = walk(ref.times, ref.beat_numbers, ref.meter, est.times, est.beat_numbers, est.meter)
            tot = totals[tname]
            tot[0] += bool(r["slips"])
            tot[1] += bool(r["gaps"])
            tot[2] += 1
            mark = "*" if doubt else " "
            print(f" {mark}{rel:40s} {tname:6s} {time.perf_counter() - t0:4.1f}s {describe(r)}", flush=True)
    for tname, (ns, ng, n) in totals.items():
        print(f"  {name} {tname}: {ns}/{n} songs with a bar-phase slip, {ng}/{n} with a gap")


def run_fof(root: Path, trackers):
    import _fof
    import mido

    folders = sorted(p.parent for p in (root / _fof.SONGS).glob("*/*/notes.mid"))
    totals = {t: [0, 0, 0] for t in trackers}
    print(f"== Frets on Fire: {len(folders)} recordings against their charted tempo maps (bars: the chart's 4/4)")
    for folder in folders:
        y, sr = _fof.song_audio(folder)
        rt, rn = _fof.beat_arrange.midi_grid(mido.MidiFile(folder / "notes.mid"), end_seconds=y.size / sr)
        for tname, track in trackers.items():
            try:
                est = track(y, sr)
            except GpchoreoError as exc:
                print(f"  {folder.name:30s} {tname:6s} REFUSED: {exc}")
                continue
            ratio = float(np.median(np.diff(rt)) / np.median(np.diff(est.times)))
            level = 1 if 0.75 < ratio < 1.33 else (2 if ratio > 1 else 0.5)
            if level == 2:  # ours twice the chart's rate: the chart doubled
                rt2 = np.sort(np.concatenate([rt, (rt[:-1] + rt[1:]) / 2]))
                rn2 = np.ones(rt2.size, np.int64)
            elif level == 0.5:
                rt2, rn2 = rt[::2], rn[::2]
            else:
                rt2, rn2 = rt, rn
            r = walk(rt2, rn2, 4, est.times, est.beat_numbers, est.meter, phase_ok=level == 1)
            tot = totals[tname]
            tot[0] += bool(r["slips"])
            tot[1] += bool(r["gaps"])
            tot[2] += 1
            print(f"  {folder.parent.name + '/' + folder.name:34s} {tname:6s} level x{level} {describe(r)}",
                  flush=True)
    for tname, (ns, ng, n) in totals.items():
        print(f"  FOF {tname}: {ns}/{n} songs with a bar-phase slip, {ng}/{n} with a gap")


def sweep(songs, costs):
    """Each song of ``songs`` tracked once; then its bar lines again at each price of a phase change
    (:func:`gpchoreo.music.meter.bar_positions`; ``inf``: one phase for the song). Prints, per price, the
    songs with a slip, the right count (beats.py's rule) and each song's downbeat F."""
    import mir_eval
    from beats import HUMAN
    from gpchoreo.music.beatgrid import BeatGrid, read_grid
    from gpchoreo.music.meter import bar_positions, downbeat_cue
    from gpchoreo.music.tracking import extend_to_sound

    items = []
    for rel, _, _ in songs:
        y, sr = load_audio(DATA / rel)
        grid, info = track_beats(y, sr, return_info=True)
        items.append((rel, grid, info))
    print(f"{'price':>6s} {'slips':>5s} {'right':>5s}  downbeat F per song ({', '.join(Path(r).stem[-6:] for r, _, _ in items)})")
    for cost in costs:
        n_slip = n_right = n = 0
        fds = []
        for rel, grid, info in items:
            ch, t = info["meter"], info["beats"]
            pos = None if not np.isfinite(cost) else bar_positions(downbeat_cue(info["sync"], ch.meter), ch.meter,
                                                                    ch.phase, cost)
            c2 = dataclasses.replace(ch, positions=pos)   # the bar lines only (their scores are not read here)
            t_all, n_before = extend_to_sound(t, info["features"])
            est = BeatGrid(t_all, c2.numbers(t_all.size, n_before))
            ref = reference_of(rel)
            r = walk(ref.times, ref.beat_numbers, ref.meter, est.times, est.beat_numbers, est.meter)
            truth = read_grid(DATA / HUMAN[rel]) if rel in HUMAN else ref
            fb = mir_eval.beat.f_measure(truth.times, est.times)
            fd = mir_eval.beat.f_measure(truth.downbeats, est.downbeats)
            fds.append(fd)
            if rel not in DOUBT:
                n += 1
                n_right += fb >= 0.9 and fd >= 0.8
                n_slip += bool(r["slips"])
        print(f"{cost:6.1f} {n_slip:5d} {n_right:3d}/{n}  " + " ".join(f"{f:.2f}" for f in fds), flush=True)


def shared_songs(part):
    return [(rel, DATA / rel, reference_of(rel), rel in DOUBT) for rel, _, _ in part]


def fresh_songs(root: Path, part: str):
    import fresh
    from gpchoreo.music.beatgrid import read_grid

    out = []
    for p in fresh.tracks(root, part):
        g = fresh.grid_path(root, p)
        if g.exists():
            out.append((str(p.relative_to(root / "x")), p, read_grid(g), False))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--part", choices=("tune", "report", "all", "none"), default="tune")
    ap.add_argument("--fof", action="store_true", help="also the Frets on Fire recordings")
    ap.add_argument("--fof-root", type=Path, default=Path("/work/beatdata/fof"))
    ap.add_argument("--fresh", metavar="PARTS", help="also these parts of benchmarks/fresh.py (comma list: a,b,d)")
    ap.add_argument("--fresh-root", type=Path, default=Path("/work/fresh"))
    ap.add_argument("--trackers", default="default,dsp", help="comma list of default, dsp")
    ap.add_argument("--weights", help="also the hybrid tracker with these exported beat-network weights")
    ap.add_argument("--sweep", metavar="PRICES", help="comma-separated prices of a phase change to compare "
                    "on the part (inf = one phase per song)")
    a = ap.parse_args(argv)
    if a.sweep:
        sweep({"tune": TUNE, "report": REPORT}[a.part], [float(x) for x in a.sweep.split(",")])
        return
    from _common import tracker

    trackers = {kind: tracker(kind) for kind in a.trackers.split(",")}
    if a.weights:
        from gpchoreo.music.beat_net import load_net
        from gpchoreo.music.net_tracker import track_beats_hybrid

        net = load_net(a.weights)
        trackers["hybrid"] = lambda y, sr: track_beats_hybrid(y, sr, net)
    parts = {"TUNE": TUNE, "REPORT": REPORT}
    for name in (parts if a.part == "all" else ([] if a.part == "none" else [a.part.upper()])):
        run_part(name, shared_songs(parts[name]), trackers)
    for part in (a.fresh.split(",") if a.fresh else []):
        run_part(f"fresh part {part.upper()}", fresh_songs(a.fresh_root, part.upper()), trackers)
    if a.fof:
        run_fof(a.fof_root, trackers)


if __name__ == "__main__":
    main()
