"""Repeated-bar detection on the real songs: bars, repeated bars, the sections found, time; and a PNG per song
of the bar self-similarity matrix with the found repeats overlaid (out/structure_<song>.png).

Study (docs/variety.md, "Is the repeat share sane?"): the plot it describes is drawn by

    python benchmarks/studies/structure.py [song.mp3 ...]   # default: wavefile_short and the four ballroom songs
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from gpchoreo.io.atomic import atomic_path
from gpchoreo.music.tracking import track_beats
from gpchoreo.io.audio import load_audio
from gpchoreo.music.structure import analyse_structure

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/
from _common import DATA, OUT  # noqa: E402


def song_name(p: Path) -> str:
    return p.parent.name if p.name == "audio.mp3" else p.stem


def plot(name: str, st, grid, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = st.similarity
    n = s.shape[0]
    fig, axes = plt.subplots(1, 2, figsize=(13, 6.2))
    ax = axes[0]
    im = ax.imshow(s, cmap="magma", vmin=-0.2, vmax=1.0, origin="upper", interpolation="nearest")
    fig.colorbar(im, ax=ax, fraction=0.046)
    for j0, j1, i0, i1 in st.sections:
        # the stripe below the diagonal (row j, column i) and its mirror
        ax.plot([i0, i1], [j0, j1], color="cyan", lw=1.2, alpha=0.8)
    if st.repeats:
        j = np.array(sorted(st.repeats))
        i = np.array([st.repeats[k] for k in j])
        ax.scatter(j, i, s=6, color="lime", marker="s", label="chosen source (col j, row i)")
        ax.legend(loc="lower left", fontsize=7)
    ax.set_title(f"{name}: bar similarity (thr {st.threshold:.2f}); cyan = stripes, lime = j->i")
    ax.set_xlabel("bar")
    ax.set_ylabel("bar")
    # lag view: row = lag, column = bar j, value S[j, j - lag]
    lag = np.full((n, n), np.nan)
    for L in range(1, n):
        j = np.arange(L, n)
        lag[L, j] = s[j, j - L]
    ax = axes[1]
    ax.imshow(lag, cmap="magma", vmin=-0.2, vmax=1.0, origin="upper", interpolation="nearest", aspect="auto")
    for j0, j1, i0, _ in st.sections:
        ax.plot([j0, j1], [j0 - i0, j0 - i0], color="cyan", lw=2, alpha=0.8)
    ax.set_title("lag domain: S[j, j-L] (cyan = runs found)")
    ax.set_xlabel("bar j")
    ax.set_ylabel("lag L (bars)")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=90, format="png")
    plt.close(fig)


def merged(sections):
    """Human-readable summary: sections at one lag, sorted by start."""
    return ", ".join(f"{j0}..{j1}<-{i0}..{i1}" for j0, j1, i0, i1 in sections)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("songs", nargs="*", type=Path, help="audio files (default: wavefile_short and the ballroom songs)")
    paths = ap.parse_args(argv).songs or ([DATA / "songs" / "wavefile_short.mp3"]
                                        + sorted((DATA / "ballroom_songs").glob("*/audio.mp3")))
    OUT.mkdir(exist_ok=True)
    for p in paths:
        y, sr = load_audio(p)
        grid = track_beats(y, sr, name=str(p))
        t0 = time.perf_counter()
        st = analyse_structure(y, sr, grid)
        dt = time.perf_counter() - t0
        name = song_name(p)
        n_rep = len(st.repeats)
        print(f"{name}: {y.size / sr:.0f} s, {grid.n_bars} bars (meter {grid.meter}, {grid.tempo:.1f} BPM), "
              f"threshold {st.threshold:.3f}, repeated bars {n_rep} ({100 * n_rep / max(1, grid.n_bars):.0f} %), "
              f"{len(st.sections)} stripes, time {dt * 1000:.0f} ms")
        # the chosen mapping as sections of constant lag
        runs = []
        for j in sorted(st.repeats):
            i = st.repeats[j]
            if runs and runs[-1][1] == j - 1 and runs[-1][1] - runs[-1][3] == j - i:
                runs[-1][1], runs[-1][3] = j, i
            else:
                runs.append([j, j, i, i])
        print("   mapping (j0..j1 repeats i0..i1):", merged(runs) or "-")
        png = OUT / f"structure_{name}.png"
        plot(name, st, grid, png)
        print(f"   plot: {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
