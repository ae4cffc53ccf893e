"""Learning figures: the bar GP against scikit-learn, and `gpchoreo train` on the whole corpus (README, Figures).

Makes the README's Figures rows "bar GP fit, gpchoreo vs scikit-learn loop (1590 real bars)", "held-out
frames (every 4th left out), GP prediction error", "`gpchoreo train` on every shared dance" and "... on 2× / 4×
that corpus"::

    python benchmarks/train.py                 # both parts, about 3 minutes
    python benchmarks/train.py --part gp       # the GP rows only, about 1 minute
    python benchmarks/train.py --part corpus --sizes 1 2 4

``--part gp``: "bars" are fixed windows over every real dance in ../shared/data (corpus.toml [[dance]]): 60
frames (one bar at 120 BPM, the dance loops' tempo) for throughput and held-out error, and 56.25-frame bars
(128 BPM, windows starting between frames) to measure how far the FFT path's resampling moves the optimum.
Outputs are the paper's 81 raw channels: positions of センター and both 足ＩＫ, quaternions of 18 bones.

``--part corpus``: per corpus size (the shared corpus repeated 1, 2, 4 times): frames, bars, clusters, wall
seconds and peak memory (each size runs in its own process so peak RSS is its own), the cost per frame and an
extrapolation to the paper's 640,000 postures.
"""
from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import manifest  # noqa: E402
from gpchoreo.body import quat  # noqa: E402
from gpchoreo.body.motion import load_motion  # noqa: E402
from gpchoreo.learn import gp  # noqa: E402

PAPER_POSTURES = 640_000

POS = ["センター", "左足ＩＫ", "右足ＩＫ"]
ROT = ["センター", "下半身", "上半身", "上半身2", "首", "頭", "左肩", "左腕", "左ひじ", "左手首",
       "右肩", "右腕", "右ひじ", "右手首", "左足", "右足", "左足ＩＫ", "右足ＩＫ"]
N_POS = 3 * len(POS)

def channels(m):
    """(n_frames, 81): positions, then quaternions on one continuous hemisphere (w >= 0 at frame 0)."""
    out = []
    for b in POS:
        i = m.bone_index(b)
        out.append(np.zeros((m.n_frames, 3)) if i is None else m.positions[:, i])
    for b in ROT:
        i = m.bone_index(b)
        q = np.tile([0, 0, 0, 1.0], (m.n_frames, 1)) if i is None else quat.hemisphere_continuous(m.quaternions[:, i])
        out.append(q if q[0, 3] >= 0 else -q)
    return np.concatenate(out, axis=1)

def dances():
    """(path, channels) of every real dance motion of the corpus, in its order."""
    for e in manifest():
        yield e.motion, channels(load_motion(e.motion))

def windows(Y, frames_per_bar):
    """Bars of ``frames_per_bar`` (may be fractional) frames: (phases, poses) of the frames inside."""
    out = []
    start = 0.37 if frames_per_bar % 1 else 0.0        # fractional bars start between frames
    while start + frames_per_bar <= Y.shape[0] - 1:
        f = np.arange(int(np.ceil(start)), int(np.ceil(start + frames_per_bar)))
        ph = (f - start) / frames_per_bar
        keep = ph < 1.0
        out.append((ph[keep], Y[f[keep]]))
        start += frames_per_bar
    return out

def moving(bars, tol=1e-6):
    return [(ph, Y) for ph, Y in bars if np.ptp(Y, axis=0).max() > tol]

def sklearn_fit(ph, Z):
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, WhiteKernel, ConstantKernel
    X = np.c_[np.sin(2 * np.pi * ph), np.cos(2 * np.pi * ph)]
    k = ConstantKernel(1.0, "fixed") * RBF(0.5, (1 / 100, 1 / 0.05)) + WhiteKernel(0.1, (1e-6, 10.0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = GaussianProcessRegressor(k, alpha=0.0, random_state=0).fit(X, Z)
    return r.log_marginal_likelihood_value_, 1.0 / r.kernel_.k1.k2.length_scale, r.kernel_.k2.noise_level

def held_out_error(bars, method):
    """Leave frames 3, 7, 11, ... of every bar out, fit on the rest, error of the held-out frames."""
    tr_ph, tr_Y, te_ph, te_Y = [], [], [], []
    for ph, Y in bars:
        test = (np.arange(len(ph)) % 4) == 3
        tr_ph.append(ph[~test]); tr_Y.append(Y[~test])
        te_ph.append(ph[test]); te_Y.append(Y[test])
    t0 = time.perf_counter()
    model = gp.BarGP(method=method).fit(tr_ph, tr_Y)
    fit_s = time.perf_counter() - t0
    pred = [model.predict_one(i, te_ph[i]) for i in range(len(bars))]
    return _errors(pred, te_Y) + (fit_s,)

def _errors(pred, truth):
    P = np.concatenate(pred)
    T = np.concatenate(truth)
    pos = np.linalg.norm((P[:, :N_POS] - T[:, :N_POS]).reshape(len(P), -1, 3), axis=2)
    qp = P[:, N_POS:].reshape(len(P), -1, 4)
    qt = T[:, N_POS:].reshape(len(T), -1, 4)
    ang = np.degrees(quat.angle_between(quat.normalize(qp), qt))
    return float(ang.mean()), float(np.median(ang)), float(pos.mean())

def linear_baseline(bars):
    """Held-out frames from linear interpolation of their neighbours (context for the GP figure)."""
    pred, truth = [], []
    for ph, Y in bars:
        test = (np.arange(len(ph)) % 4) == 3
        P = np.stack([np.interp(ph[test], ph[~test], Y[~test, k]) for k in range(Y.shape[1])], axis=1)
        pred.append(P); truth.append(Y[test])
    return _errors(pred, truth)

def gp_figures(args) -> None:
    """The bar-GP rows: throughput against scikit-learn, the same optimum, FFT resampling, held-out error."""

    t0 = time.perf_counter()
    all_Y = list(dances())
    n_frames = sum(Y.shape[0] for _, Y in all_Y)
    bars = moving([b for _, Y in all_Y for b in windows(Y, 60)])
    odd = moving([b for _, Y in all_Y for b in windows(Y, 30 * 60 / 128 * 4)])
    if args.max_bars:
        bars, odd = bars[:args.max_bars], odd[:args.max_bars]
    print(f"{len(all_Y)} dance motions, {n_frames} frames, loaded in {time.perf_counter() - t0:.1f} s")
    print(f"{len(bars)} moving 60-frame bars (81 outputs); {len(odd)} moving 56.25-frame bars")
    ph_l, Y_l = [b[0] for b in bars], [b[1] for b in bars]

    # -- throughput ----------------------------------------------------------------------------
    timings = {}
    models = {}
    for method in ("auto", "exact"):
        t = time.perf_counter()
        models[method] = gp.BarGP(method=method).fit(ph_l, Y_l)
        timings[method] = time.perf_counter() - t
    m = models["auto"]
    print(f"\n[throughput] gpchoreo BarGP auto (circulant FFT): {timings['auto']:.2f} s for {len(bars)} bars "
          f"= {1e3 * timings['auto'] / len(bars):.2f} ms/bar; converged {m.converged_.mean():.1%}, "
          f"Newton iterations mean {m.n_iter_.mean():.1f}")
    print(f"[throughput] gpchoreo BarGP exact (batched Cholesky): {timings['exact']:.2f} s "
          f"= {1e3 * timings['exact'] / len(bars):.2f} ms/bar")
    dll = np.abs(models["auto"].log_likelihood_ - models["exact"].log_likelihood_)
    print(f"[same optimum] auto vs exact on equally spaced bars: max |dLL| {dll.max():.2e}")

    rng = np.random.default_rng(0)
    sub = rng.choice(len(bars), size=min(args.sklearn_bars, len(bars)), replace=False)
    sk = []
    t = time.perf_counter()
    for i in sub:
        sk.append(sklearn_fit(ph_l[i], gp.standardize(Y_l[i])[0]))
    sk_s = (time.perf_counter() - t) / len(sub)
    sk = np.array(sk)
    ours = m.log_likelihood_[sub]
    d = ours - sk[:, 0]
    rel = np.abs(d) / np.abs(sk[:, 0])
    same = rel < 1e-3
    print(f"[throughput] scikit-learn GaussianProcessRegressor loop: {1e3 * sk_s:.1f} ms/bar on {len(sub)} bars "
          f"-> {sk_s * len(bars):.1f} s extrapolated to {len(bars)} bars")
    print(f"[throughput] RATIO sklearn / gpchoreo auto = {sk_s * len(bars) / timings['auto']:.0f}x; "
          f"sklearn / gpchoreo exact = {sk_s * len(bars) / timings['exact']:.0f}x")
    print(f"[same optimum] gpchoreo vs sklearn, {len(sub)} bars: mean |dLL| per bar {np.abs(d).mean():.3g} "
          f"(median {np.median(np.abs(d)):.2e}); same optimum (rel < 1e-3) on {same.mean():.0%}; "
          f"where not, gpchoreo higher on {np.mean(d[~same] > 0) if (~same).any() else 1:.0%} "
          f"(mean gain {d[~same].mean() if (~same).any() else 0:.2f})")
    if same.any():
        print(f"[same optimum] where same: max |d log lambda| "
              f"{np.abs(np.log(m.lam_[sub][same]) - np.log(sk[same, 1])).max():.2e}, max |d log noise| "
              f"{np.abs(np.log(m.noise_var_[sub][same]) - np.log(sk[same, 2])).max():.2e}")
    print(f"[fitted] median lambda {np.median(m.lam_):.2f} (IQR {np.percentile(m.lam_, 25):.2f}-"
          f"{np.percentile(m.lam_, 75):.2f}), median noise variance {np.median(m.noise_var_):.2e} "
          f"(of unit-RMS outputs)")

    # -- resampling for the FFT path ------------------------------------------------------------
    oph, oY = [b[0] for b in odd], [b[1] for b in odd]
    t = time.perf_counter()
    mf = gp.BarGP(method="fft").fit(oph, oY)
    tf = time.perf_counter() - t
    t = time.perf_counter()
    me = gp.BarGP(method="exact").fit(oph, oY)
    te = time.perf_counter() - t
    pn = np.arange(16) / 16
    cf, ce = mf.predict(pn), me.predict(pn)
    span = np.array([np.ptp(Y, axis=0).max() for Y in oY])
    rel_curve = np.abs(cf - ce).max(axis=(1, 2)) / span
    qa = np.degrees(quat.angle_between(quat.normalize(cf[:, :, N_POS:].reshape(-1, 4)),
                                       quat.normalize(ce[:, :, N_POS:].reshape(-1, 4))))
    print(f"\n[resampling] {len(odd)} bars of 56.25 frames: fft (resampled to n_i equal steps) {tf:.2f} s, "
          f"exact {te:.2f} s ({te / tf:.0f}x slower)")
    print(f"[resampling] optimum shift fft vs exact: |d log lambda| median {np.median(np.abs(np.log(mf.lam_ / me.lam_))):.3f} "
          f"p90 {np.percentile(np.abs(np.log(mf.lam_ / me.lam_)), 90):.3f}; |d log noise| median "
          f"{np.median(np.abs(np.log(mf.noise_var_ / me.noise_var_))):.3f} p90 "
          f"{np.percentile(np.abs(np.log(mf.noise_var_ / me.noise_var_)), 90):.3f}")
    print(f"[resampling] generated 16-phase curves fft vs exact: max diff / bar range median "
          f"{np.median(rel_curve):.3%}, p90 {np.percentile(rel_curve, 90):.3%}; rotation diff mean "
          f"{qa.mean():.3f} deg, p99 {np.percentile(qa, 99):.3f} deg")

    # -- held-out reconstruction ----------------------------------------------------------------
    print(f"\n[held-out] every 4th frame of each 60-frame bar left out ({len(bars)} bars):")
    for method in ("auto", "exact"):
        ang, ang_med, pos, fit_s = held_out_error(bars, method)
        print(f"[held-out] BarGP {method:5s}: rotation error mean {ang:.3f} deg (median {ang_med:.3f}), "
              f"position error mean {pos:.4f} model units  (fit {fit_s:.2f} s)")
    ang, ang_med, pos = linear_baseline(bars)
    print(f"[held-out] linear interpolation of neighbours (baseline): rotation {ang:.3f} deg "
          f"(median {ang_med:.3f}), position {pos:.4f} model units")

def child(times: int) -> dict:
    from gpchoreo.learn.training import train_style

    entries = manifest() * times
    frames = sum(load_motion(e.motion).n_frames for e in entries[: len(entries) // times])
    t0 = time.perf_counter()
    style, report = train_style(entries, seed=0)
    seconds = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB -> MiB on Linux
    return {"times": times, "motions": len(entries), "frames": frames * times, "bars": report.n_bars,
            "clusters": style.n_clusters, "seconds": seconds, "peak_mib": peak,
            "left_out": len(report.left_out)}

def corpus_figures(sizes) -> None:
    """The `gpchoreo train` rows: the whole corpus, and the same repeated, each size in its own process."""
    rows = []
    for n in sizes:
        out = subprocess.run([sys.executable, __file__, "--child", str(n)], capture_output=True, text=True,
                             check=True)
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
    print(f"{'corpus':>7} {'motions':>7} {'frames':>8} {'bars':>6} {'clusters':>8} {'seconds':>8} "
          f"{'us/frame':>8} {'peak MiB':>8}")
    for r in rows:
        print(f"{r['times']:>6}x {r['motions']:>7} {r['frames']:>8} {r['bars']:>6} {r['clusters']:>8} "
              f"{r['seconds']:>8.1f} {1e6 * r['seconds'] / r['frames']:>8.1f} {r['peak_mib']:>8.0f}")
    base = rows[0]
    for r in rows[1:]:
        print(f"{r['times']}x corpus: {r['seconds'] / base['seconds']:.2f}x the time of 1x "
              f"(linear would be {r['times'] / base['times']:.0f}x)")
    per_frame = max(r["seconds"] / r["frames"] for r in rows)
    print(f"the paper's {PAPER_POSTURES:,} postures at the slowest measured rate: "
          f"~{PAPER_POSTURES * per_frame:.0f} s")
    print(f"({base['left_out']} of {base['motions']} motions left out for want of a trustworthy grid)")

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=("gp", "corpus", "all"), default="all")
    ap.add_argument("--sklearn-bars", type=int, default=60, help="bars fitted by the sklearn loop (--part gp)")
    ap.add_argument("--max-bars", type=int, default=0, help="limit the number of bars (0: all; --part gp)")
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 2, 4], help="corpus repeats (--part corpus)")
    ap.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(child(args.child)))
        return 0
    if args.part in ("gp", "all"):
        gp_figures(args)
    if args.part in ("corpus", "all"):
        print("\n== gpchoreo train on the shared corpus" if args.part == "all" else "== gpchoreo train")
        corpus_figures(args.sizes)
    return 0

if __name__ == "__main__":
    sys.exit(main())
