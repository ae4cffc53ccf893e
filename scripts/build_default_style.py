"""Rebuild the built-in default style from the shared corpus.

Only motions whose terms allow redistributing derived data (``derivatives_ok = true`` in
``../shared/data/corpus.toml``) are used, so the trained style may ship inside the package.

Usage::

    python scripts/build_default_style.py [--data ../shared/data] [-o src/gpchoreo/styles/default.npz]
    python scripts/build_default_style.py --face-only     # relearn only the face (metadata "face"), arrays untouched

Training learns the face too (:mod:`gpchoreo.learn.face_stats`); ``--face-only`` adds it to the style already built
(the bar models and so the dances' bodies stay byte for byte what they were).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    from gpchoreo.learn.corpus import load_manifest
    from gpchoreo.learn.style import save_style
    from gpchoreo.learn.training import train_style

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=REPO.parent / "shared" / "data")
    ap.add_argument("-o", "--output", type=Path, default=REPO / "src" / "gpchoreo" / "styles" / "default.npz")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--mirror", action=argparse.BooleanOptionalAction, default=False,
                    help="also learn the mirror image of every bar (default off)")
    ap.add_argument("--face-only", action="store_true",
                    help="keep the style's bar models and relearn its face from the same motions")
    args = ap.parse_args(argv)

    entries = [e for e in load_manifest(args.data / "corpus.toml") if e.derivatives_ok]
    t0 = time.perf_counter()
    if args.face_only:
        from gpchoreo.learn.face_stats import learn_face_stats_from_files
        from gpchoreo.learn.style import load_style
        style = load_style(args.output)
        face = learn_face_stats_from_files(e.motion for e in entries)
        style.metadata["face"] = face.to_metadata()
        save_style(style, args.output)
        print(f"face from {face.n_dances} dances: {face}")
        print(f"wrote {args.output} in {time.perf_counter() - t0:.1f} s")
        return 0
    style, report = train_style(entries, seed=args.seed, mirror=args.mirror)
    style.metadata["name"] = "gpchoreo default"
    style.metadata["description"] = ("Trained by scripts/build_default_style.py on the shared corpus's motions "
                                     "whose terms allow derived data (derivatives_ok = true).")
    save_style(style, args.output)
    print(report.summary())
    print(f"credits: {', '.join(sorted({s.get('author') or s.get('song') or s['dance_id'] for s in style.metadata['sources']}))}")
    print(f"wrote {args.output} ({args.output.stat().st_size / 1024:.0f} KiB) in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
