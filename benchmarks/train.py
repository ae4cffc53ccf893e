"""End-to-end training cost: every dance in ../shared/data, and the same corpus repeated 2x and 4x.

Prints, per corpus size: frames, bars, clusters, wall seconds and peak memory (each size runs in
its own process so peak RSS is its own), the cost per frame and an extrapolation to the paper's
640,000 postures. GP-fitting throughput against scikit-learn is in benchmarks/gp.py.

    python benchmarks/train.py [--sizes 1 2 4]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DATA = REPO.parent / "shared" / "data"
PAPER_POSTURES = 640_000


def child(times: int) -> dict:
    from gpchoreo.learn.corpus import load_manifest
    from gpchoreo.body.motion import load_motion
    from gpchoreo.learn.training import train_style

    entries = load_manifest(DATA / "corpus.toml") * times
    frames = sum(load_motion(e.motion).n_frames for e in entries[: len(entries) // times])
    t0 = time.perf_counter()
    style, report = train_style(entries, seed=0)
    seconds = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB -> MiB on Linux
    return {"times": times, "motions": len(entries), "frames": frames * times, "bars": report.n_bars,
            "clusters": style.n_clusters, "seconds": seconds, "peak_mib": peak,
            "left_out": len(report.left_out)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 2, 4])
    ap.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(child(args.child)))
        return 0
    rows = []
    for n in args.sizes:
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
