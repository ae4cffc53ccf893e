"""Bar-phase rules tried against madmom's beat 1 on the cases cached by ``phase_cache.py`` (study only).

Run: python benchmarks/phase_tries.py CACHE_DIR

Only the cases where the bar phase has an answer (our beats are madmom's, beat F >= 0.9, and the meters
agree; :func:`phase_study.evaluate`) count: fresh part A songs and excerpts, TUNE songs and excerpts. For
each rule: how many have beat 1 where madmom has it, and how many are wrong with a bar-phase confidence of
0.5 or more (``1 - exp(-lead / PHASE_SCALE)``, the lead of the best position over the runner-up). Then a
small grid over three weights with a leave-one-package-out choice (supertux vs extremetuxracer, TUNE always
in), a learned combination (conditional logit over the bar positions, leave one package out), and how well
a few confidence measures rank the right cases above the wrong ones (AUC).

The cue families: *onset* (low, high, loud: the kick, the backbeat, the level) and *harmony* (the chord and
bass-note changes, on the beat and pushed, and the bar unity of both).
"""

from __future__ import annotations

import itertools
import sys
from pathlib import Path

import numpy as np

import phase_study as S
from gpchoreo.music import meter as M
from gpchoreo.music.confidence import PHASE_SCALE

from phase_study import HARM, ONSET, prof

W = M.PHASE_WEIGHTS


def load_cases(cache: Path) -> list:
    cases = []
    for path in sorted(cache.glob("*.npz")):
        c = S.load(path)
        r = S.evaluate(c)
        if r["target"] is None:
            continue
        c["r"], c["m"], c["tg"] = r, r["meter"], r["target"]
        c["p"], c["F"] = prof(c["sync"], c["m"])
        c["pkg"] = "tune" if c["name"].startswith("T_") else ("etr" if c["group"] == "fresh:etr" else "supertux")
        c["kind"] = ("tune" if c["pkg"] == "tune" else "fresh") + ("-exc" if c["excerpt"] else "-song")
        cases.append(c)
    return cases


def lead(sc: np.ndarray) -> float:
    s = np.sort(sc)
    return float(s[-1] - s[-2])


def weighted(w: dict):
    def pick(c):
        sc = sum(w[k] * c["p"][k] for k in w)
        return sc, lead(sc)
    return pick


def tally(cases: list, pick, label: str) -> None:
    out, names = {}, []
    for c in cases:
        sc, margin = pick(c)
        ok = int(np.argmax(sc)) == c["tg"]
        o = out.setdefault(c["kind"], [0, 0, 0])
        o[0] += ok
        o[1] += 1
        o[2] += (not ok) and (1.0 - np.exp(-margin / PHASE_SCALE)) >= 0.5
        if not ok and (c["pkg"] == "tune" or not c["excerpt"]):
            names.append(c["name"][2:].split("/")[-1] if c["pkg"] != "tune" else c["name"][2:])
    print(f"{label:44s} " + " | ".join(f"{k} {a}/{b} sure-wrong {s}" for k, (a, b, s) in sorted(out.items())))
    tune_wrong = [n for n in names if "/" in n]
    if tune_wrong:
        print(f"{'':44s} TUNE wrong: {tune_wrong}")


def parity(c):
    """4/4: the onset family picks the pair (1, 3) or (2, 4), the harmony family beat 1 within it."""
    if c["m"] != 4:
        return weighted(W)(c)
    on = sum(W[k] * c["p"][k] for k in ONSET)
    ha = sum(W[k] * c["p"][k] for k in HARM)
    pair = on[:2] + on[2:]
    q = int(np.argmax(pair))
    ph = q if ha[q] >= ha[q + 2] else q + 2
    sc = np.full(4, -1.0)
    sc[ph] = 0.0
    return sc, min(abs(pair[0] - pair[1]) / 2, abs(ha[q] - ha[q + 2]))


def high_only(tutti: float):
    """The upper band counts against beat 1 only where it stands above the low band (a backbeat hit);
    a hit in both (min of the two z-scores) counts for it with weight ``tutti``."""
    def pick(c):
        s, m = c["sync"], c["m"]
        zl, zh = M._z(s["low"]), M._z(s["high"])
        total = -M._z(np.maximum(0.0, zh - zl)) + (tutti * M._z(np.minimum(zl, zh)) if tutti else 0.0)
        sc = np.array([total[q::m].mean() for q in range(m)])
        sc = sc + sum(W[k] * c["p"][k] for k in W if k != "high")
        return sc, lead(sc)
    return pick


def high_by_corr(soft: bool):
    """The upper band's weight as far as it is a backbeat in this song: its per-position profile
    anti-correlated with the low band's (hard: -1 or 0; soft: -clip(-rho, 0, 1))."""
    def pick(c):
        rho = np.corrcoef(c["p"]["low"], c["p"]["high"])[0, 1]
        g = float(np.clip(-rho, 0, 1)) if soft else float(rho < 0)
        return weighted(dict(W, high=-g))(c)
    return pick


def gated(cst: float):
    """Each cue's weight times max(0, 1 - cst / F): a cue without per-position contrast does not vote."""
    def pick(c):
        return weighted({k: v * max(0.0, 1 - cst / c["F"][k]) for k, v in W.items()})(c)
    return pick


def clear(keys, add: float, mult: bool):
    """The weights of ``keys`` raised where those cues are clear in this song (F statistic)."""
    def pick(c):
        w = dict(W)
        for k in keys:
            g = max(0.0, 1 - 2.0 / c["F"][k])
            w[k] = w[k] * (1 + add * g) if mult else w[k] + add * g
        return weighted(w)(c)
    return pick


def median_chroma(cases: list) -> None:
    """Per-beat chroma as the median of the frames, not the mean (a drum hit's flat chroma frames must not
    read as a harmony change): recompute the cues and the meter."""
    def pbc(chroma, bounds):
        c = np.stack([np.median(chroma[:, a:max(a + 1, b)], axis=1) for a, b in zip(bounds[:-1], bounds[1:])])
        return c / np.maximum(np.linalg.norm(c, axis=1, keepdims=True), 1e-9)

    saved = M._per_beat_chroma
    M._per_beat_chroma = pbc
    try:
        out = {}
        for c in cases:
            cc = dict(c)
            cc.pop("sync")
            r = S.evaluate(cc)
            o = out.setdefault(c["kind"], [0, 0])
            o[0] += r["target"] is not None and r["off"] == 0
            o[1] += 1
        print(f"{'median chroma per beat (cues and meter)':44s} " + " | ".join(
            f"{k} {a}/{b}" for k, (a, b) in sorted(out.items())))
    finally:
        M._per_beat_chroma = saved


def grid(cases: list) -> None:
    def weights(high, harm, bar):
        w = dict(W, high=-high, bar_unity=bar, bass_bar_unity=bar)
        return {k: v * (harm if k in HARM and k not in M.BAR_CUES else 1.0) for k, v in w.items()}

    pts = list(itertools.product((0.5, 0.75, 1.0), (1.0, 1.5, 2.0), (0.1, 0.2, 0.3, 0.5)))
    res = {}
    for g in pts:
        pick = weighted(weights(*g))
        res[g] = {pkg: np.array([int(np.argmax(pick(c)[0])) == c["tg"] for c in cases if c["pkg"] == pkg])
                  for pkg in ("tune", "supertux", "etr")}
        r = res[g]
        print(f"  upper band -{g[0]:.2f}, harmony x{g[1]:.1f}, bar unity {g[2]:.1f}: TUNE {r['tune'].sum()}/{r['tune'].size}"
              f", supertux {r['supertux'].sum()}/{r['supertux'].size}, etr {r['etr'].sum()}/{r['etr'].size}")
    now = (1.0, 1.0, M.BAR_WEIGHT)
    for held in ("supertux", "etr"):
        other = "etr" if held == "supertux" else "supertux"
        best = max(pts, key=lambda g: (res[g]["tune"].sum() + res[g][other].sum(),
                                       -abs(g[0] - 1) - abs(g[1] - 1) - abs(g[2] - M.BAR_WEIGHT)))
        print(f"  leave {held} out: TUNE + {other} pick {best}; {held} {res[best][held].sum()}/{res[best][held].size}"
              f" (now {res[now][held].sum()})")


def logit(cases: list) -> None:
    keys = list(W)
    w0 = np.array([W[k] for k in keys])
    for c in cases:
        c["X"] = np.stack([c["p"][k] for k in keys], axis=1)

    def fit(train, lam):
        w = w0.copy()
        for _ in range(2000):
            g = -lam * (w - w0)
            for c in train:
                s = c["X"] @ w
                e = np.exp(s - s.max())
                g += c["X"][c["tg"]] - (e / e.sum()) @ c["X"]
            w += 0.05 * g / len(train)
        return w

    def right(w, sub):
        return f"{sum(int(np.argmax(c['X'] @ w)) == c['tg'] for c in sub)}/{len(sub)}"

    tune = [c for c in cases if c["pkg"] == "tune"]
    for lam in (1.0, 0.1):
        for held in ("supertux", "etr"):
            w = fit([c for c in cases if c["pkg"] != held], lam)
            te = [c for c in cases if c["pkg"] == held]
            print(f"  L2 {lam}, {held} left out: {held} {right(w, te)} (now {right(w0, te)}), TUNE {right(w, tune)}; "
                  + ", ".join(f"{k} {v:+.2f}" for k, v in zip(keys, w)))


def auc(cases: list) -> None:
    fresh = [c for c in cases if c["pkg"] != "tune"]
    rows = []
    for c in fresh:
        sc = c["r"]["choice"].phase_scores
        s = np.sort(sc)
        n = c["t"].size // c["m"]
        rows.append((c["r"]["off"] == 0, s[-1] - s[-2], (s[-1] - s[-2]) / max(sc.std(), 1e-9),
                     (s[-1] - s[-2]) * np.sqrt(n), s[-1] - np.median(s)))
    R = np.array(rows, dtype=float)
    ok, bad = R[R[:, 0] == 1], R[R[:, 0] == 0]
    print(f"  fresh ({len(ok)} right, {len(bad)} wrong): " + ", ".join(
        f"{name} {np.mean(bad[:, j][:, None] < ok[:, j][None, :]):.3f}"
        for j, name in ((1, "lead (now)"), (2, "lead / sd of the scores"), (3, "lead x sqrt(bars)"),
                        (4, "best minus median"))))


def main(argv=None):
    cache = Path((argv or sys.argv[1:])[0])
    cases = load_cases(cache)
    print({k: sum(c["kind"] == k for c in cases) for k in ("fresh-song", "fresh-exc", "tune-song", "tune-exc")},
          "cases with an answer")
    tally(cases, weighted(W), "now (PHASE_WEIGHTS)")
    tally(cases, weighted({k: W[k] for k in ONSET}), "onset family only")
    tally(cases, weighted({k: W[k] for k in HARM}), "harmony family only")
    for h in (1.5, 2.0, 3.0):
        tally(cases, weighted({k: v * (h if k in HARM else 1.0) for k, v in W.items()}), f"harmony x{h}")
    for bw in (0.2, 0.5, 1.0):
        tally(cases, weighted(dict(W, bar_unity=bw, bass_bar_unity=bw)), f"bar unity weight {bw}")
    for cst in (0.5, 1.0, 1.5):
        tally(cases, gated(cst), f"weights x max(0, 1 - {cst}/F)")
    tally(cases, parity, "parity (onsets the pair, harmony 1 vs 3)")
    for tw in (0.0, 0.25, 0.5, 1.0):
        tally(cases, high_only(tw), f"upper band only above the low, tutti {tw}")
    tally(cases, high_by_corr(False), "upper band weight by backbeat, hard")
    tally(cases, high_by_corr(True), "upper band weight by backbeat, soft")
    for add in (0.2, 0.5, 1.0):
        tally(cases, clear(M.BAR_CUES, add, False), f"bar unity + {add} x clarity")
    for add in (0.5, 1.0):
        tally(cases, clear(HARM, add, True), f"harmony x (1 + {add} x clarity)")
    median_chroma(cases)
    print("grid (every point), then leave one package out:")
    grid(cases)
    print("learned combination (conditional logit, L2 toward PHASE_WEIGHTS), leave one package out:")
    logit(cases)
    print("bar-phase confidence measures, AUC (right above wrong):")
    auc(cases)
    return 0


if __name__ == "__main__":
    sys.exit(main())
