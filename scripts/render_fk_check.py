"""Dev check: render FK stick figures of a few frames of a motion to PNG (front and side views).

Usage::

    python scripts/render_fk_check.py MOTION.vmd [--model MODEL.pmx|.pmd] [--frames 0,300,900]
        [-o fk_check.png] [--no-ik]

Front view: the model faces the viewer, its left (+X, red) on the right. Side view: -Z (the
model's front) on the left. Draws the standard bones (body, arms, legs) plus the 足ＩＫ targets as crosses, so that one
can see whether the feet land on their targets, the head stays above the neck and the
elbows and knees bend the right way.
"""

from __future__ import annotations

import argparse
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from gpchoreo.io.atomic import atomic_path  # noqa: E402
from gpchoreo.errors import GpchoreoError  # noqa: E402
from gpchoreo.body.skeleton import load_skeleton, standard_skeleton  # noqa: E402
from gpchoreo.body.motion import load_motion  # noqa: E402
from gpchoreo.body.kinematics import forward_kinematics  # noqa: E402

_LIMBS = [
    ["センター", "下半身"], ["下半身", "上半身"], ["上半身", "上半身2", "首", "頭"],
    ["首", "左肩", "左腕", "左ひじ", "左手首"], ["首", "右肩", "右腕", "右ひじ", "右手首"],
    ["下半身", "左足", "左ひざ", "左足首", "左つま先"],
    ["下半身", "右足", "右ひざ", "右足首", "右つま先"],
]


def _chain(sk, names):
    return [sk.index(n) for n in names if n in sk]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("motion")
    ap.add_argument("--model")
    ap.add_argument("--frames", default="0,150,300,600")
    ap.add_argument("-o", "--output", default="fk_check.png")
    ap.add_argument("--no-ik", action="store_true")
    args = ap.parse_args(argv)
    try:
        motion = load_motion(args.motion)
        sk = load_skeleton(args.model) if args.model else standard_skeleton()
    except GpchoreoError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    frames = [min(int(f), motion.n_frames - 1) for f in args.frames.split(",")]
    wp, _ = forward_kinematics(motion.frames(0, max(frames) + 1), sk, ik=not args.no_ik)
    fig, axes = plt.subplots(2, len(frames), figsize=(3 * len(frames), 7), squeeze=False)
    for col, f in enumerate(frames):
        P = wp[f]
        c = P[sk.index("センター")] if "センター" in sk else np.zeros(3)
        for row, (hx, label) in enumerate([(0, "front"),
                                           (2, "side")]):
            ax = axes[row, col]
            for names in _LIMBS:
                idx = _chain(sk, names)
                if len(idx) < 2:
                    continue
                color = "tab:red" if names[-1].startswith("左") else (
                    "tab:blue" if names[-1].startswith("右") else "k")
                ax.plot(P[idx, hx], P[idx, 1], "-o", color=color, ms=2, lw=1.5)
            for side in ("左", "右"):
                if side + "足ＩＫ" in sk:
                    g = P[sk.index(side + "足ＩＫ")]
                    ax.plot(g[hx], g[1], "x", color="g", ms=8)
            ax.axhline(0.0, color="0.7", lw=0.8)
            ax.set_xlim(c[hx] - 10, c[hx] + 10)
            ax.set_ylim(-1, 22)
            ax.set_aspect("equal")
            ax.set_title(f"frame {f} {label}", fontsize=8)
    model = args.model.split("/")[-1] if args.model else "standard skeleton"
    fig.suptitle(f"{args.motion.split('/')[-1]} on {model} (red = left, blue = right)",
                 fontsize=9)
    fig.tight_layout()
    with atomic_path(args.output) as tmp:
        fig.savefig(tmp, format="png", dpi=80)
    plt.close(fig)
    print(args.output)
    return 0


if __name__ == "__main__":
    sys.exit(main())
