"""Training cost end to end (the ``gpchoreo train`` command), as ratios and per-frame costs in one run.

Every training below is the real command in its own process, timed from outside:

1. the shared corpus (../shared/data/corpus.toml) on an empty cache, all cores (the cold time);
2. the same with that cache warm and one dance added (its entry removed): only that dance is computed;
3. ``--no-cache --jobs 1`` against ``--no-cache --jobs 2``;
4. a two-worker LocalCluster (processes; ``--dask ADDRESS``) against the pool, with the same bytes;
5. the paper's scale: copies of the shared corpus to >= 640,000 frames, each copy's keys shifted by
   1, 2, 3, ... frames (its song offset with them), so that no two files are the same, with
   ``--no-cache``; then what the randomised PCA and the sampled X-means (the choices beyond 3,000 curve
   samples and 20,000 bars) cost against the exact ones, on that corpus's bar models (read back from
   the style it wrote);
6. the first dance on a fresh numba cache (``NUMBA_CACHE_DIR``) against the next one.

Prints one table and the load average before and after (the machine is shared: ratios measured in one
run are what to compare).

    python benchmarks/train.py [--paper-frames 640000] [--scales 4 --dask-scales 10]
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
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DATA = REPO.parent / "shared" / "data"
SONG = DATA / "songs" / "wavefile_short.mp3"
PAPER_POSTURES = 640_000


def _env(cache: Path | None = None, **extra) -> dict:
    env = dict(os.environ, PYTHONPATH=str(REPO / "src") + os.pathsep + os.environ.get("PYTHONPATH", ""))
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


def _drop_entry(cache: Path, entry_index: int) -> str:
    """Remove the cached bar models of the corpus's ``entry_index``-th motion; its file name."""
    from gpchoreo.body.pose import PoseEncoder
    from gpchoreo.io.cache import ArrayCache
    from gpchoreo.learn.corpus import load_manifest
    from gpchoreo.learn.motion_bars import MOTION_KIND, _file_digest, motion_key
    from gpchoreo.learn.training import N_PHASES

    e = load_manifest(DATA / "corpus.toml")[entry_index]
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
    with np.load(a, allow_pickle=False) as x, np.load(b, allow_pickle=False) as y:
        return [k for k in x.files if k not in y.files or x[k].shape != y[k].shape or not np.array_equal(x[k], y[k])]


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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paper-frames", type=int, default=PAPER_POSTURES)
    ap.add_argument("--scales", type=int, nargs="*", default=[], help="also train these many copies (pool)")
    ap.add_argument("--dask-scales", type=float, nargs="*", default=[],
                    help="also train these multiples of the paper's scale on the LocalCluster")
    args = ap.parse_args(argv)
    import distributed

    load0 = os.getloadavg()
    rows = {}
    tmp = Path(tempfile.mkdtemp(prefix="gpchoreo-train-bench-"))
    try:
        manifest = DATA / "corpus.toml"
        from gpchoreo.learn.corpus import load_manifest
        entries = load_manifest(manifest)
        frames_1x = _frames(e.motion for e in entries)
        jobs = len(os.sched_getaffinity(0))

        cold = _train(manifest, tmp / "cold.npz", cache=tmp / "cacheA")
        shutil.copytree(tmp / "cacheA", tmp / "cacheB")
        lengths = [_frames([e.motion]) for e in entries]
        added = int(np.argsort(lengths)[len(lengths) // 2])            # the median-length dance
        added_name = _drop_entry(tmp / "cacheB", added)
        warm = _train(manifest, tmp / "warm.npz", cache=tmp / "cacheB")
        j1 = _train(manifest, tmp / "j1.npz", "--no-cache", "--jobs", "1", cache=tmp / "none")
        j2 = _train(manifest, tmp / "j2.npz", "--no-cache", "--jobs", "2", cache=tmp / "none")
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                      silence_logs=40) as cluster:
            dask = _train(manifest, tmp / "dask.npz", "--no-cache", "--dask", cluster.scheduler_address,
                          cache=tmp / "none")
            copies = math.ceil(args.paper_frames / frames_1x)
            paper_manifest, paper_frames = write_copies(tmp / "paper", copies)
            paper = _train(paper_manifest, tmp / "paper.npz", "--no-cache", cache=tmp / "none")
            scale_rows = []
            for n in args.scales:
                m, f = write_copies(tmp / f"x{n}", n, first_shift=100)
                scale_rows.append((f"{n}x (pool)", f, _train(m, tmp / f"x{n}.npz", "--no-cache", cache=tmp / "none")))
            for mult in args.dask_scales:
                m, f = write_copies(tmp / f"p{mult}", math.ceil(mult * args.paper_frames / frames_1x), first_shift=200)
                scale_rows.append((f"{mult:g}x paper (Dask)", f,
                                   _train(m, tmp / f"p{mult}.npz", "--no-cache", "--dask", cluster.scheduler_address,
                                          cache=tmp / "none")))
        cost = clustering_cost(tmp / "paper.npz")
        dance_cold, dance_warm = first_dance(tmp)
        same = {name: (tmp / f"{name}.npz").read_bytes() == (tmp / "cold.npz").read_bytes()
                for name in ("warm", "j1", "j2", "dask")}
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
        ("1x --no-cache LocalCluster 2 workers", frames_1x, dask,
         f"{j2 / dask:.2f} of the pool's speed (target >= 0.8), same bytes: {same['dask']}"),
        (f"paper scale ({copies} shifted copies) --no-cache", paper_frames, paper,
         f"target <= 47 us/frame and <= 30 s"),
    ] + [(name, f, s, "") for name, f, s in scale_rows]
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
