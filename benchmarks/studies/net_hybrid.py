"""The beat network with the DSP tracker: which combination, with which constants (issue 21), on TUNE only.

Run: python benchmarks/studies/net_hybrid.py --weights W.npz [--part tune] [--grid]

Each song of the part (TUNE by default; REPORT only when asked, and every such look is to be counted in
the model card) is tracked once by the DSP tracker (with its intermediate results) and once through the
network's forward pass; then every variant is decoded from those, so trying constants costs seconds:

- ``dsp``: the DSP tracker's grid as it is;
- ``net``: the network alone (:func:`gpchoreo.music.net_tracker.track_beats_net`'s decoder);
- ``net@dsp``: the network's beats decoded within ``OCTAVE_WINDOW`` of the DSP's tempo, its own bar decoder;
- ``hyb:net``: those beats, the meter from the DSP's cues on them, the bar phase from the network's
  downbeat logit and the DSP's cues together (:func:`gpchoreo.music.net_tracker.hybrid_numbers`);
- ``hyb:dsp``: the DSP's beats and meter, the bar phase as in ``hyb:net``;
- ``hyb:best``: of the two beat paths, the one with the larger :func:`~gpchoreo.music.net_tracker.beat_contrast`
  (the default of :func:`~gpchoreo.music.net_tracker.track_beats_hybrid`).

The DSP's off-beat check (:func:`gpchoreo.music.offbeat.offbeat_check`) applied to the network's beats was
tried as well: it changed no song or excerpt of TUNE (v2 weights, step 6500), so it is not used.

``--grid`` also tries the weights of the bar decoder and the octave window on a small grid and prints
the right count of each (TUNE only: this is where they are chosen).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import mir_eval
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: beats.py, _common.py
from beats import DATA, DOUBT, HUMAN, REPORT, TUNE, excerpt_cuts, reference_of, score_excerpt  # noqa: E402
from gpchoreo.errors import GpchoreoError  # noqa: E402
from gpchoreo.io.audio import load_audio  # noqa: E402
from gpchoreo.music.beat_decode import decode  # noqa: E402
from gpchoreo.music.beat_net import FPS, load_net  # noqa: E402
from gpchoreo.music.beatgrid import BeatGrid, read_grid  # noqa: E402
from gpchoreo.music.net_tracker import NET_LAG, hybrid_from  # noqa: E402
from gpchoreo.music.tracking import track_beats  # noqa: E402


def judge(s: dict, est: BeatGrid):
    """(beat F, downbeat F, right) against the human annotation where there is one, else madmom's grid (an
    excerpt: :func:`beats.score_excerpt`)."""
    rel = s["rel"]
    if "start" in s:
        r = score_excerpt(rel, est, s["start"], s["length"])
        fb, fd = r["fb"], r["fd"]
    else:
        ref = read_grid(DATA / HUMAN[rel]) if rel in HUMAN else reference_of(rel)
        fb = mir_eval.beat.f_measure(ref.times, est.times)
        fd = mir_eval.beat.f_measure(ref.downbeats, est.downbeats)
    return fb, fd, fb >= 0.9 and fd >= 0.8


def prepare(songs, net, excerpts=False):
    """Per song (or per excerpt of each song: :func:`beats.excerpt_cuts`) the DSP's grid and info and the
    network's activations."""
    out = []
    for rel, genre, _ in songs:
        y, sr = load_audio(DATA / rel)
        cuts = excerpt_cuts(rel, y.size / sr) if excerpts else [(None, None)]
        for start, length in cuts:
            seg = y if start is None else y[int(round(start * sr)):int(round((start + length) * sr))]
            t0 = time.perf_counter()
            try:
                grid, info = track_beats(seg, sr, return_info=True)
            except GpchoreoError as exc:
                print(f"  {rel} {start}: DSP refused ({exc})")
                continue
            t1 = time.perf_counter()
            act = net.activations(seg, sr)
            t2 = time.perf_counter()
            item = {"rel": rel, "genre": genre, "grid": grid, "info": info, "act": act,
                    "sec_dsp": t1 - t0, "sec_net": t2 - t1}
            if start is not None:
                item.update(start=start, length=length)
            out.append(item)
        print(f"  prepared {rel} (DSP {t1 - t0:.1f} s, net {t2 - t1:.1f} s per piece)", flush=True)
    return out


def variants(s, octave=None, net_w=None, dsp_w=None):
    kw = {k: v for k, v in (("octave_window", octave), ("net_weight", net_w), ("dsp_weight", dsp_w))
          if v is not None}
    lag = lambda g: BeatGrid(g.times + NET_LAG, g.beat_numbers)  # noqa: E731  (as track_beats_net)
    out = {"dsp": s["grid"], "net": lag(decode(s["act"], FPS))}
    bpm = float(s["info"]["tempo"].bpm)
    w = kw.get("octave_window", 1.25)
    out["net@dsp"] = lag(decode(s["act"], FPS, bpm_range=(bpm / w, bpm * w)))
    out["hyb:net"] = hybrid_from(s["act"], s["info"]["features"], s["grid"], s["info"], beats_from="net", **kw)
    out["hyb:dsp"] = hybrid_from(s["act"], s["info"]["features"], s["grid"], s["info"], beats_from="dsp", **kw)
    out["hyb:best"] = hybrid_from(s["act"], s["info"]["features"], s["grid"], s["info"], beats_from="best", **kw)

    return out


def table(prepared, **kw):
    names = None
    rights = {}
    for s in prepared:
        v = variants(s, **kw)
        names = list(v)
        cells = []
        for n in names:
            fb, fd, ok = judge(s, v[n])
            counted = s["rel"] not in DOUBT
            rights.setdefault(n, []).append((ok and counted, counted, fb, fd))
            cells.append(f"{fb:.2f}/{fd:.2f}{'+' if ok else ' '}")
        where = f" {s['start']:5.1f}" if "start" in s else ""
        print(f"  {s['rel'][-32:]:32s}{where} {s['genre']:8s} " + " ".join(f"{c:11s}" for c in cells))
    print("  " + " " * 41 + " ".join(f"{n:11s}" for n in names))
    for n in names:
        r = rights[n]
        print(f"  {n:8s} right {sum(x[0] for x in r)}/{sum(x[1] for x in r)}, medians beat F "
              f"{np.median([x[2] for x in r]):.3f}, downbeat F {np.median([x[3] for x in r]):.3f}")
    return {n: sum(x[0] for x in r) for n, r in rights.items()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--weights", required=True)
    ap.add_argument("--part", choices=("tune", "report"), default="tune")
    ap.add_argument("--grid", action="store_true", help="try the constants on a small grid (TUNE only)")
    ap.add_argument("--octave", type=float, help="the table's octave window (default OCTAVE_WINDOW)")
    ap.add_argument("--net-weight", type=float, help="the table's NET_WEIGHT")
    ap.add_argument("--dsp-weight", type=float, help="the table's DSP_WEIGHT")
    ap.add_argument("--excerpts", action="store_true", help="also every song's excerpts (beats.excerpt_cuts)")
    a = ap.parse_args(argv)
    net = load_net(a.weights)
    songs = TUNE if a.part == "tune" else REPORT
    prepared = prepare(songs, net)
    print(f"== {a.part.upper()}: beat F / downbeat F per variant (+ = right)")
    kw = dict(octave=a.octave, net_w=a.net_weight, dsp_w=a.dsp_weight)
    table(prepared, **kw)
    if a.excerpts:
        exc = prepare(songs, net, excerpts=True)
        print(f"== {a.part.upper()} excerpts: beat F / downbeat F per variant (+ = right)")
        table(exc, **kw)
        prepared = prepared + exc
    if a.grid and a.part == "tune":
        print(f"== grid over {len(prepared)} songs and excerpts: right counts of hyb:net / hyb:dsp / hyb:best")
        for octave in (1.15, 1.25, 1.4):
            for net_w in (0.0, 0.5, 1.0, 2.0):
                for dsp_w in (0.0, 0.5, 1.0):
                    if net_w == dsp_w == 0:
                        continue
                    r = {}
                    for s in prepared:
                        v = variants(s, octave, net_w, dsp_w)
                        for n in ("hyb:net", "hyb:dsp", "hyb:best"):
                            r[n] = r.get(n, 0) + (judge(s, v[n])[2] and s["rel"] not in DOUBT)
                    print(f"  octave {octave:4.2f} net {net_w:3.1f} dsp {dsp_w:3.1f}: "
                          f"{r['hyb:net']:2d} / {r['hyb:dsp']:2d} / {r['hyb:best']:2d}", flush=True)


if __name__ == "__main__":
    main()
