"""Bar-phase study on the cases cached by ``phase_cache.py``: which beat we call beat 1 against madmom's.

Run: python benchmarks/phase_study.py CACHE_DIR [--cues] [--families] [--madmom] [--only NAME ...]

For every cached case (fresh part A songs and excerpts, TUNE songs and excerpts) it recomputes the
per-beat cues from the cached features (:func:`gpchoreo.music.meter.beat_sync`) and the meter and bar
phase (:func:`gpchoreo.music.meter.infer_meter_phase`), and compares them with madmom's: the meter, and
where our beats are madmom's (beat F >= 0.9) and the meters agree, how many beats our beat 1 is after
madmom's (0 = right), the phase margin and the bar-phase confidence. ``--cues`` prints, per case, the mean
z-score of each cue at each position of madmom's bar (position 1 = madmom's beat 1), and each cue's weighted
contribution to the phase score there. ``--families`` prints, per case, the phase score of the onset family
(low, high, loud) and of the harmony family (chord and bass-note changes, bar unity) at each position of
madmom's bar. ``--madmom`` prints, per fresh song whose beats are madmom's, where madmom's downbeats fall
among our beats (index mod meter from our beat 1) and how often that moves: whether madmom's bar is one
phase over the song. ``--warn`` counts, for a few bar-phase thresholds (the doubt line of
:data:`gpchoreo.music.confidence.PHASE_WEAK`), how many wrong and right cases fall below. ``phase_plot.py`` draws one case; ``phase_tries.py`` scores the rules tried.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from types import SimpleNamespace

import mir_eval
import numpy as np

from gpchoreo.music import meter as M
from gpchoreo.music.confidence import PHASE_SCALE

BEAT_OK = 0.9
ONSET = ("low", "high", "loud")
HARM = ("change", "change_pushed", "bass_change", "bass_change_pushed", "bar_unity", "bass_bar_unity")


def load(path: Path) -> dict:
    z = np.load(path, allow_pickle=False)
    feat = SimpleNamespace(onset=z["onset"], low=z["low"], high=z["high"], chroma=z["chroma"], bass=z["bass"],
                           rms=z["rms"], fps=float(z["fps"]))
    name = path.stem.replace("__", "/")
    return {"name": name, "group": str(z["group"]), "t": z["t"], "meter": int(z["meter"]),
            "ref_meter": int(z["ref_meter"]), "ref_t": z["ref_t"], "ref_d": z["ref_d"], "feat": feat,
            "excerpt": "@" in name}


def evaluate(c: dict, choose=None) -> dict:
    """Our meter and phase (``choose(sync) -> MeterChoice``, default infer_meter_phase) against madmom's."""
    if "sync" not in c:
        c["sync"] = M.beat_sync(c["feat"], c["t"])
    ch = (choose or M.infer_meter_phase)(c["sync"])
    t, m = c["t"], ch.meter
    bf = mir_eval.beat.f_measure(c["ref_t"], t)
    out = {"meter": m, "phase": ch.phase, "bf": bf, "choice": ch,
           "conf": float(1.0 - np.exp(-ch.phase_margin / PHASE_SCALE)), "target": None}
    if bf >= BEAT_OK and m == c["ref_meter"] and c["ref_d"].size >= 2:
        f = [mir_eval.beat.f_measure(c["ref_d"], t[p::m]) for p in range(m)]
        out["target"] = int(np.argmax(f))
        out["off"] = (ch.phase - out["target"]) % m
        out["df"] = f[ch.phase]
    return out


def prof(sync: dict, m: int):
    """Per cue: (m,) mean z-score at each position of our bar (0 = our beat 1), and its F statistic."""
    cues = {k: sync[k] for k in M.PHASE_WEIGHTS if k not in M.BAR_CUES}
    cues["bar_unity"] = M.bar_unity(sync["chroma"], m)
    cues["bass_bar_unity"] = M.bar_unity(sync["bass_chroma"], m)
    z = {k: M._z(x) for k, x in cues.items()}
    return ({k: np.array([x[q::m].mean() for q in range(m)]) for k, x in z.items()},
            {k: M.f_statistic(x, m) for k, x in z.items()})


def cue_profile(c: dict, m: int, target: int) -> dict:
    """Per cue: (m,) mean z-score at each position of madmom's bar (0 = madmom's beat 1)."""
    return {k: np.roll(v, -target) for k, v in prof(c["sync"], m)[0].items()}


def families(c: dict, r: dict) -> str:
    m, tg = r["meter"], r["target"]
    p = cue_profile(c, m, tg)
    fm = lambda keys: " ".join(f"{v:+.2f}" for v in sum(M.PHASE_WEIGHTS[k] * p[k] for k in keys))
    return f"\n      onset family [{fm(ONSET)}]  harmony family [{fm(HARM)}]"


def madmom_positions(c: dict, r: dict) -> str:
    t, m = c["t"], r["meter"]
    d = c["ref_d"]
    if d.size == 0:
        return ""
    j = np.argmin(np.abs(t[None, :] - d[:, None]), axis=1)
    pos = (j[np.abs(t[j] - d) < 0.07] - r["phase"]) % m
    hist = np.bincount(pos, minlength=m) / max(pos.size, 1)
    return ("\n      madmom's downbeats at our beat " + " ".join(f"{q + 1}:{h:.2f}" for q, h in enumerate(hist))
            + f", moving {int(np.sum(np.diff(pos) != 0))} times over {pos.size} bars")


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("cache", type=Path)
    ap.add_argument("--cues", action="store_true")
    ap.add_argument("--families", action="store_true")
    ap.add_argument("--madmom", action="store_true")
    ap.add_argument("--warn", action="store_true")
    ap.add_argument("--only", nargs="*")
    a = ap.parse_args(argv)
    cases = [load(p) for p in sorted(a.cache.glob("*.npz"))]
    if a.only:
        cases = [c for c in cases if any(o in c["name"] for o in a.only)]
    tally, rows = {}, []
    for c in cases:
        r = evaluate(c)
        kind = ("fresh" if c["name"].startswith("A_") else "tune") + (" excerpts" if c["excerpt"] else " songs")
        tl = tally.setdefault(kind, {"n": 0, "meter": 0, "phase_n": 0, "phase_ok": 0, "wrong_sure": 0})
        tl["n"] += 1
        tl["meter"] += r["meter"] == c["ref_meter"]
        line = f"{c['name'][:52]:52s} m {r['meter']}/{c['ref_meter']} bF {r['bf']:.2f}"
        if r["target"] is not None:
            rows.append((kind, r["off"] == 0, r["conf"]))
            tl["phase_n"] += 1
            tl["phase_ok"] += r["off"] == 0
            tl["wrong_sure"] += r["off"] != 0 and r["conf"] >= 0.5
            line += f" off {r['off']} dF {r['df']:.2f} conf {r['conf']:.2f}"
            if a.madmom and not c["excerpt"] and c["name"].startswith("A_"):
                line += madmom_positions(c, r)
            if a.families:
                line += families(c, r)
            if a.cues:
                prof = cue_profile(c, r["meter"], r["target"])
                line += "\n" + "\n".join(
                    f"      {k:20s} " + " ".join(f"{v:+.2f}" for v in prof[k])
                    + f"   w {M.PHASE_WEIGHTS[k]:+.2f} -> " + " ".join(f"{M.PHASE_WEIGHTS[k] * v:+.2f}" for v in prof[k])
                    for k in prof)
        print(line)
    for k, tl in tally.items():
        print(f"{k}: {tl['n']} cases, meter as madmom's {tl['meter']}; bar phase answerable {tl['phase_n']}, "
              f"beat 1 right {tl['phase_ok']}, wrong with confidence >= 0.5: {tl['wrong_sure']}")
    if a.warn:
        for thr in (0.25, 0.35, 0.5, 0.6):
            print(f"bar phase below {thr}: " + " | ".join(
                f"{k} wrong {sum(not ok and cf < thr for kk, ok, cf in rows if kk == k)}/"
                f"{sum(not ok for kk, ok, _ in rows if kk == k)}, right {sum(ok and cf < thr for kk, ok, cf in rows if kk == k)}/"
                f"{sum(ok for kk, ok, _ in rows if kk == k)}" for k in tally))
    return 0


if __name__ == "__main__":
    sys.exit(main())
