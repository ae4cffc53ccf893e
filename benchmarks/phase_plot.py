"""Plot a cached case (phase_cache.py): onsets below / above the bass edge, chroma and bass chroma, under
madmom's bar lines (red) and ours (blue dashed). Run: python phase_plot.py CACHE_DIR NAME START SECONDS OUT.png"""
import sys
from pathlib import Path
import numpy as np
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import phase_study as S
from gpchoreo.music import meter as M

cache, name, start, secs, out = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4]), sys.argv[5]
c = S.load(Path(cache) / (name.replace("/", "__") + ".npz"))
r = S.evaluate(c)
f = c["feat"]
a, b = int(start * f.fps), int((start + secs) * f.fps)
tt = np.arange(a, b) / f.fps
fig, ax = plt.subplots(4, 1, figsize=(14, 8), sharex=True)
ax[0].plot(tt, f.low[a:b], lw=0.8, color="tab:brown"); ax[0].set_ylabel("low onsets")
ax[1].plot(tt, f.high[a:b], lw=0.8, color="tab:green"); ax[1].set_ylabel("high onsets")
for i, (x, lab) in enumerate(((f.chroma, "chroma"), (f.bass, "bass chroma"))):
    ax[2 + i].imshow(x[:, a:b], aspect="auto", origin="lower", cmap="Greys", extent=(start, start + secs, -0.5, 11.5),
                     interpolation="nearest")
    ax[2 + i].set_ylabel(lab)
ours = c["t"][r["phase"]::r["meter"]]
for x in ax:
    for t in c["ref_t"][(c["ref_t"] >= start) & (c["ref_t"] < start + secs)]:
        x.axvline(t, color="red", lw=0.4, alpha=0.5)
    for t in c["ref_d"][(c["ref_d"] >= start) & (c["ref_d"] < start + secs)]:
        x.axvline(t, color="red", lw=2)
    for t in ours[(ours >= start) & (ours < start + secs)]:
        x.axvline(t, color="blue", lw=2, ls="--")
ax[0].set_title(f"{name}: madmom's beats (thin red) and bar lines (red), ours (blue dashed)")
fig.tight_layout(); fig.savefig(out, dpi=70); print("wrote", out)
