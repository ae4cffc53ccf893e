"""Learning figures: the bar GP against scikit-learn, and `gpchoreo train` at every scale (README, Figures).

Makes the README's Figures rows "bar GP fit, gpchoreo vs scikit-learn loop (1590 real bars)", "held-out
frames (every 4th left out), GP prediction error", and the table of "Training at scale"::

    python benchmarks/train.py                 # both parts, about 2 minutes
    python benchmarks/train.py --part gp       # the GP rows only, about 1 minute
    python benchmarks/train.py --part corpus   # the training rows only, about 1 minute on a quiet machine

``--part gp``: "bars" are fixed windows over every real dance in ../shared/data (corpus.toml [[dance]]): 60
frames (one bar at 120 BPM, the dance loops' tempo) for throughput and held-out error, and 56.25-frame bars
(128 BPM, windows starting between frames) to measure how far the FFT path's resampling moves the optimum.
Outputs are the paper's 81 raw channels: positions of センター and both 足ＩＫ, quaternions of 18 bones.

``--part corpus``: the cost of training end to end (the ``gpchoreo train`` command, each run in its own
process, timed from outside), as ratios and per-frame costs in one run:

1. the shared corpus on an empty cache, all cores (the cold time);
2. the same with that cache warm and one dance added (its entry removed): only that dance is computed;
3. ``--no-cache --jobs 1`` against ``--no-cache --jobs 2``;
4. a two-worker LocalCluster (processes; ``--dask ADDRESS``) against the pool, with the same bytes: its first
   run (the workers import gpchoreo and its libraries) and the next one;
5. the paper's scale: copies of the shared corpus to >= 640,000 frames, each copy's keys shifted by
   1, 2, 3, ... frames (its song offset with them), so that no two files are the same, with
   ``--no-cache``, on all cores and with ``--jobs 1``; then what the randomised PCA and the sampled X-means (the choices beyond 3,000 curve
   samples and 20,000 bars) cost against the exact ones, on that corpus's bar models (read back from
   the style it wrote); ``--scales`` / ``--dask-scales`` add larger corpora (the README's table);
6. the first dance on a fresh numba cache (``NUMBA_CACHE_DIR``) against the next one.
7. rows 1-3 again on ``--growth`` (default 4) shifted copies of the shared corpus, a creator's folder of a
   hundred dances: at 1x the fixed cost of a run (about 1.5 s) dominates both ratios.

It prints the load average before and after: the machine is shared, and ratios measured in one run are what
to compare. Rows 1-3, 5 and 7 are the fastest of ``--repeat`` (default 3) runs taken in turns, row 4 of as
many fresh clusters (see ``_rounds``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import DATA, REPO, WAVEFILE_SONG as SONG, manifest  # noqa: E402

# This checkout's gpchoreo for this process, the commands it runs and the LocalCluster's workers (which inherit
# os.environ): without it they ran the installed copy, and a run compared one copy's code with another's.
sys.path.insert(0, str(REPO / "src"))
os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO / "src"), os.environ.get("PYTHONPATH")) if p)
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

#: The environment before any LocalCluster: starting one sets OPENBLAS_NUM_THREADS=1 and MALLOC_TRIM_THRESHOLD_=65536
#: in this process (for its workers), and every command started after it inherited them.
_ENV0 = dict(os.environ)


def _env(cache: Path | None = None, **extra) -> dict:
    env = dict(_ENV0)
    if cache is not None:
        env["XDG_CACHE_HOME"] = str(cache)
    env.update({k: str(v) for k, v in extra.items()})
    return env


def _train(manifest: Path, out: Path, *args, cache: Path) -> float:
    """Wall seconds of ``gpchoreo train MANIFEST -o OUT ARGS`` in a fresh process."""
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "gpchoreo", "train", str(manifest), "-o", str(out), "-q", *args],
                   env=_env(cache), check=True, capture_output=True, text=True)
    return time.perf_counter() - t


def _frames(paths) -> int:
    from gpchoreo.io.vmd import read_vmd
    return sum(read_vmd(p).n_frames for p in paths)


def _toml(value) -> str:
    return json.dumps(value, ensure_ascii=False)


def write_copies(folder: Path, copies: int, first_shift: int = 1) -> tuple[Path, int]:
    """``copies`` copies of the shared corpus, copy c's keys ``first_shift + c`` frames later; its manifest.

    Returns the manifest and the corpus's frame count.
    """
    import dataclasses

    from gpchoreo.io.vmd import read_vmd, write_vmd
    from gpchoreo.learn.corpus import load_manifest

    entries = load_manifest(DATA / "corpus.toml")
    tables, motions = [], []
    for c in range(copies):
        shift = first_shift + c
        for k, e in enumerate(entries):
            vmd = read_vmd(e.motion)
            for name in ("bone_keys", "morph_keys", "camera_keys", "light_keys", "shadow_keys"):
                keys = getattr(vmd, name).copy()
                keys["frame"] += shift
                setattr(vmd, name, keys)
            vmd.show_ik_keys = [dataclasses.replace(s, frame=s.frame + shift) for s in vmd.show_ik_keys]
            out = folder / f"copy{c}" / f"{k:02d}_{e.motion.name}"
            out.parent.mkdir(parents=True, exist_ok=True)
            write_vmd(vmd, out)
            motions.append(out)
            lines = ["[[dance]]", f"id = {_toml(f'{e.dance_id}-{c}-{k}')}", f"motions = [{_toml(str(out))}]"]
            for field, value in (("audio", e.audio), ("beats", e.beats)):
                if value is not None:
                    lines.append(f"{field} = {_toml(str(value))}")
            if e.audio is not None or e.beats is not None:
                lines.append(f"audio_start_frame = {e.audio_start_frame + shift}")
            if e.bpm is not None:
                lines.append(f"bpm = {e.bpm!r}")
            if e.offset is not None:
                lines.append(f"offset = {e.offset + shift / 30.0!r}")
            if e.meter is not None:
                lines.append(f"meter = {e.meter}")
            for field, value in e.credit.items():
                lines.append(f"{field} = {_toml(value)}")
            tables.append("\n".join(lines))
    manifest = folder / "corpus.toml"
    manifest.write_text("\n\n".join(tables) + "\n", encoding="utf-8")
    return manifest, _frames(motions)


def _drop_entry(cache: Path, entry_index: int, manifest_path: Path = DATA / "corpus.toml") -> str:
    """Remove the cached bar models of the manifest's ``entry_index``-th motion; its file name."""
    from gpchoreo.body.pose import PoseEncoder
    from gpchoreo.io.cache import ArrayCache
    from gpchoreo.learn.corpus import load_manifest
    from gpchoreo.learn.motion_bars import MOTION_KIND, _file_digest, motion_key
    from gpchoreo.learn.training import N_PHASES

    e = load_manifest(manifest_path)[entry_index]
    song = e.beats if e.beats is not None else e.audio
    key = motion_key(e, _file_digest(e.motion), PoseEncoder().get_config(), N_PHASES,
                     _file_digest(song) if song is not None else None)
    ArrayCache(cache / "gpchoreo").path(MOTION_KIND, key).unlink()
    return e.motion.name


def _ari(a: np.ndarray, b: np.ndarray) -> float:
    """Adjusted Rand index of two labelings."""
    _, ia = np.unique(a, return_inverse=True)
    _, ib = np.unique(b, return_inverse=True)
    table = np.zeros((ia.max() + 1, ib.max() + 1))
    np.add.at(table, (ia, ib), 1)
    pairs = lambda x: float(np.sum(x * (x - 1) / 2))   # noqa: E731
    n = pairs(np.array([len(a)]))
    both, ra, rb = pairs(table), pairs(table.sum(1)), pairs(table.sum(0))
    expected = ra * rb / n
    return (both - expected) / (0.5 * (ra + rb) - expected)


def clustering_cost(style_path: Path, seed: int = 0) -> dict:
    """The randomised PCA and the sampled X-means against the exact ones, on a style's bar models.

    The features are the style's member curves (stored as float16) over its feature scale, as
    train_style builds them from its float64 curves; both ways see the same features.
    """
    import gpchoreo.learn.training as T
    from gpchoreo.learn.style import load_style

    st = load_style(style_path)
    curves = np.asarray(st.member_curves, dtype=np.float64)
    feats = (curves / st.feature_scale).reshape(len(curves), -1)
    out = {"bars": int(len(feats))}

    def run(exact_size, sample):
        T.PCA_EXACT_SIZE, T.CLUSTER_SAMPLE = exact_size, sample
        t = time.perf_counter()
        red = T._pca(feats)
        t_pca = time.perf_counter() - t
        labels, _ = T._cluster(red, 64, seed)
        t_all = time.perf_counter() - t
        sse = sum(float(((feats[labels == k] - feats[labels == k].mean(0)) ** 2).sum()) for k in np.unique(labels))
        return labels, t_pca, t_all, sse, red.shape[1]

    saved = T.PCA_EXACT_SIZE, T.CLUSTER_SAMPLE
    try:
        exact = run(10 ** 9, 10 ** 9)
        rand = run(0, 10 ** 9)
        half = run(0, len(feats) // 2)
    finally:
        T.PCA_EXACT_SIZE, T.CLUSTER_SAMPLE = saved
    for name, r in (("exact", exact), ("randomised", rand), ("sampled", half)):
        out[name] = {"pca_s": r[1], "cluster_s": r[2], "clusters": int(len(np.unique(r[0]))), "components": r[4],
                     "sse_vs_exact": r[3] / exact[3], "ari_vs_exact": _ari(r[0], exact[0])}
    return out


def _differ(a: Path, b: Path) -> list:
    """Arrays (and metadata fields) of two style files that differ."""
    with np.load(a, allow_pickle=False) as x, np.load(b, allow_pickle=False) as y:
        out = [k for k in x.files if k not in y.files or x[k].shape != y[k].shape or not np.array_equal(x[k], y[k])]
        if "metadata" in out:
            mx, my = (json.loads(z["metadata"].tobytes()) for z in (x, y))
            out += [f"metadata.{k}: {str(mx.get(k))[:200]} vs {str(my.get(k))[:200]}" for k in mx if mx.get(k) != my.get(k)]
    return out


def first_dance(folder: Path) -> tuple[float, float]:
    """Wall seconds of a dance on a fresh numba cache, then of the next one on the same cache."""
    times = []
    env = _env(NUMBA_CACHE_DIR=folder / "numba")
    for i in range(2):
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "gpchoreo", "dance", str(SONG), "-o", str(folder / f"d{i}.vmd"), "-q"],
                       env=env, check=True, capture_output=True)
        times.append(time.perf_counter() - t)
    return times[0], times[1]


def _rounds(folder: Path, manifest: Path, added: int, repeat: int, cache_prefix: str) -> dict:
    """The cold, warm + 1 dance, ``--jobs 1`` and ``--jobs 2`` runs, ``repeat`` times in turn; the fastest of each.

    The host is shared and its speed swings by up to 2x within minutes (the same run took 5.5 and 9.3 s),
    so one run of each compares two moments as much as two settings. Taking turns spreads a slow spell
    over all four, and the fastest of several runs, as ``timeit`` reports, is the one least disturbed.
    Every run's style is compared with the first cold one's (``same``: False if any differs).
    """
    out = {k: math.inf for k in ("cold", "warm", "j1", "j2")}
    same = {k: True for k in ("warm", "j1", "j2")}
    for r in range(repeat):
        cold_cache = folder / f"{cache_prefix}-cacheA{r}"
        out["cold"] = min(out["cold"], _train(manifest, folder / f"cold{r}.npz", cache=cold_cache))
        shutil.copytree(cold_cache, folder / f"{cache_prefix}-cacheB{r}")
        out["added"] = _drop_entry(folder / f"{cache_prefix}-cacheB{r}", added, manifest)
        out["warm"] = min(out["warm"], _train(manifest, folder / "warm.npz", cache=folder / f"{cache_prefix}-cacheB{r}"))
        for j in ("1", "2"):
            out[f"j{j}"] = min(out[f"j{j}"], _train(manifest, folder / f"j{j}.npz", "--no-cache", "--jobs", j,
                                                    cache=folder / "none"))
        first = (folder / "cold0.npz").read_bytes()
        for name in same:
            same[name] &= (folder / f"{name}.npz").read_bytes() == first
        same["warm"] &= (folder / f"cold{r}.npz").read_bytes() == first
    shutil.copyfile(folder / "cold0.npz", folder / "cold.npz")
    out["same"] = same
    return out


def growth_figures(folder: Path, copies: int, repeat: int) -> dict:
    """The warm re-train and the --jobs ratio on ``copies`` shifted copies of the shared corpus.

    On the shared corpus alone (29 motions, 3-4 s cold) about 1.5 s of every run is fixed cost (start-up,
    imports, forking the pool, PCA, X-means, the write), so the 1x ratios measure that more than what adding
    a dance or a core buys; on a corpus of a creator's folder of a hundred dances they measure the latter.
    """
    manifest, frames = write_copies(folder, copies, first_shift=300)
    from gpchoreo.learn.corpus import load_manifest
    lengths = [_frames([e.motion]) for e in load_manifest(manifest)]
    out = _rounds(folder, manifest, int(np.argsort(lengths)[len(lengths) // 2]), repeat, cache_prefix="growth")
    out["frames"] = frames
    out["same_warm"] = out["same"]["warm"]
    out["same_j2"] = out["same"]["j1"] and out["same"]["j2"]
    return out


def corpus_figures(args) -> None:
    """The training rows (see the module docstring), printed as one table."""
    import distributed

    load0 = os.getloadavg()
    rows = {}
    tmp = Path(tempfile.mkdtemp(prefix="gpchoreo-train-bench-"))
    try:
        corpus = DATA / "corpus.toml"
        entries = manifest()
        frames_1x = _frames(e.motion for e in entries)
        jobs = len(os.sched_getaffinity(0))

        lengths = [_frames([e.motion]) for e in entries]
        added = int(np.argsort(lengths)[len(lengths) // 2])            # the median-length dance
        rounds = _rounds(tmp, corpus, added, args.repeat, cache_prefix="1x")
        cold, warm, j1, j2, added_name = (rounds[k] for k in ("cold", "warm", "j1", "j2", "added"))
        dask = dask2 = math.inf
        for r in range(args.repeat):
            with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                          silence_logs=40) as cluster:
                # the first run's workers import gpchoreo and its libraries; a cluster serves many runs
                dask = min(dask, _train(corpus, tmp / "dask.npz", "--no-cache", "--dask", cluster.scheduler_address,
                                        cache=tmp / "none"))
                dask2 = min(dask2, _train(corpus, tmp / "dask2.npz", "--no-cache", "--dask",
                                          cluster.scheduler_address, cache=tmp / "none"))
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                      silence_logs=40) as cluster:
            copies = math.ceil(args.paper_frames / frames_1x)
            paper_manifest, paper_frames = write_copies(tmp / "paper", copies)
            paper = paper_j1 = math.inf
            for r in range(args.repeat):    # in turns, as the 1x rows (_rounds)
                paper = min(paper, _train(paper_manifest, tmp / "paper.npz", "--no-cache", cache=tmp / "none"))
                paper_j1 = min(paper_j1, _train(paper_manifest, tmp / "paper_j1.npz", "--no-cache", "--jobs", "1",
                                                cache=tmp / "none"))
            same_paper = (tmp / "paper.npz").read_bytes() == (tmp / "paper_j1.npz").read_bytes()
            scale_rows = []
            for n in args.scales:
                m, f = write_copies(tmp / f"x{n}", n, first_shift=100)
                scale_rows.append((f"{n}x (pool)", f, _train(m, tmp / f"x{n}.npz", "--no-cache", cache=tmp / "none")))
            for mult in args.dask_scales:
                m, f = write_copies(tmp / f"p{mult}", math.ceil(mult * args.paper_frames / frames_1x), first_shift=200)
                scale_rows.append((f"{mult:g}x paper (Dask)", f,
                                   _train(m, tmp / f"p{mult}.npz", "--no-cache", "--dask", cluster.scheduler_address,
                                          cache=tmp / "none")))
        growth = growth_figures(tmp / "growth", args.growth, args.repeat) if args.growth else None
        cost = clustering_cost(tmp / "paper.npz")
        dance_cold, dance_warm = first_dance(tmp)
        same = {name: (tmp / f"{name}.npz").read_bytes() == (tmp / "cold.npz").read_bytes()
                for name in ("warm", "j1", "j2", "dask", "dask2")}
        same = {k: v and rounds["same"].get(k, True) for k, v in same.items()}
        for name in [n for n, ok in same.items() if not ok]:
            print(f"{name}: arrays that differ from the cold run's: {_differ(tmp / f'{name}.npz', tmp / 'cold.npz')}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    load1 = os.getloadavg()

    us = lambda s, f: 1e6 * s / f   # noqa: E731
    print(f"load average before {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, after {load1[0]:.2f} {load1[1]:.2f} "
          f"{load1[2]:.2f}; {jobs} cores")
    print(f"{'run':<44} {'frames':>9} {'seconds':>8} {'us/frame':>9}  result")
    table = [
        ("1x cold cache, all cores", frames_1x, cold, ""),
        (f"1x warm cache + 1 dance ({added_name})", frames_1x, warm,
         f"{warm / cold:.1%} of cold (target <= 15%), same bytes: {same['warm']}"),
        ("1x --no-cache --jobs 1", frames_1x, j1, f"same bytes: {same['j1']}"),
        ("1x --no-cache --jobs 2", frames_1x, j2,
         f"{j1 / j2:.2f}x as fast as --jobs 1 (target >= 1.7), same bytes: {same['j2']}"),
        ("1x --no-cache LocalCluster 2 workers, 1st run", frames_1x, dask,
         f"{j2 / dask:.2f} of the pool's speed (target >= 0.8), same bytes: {same['dask']}"),
        ("1x --no-cache LocalCluster, next run", frames_1x, dask2,
         f"{j2 / dask2:.2f} of the pool's speed (workers warm), same bytes: {same['dask2']}"),
        (f"paper scale ({copies} shifted copies) --no-cache", paper_frames, paper,
         f"target <= 47 us/frame and <= 30 s"),
        ("paper scale --no-cache --jobs 1", paper_frames, paper_j1,
         f"all cores {paper_j1 / paper:.2f}x as fast, same bytes: {same_paper}"),
    ] + [(name, f, s, "") for name, f, s in scale_rows]
    if growth:
        n, f, g = args.growth, growth["frames"], growth
        table += [
            (f"{n}x cold cache, all cores", f, g["cold"], ""),
            (f"{n}x warm cache + 1 dance ({g['added']})", f, g["warm"],
             f"{g['warm'] / g['cold']:.1%} of cold, same bytes: {g['same_warm']}"),
            (f"{n}x --no-cache --jobs 1", f, g["j1"], ""),
            (f"{n}x --no-cache --jobs 2", f, g["j2"],
             f"{g['j1'] / g['j2']:.2f}x as fast as --jobs 1, same bytes: {g['same_j2']}"),
        ]
    for name, f, s, note in table:
        print(f"{name:<44} {f:>9} {s:>8.1f} {us(s, f):>9.1f}  {note}")
    print(f"first dance ({SONG.name}): fresh numba cache {dance_cold:.1f} s, next {dance_warm:.1f} s: "
          f"{dance_cold / dance_warm:.2f}x (target <= 1.5)")
    print(f"clustering the paper-scale corpus's {cost['bars']} bar models (features from the style's float16 curves):")
    for name in ("exact", "randomised", "sampled"):
        c = cost[name]
        what = {"exact": "exact PCA, X-means on all (the default here)", "randomised": "randomised PCA, X-means on all",
                "sampled": "randomised PCA, X-means on half, rest assigned"}[name]
        print(f"  {what:<52} PCA {c['pca_s']:5.1f} s, total {c['cluster_s']:5.1f} s, {c['components']} components, "
              f"{c['clusters']} clusters, SSE {c['sse_vs_exact']:.3f}x exact, ARI vs exact {c['ari_vs_exact']:.3f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=("gp", "corpus", "all"), default="all")
    ap.add_argument("--sklearn-bars", type=int, default=60, help="bars fitted by the sklearn loop (--part gp)")
    ap.add_argument("--max-bars", type=int, default=0, help="limit the number of bars (0: all; --part gp)")
    ap.add_argument("--paper-frames", type=int, default=PAPER_POSTURES, help="frames of the paper-scale corpus")
    ap.add_argument("--scales", type=int, nargs="*", default=[], help="also train these many copies (pool)")
    ap.add_argument("--growth", type=int, default=4,
                    help="the warm re-train and --jobs rows also on this many copies (0: not)")
    ap.add_argument("--repeat", type=int, default=3,
                    help="runs of each 1x and growth row, taken in turns; the fastest is shown (default 3)")
    ap.add_argument("--dask-scales", type=float, nargs="*", default=[],
                    help="also train these multiples of the paper's scale on the LocalCluster")
    args = ap.parse_args(argv)
    if args.part in ("gp", "all"):
        gp_figures(args)
    if args.part in ("corpus", "all"):
        print("\n== gpchoreo train at every scale" if args.part == "all" else "== gpchoreo train")
        corpus_figures(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
