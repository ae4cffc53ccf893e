"""What the default tracker should take from the beat network (issue 21, round 4): per song, the DSP tracker's
grid and the network's activations, cached once; then the tempo relations and the bar-phase weight, in seconds.

Run::

    python benchmarks/studies/net_cues.py --parts tune,a --cache /tmp/netcues       # build the cache, sweep
    python benchmarks/studies/net_cues.py --parts tune,a --cache /tmp/netcues --tempi   # the tempo table

``--parts`` takes ``tune`` and ``report`` (``benchmarks/beats.py``'s split) and ``a``, ``b``, ``d`` (the fresh
set of ``benchmarks/fresh.py``, built under ``--root``). Constants are chosen on ``tune`` and ``a`` only; the
other parts are for reporting (and each look at them is to be counted in the model card).

Per song the cache holds the DSP tracker's grid (``--tracker dsp``), its frame features, the network's (T, 2)
activations and the reference grid (madmom's; the annotated clips' human one). The sweep prints, per part, how
many songs are right (beat F >= 0.9 and downbeat F >= 0.8) for:

- ``dsp``: the DSP tracker's grid as it is;
- ``R<w>``: the default tracker's rules as ``tracking.track_beats`` applies them: the network's beats where
  ``net_cues.thirds_switch`` takes them, else the DSP's tracked beats; the bar phase from the DSP's downbeat
  cue plus ``w`` times the network's downbeat evidence (``net_cues.downbeat_evidence``), per stretch; the
  beats continued over the sound (``tracking.extend_to_sound``).

``--tempi`` prints, for every song where the two tempi differ by more than a fifth, the ratio net / DSP and
which of the two is at madmom's tempo: the table ``THIRDS_SWITCH`` was read from. Timings and figures of the
full trackers come from ``benchmarks/beats.py`` and ``benchmarks/fresh.py`` (``--tracker dsp`` / default).
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from pathlib import Path

import mir_eval
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: beats.py, fresh.py
from gpchoreo.errors import GpchoreoError  # noqa: E402
from gpchoreo.io.audio import load_audio  # noqa: E402
from gpchoreo.music import meter as M  # noqa: E402
from gpchoreo.music.beatgrid import read_grid  # noqa: E402
from gpchoreo.music.features import Features  # noqa: E402
from gpchoreo.music.net_cues import default_net, downbeat_evidence, net_beats, thirds_switch  # noqa: E402
from gpchoreo.music.tempo import BPM_RANGE  # noqa: E402
from gpchoreo.music.tracking import extend_to_sound, track_beats  # noqa: E402

FEATURES = ("onset", "low", "high", "chroma", "bass", "rms", "level")


def songs(part: str, root: Path):
    """(name, audio path, reference grid, counted) of every song of ``part``."""
    if part in ("tune", "report"):
        import beats as B

        for rel, _genre, _meter in (B.TUNE if part == "tune" else B.REPORT):
            ref = read_grid(B.DATA / B.HUMAN[rel]) if rel in B.HUMAN else B.reference_of(rel)
            yield rel, B.DATA / rel, ref, rel not in B.DOUBT
    else:
        import fresh as F

        for p in F.tracks(root, part.upper()):
            g = F.grid_path(root, p)
            if g.exists():
                yield str(p.relative_to(root / "x")), p, read_grid(g), True


def build(part: str, root: Path, cache: Path) -> list[dict]:
    """Track every song of ``part`` once (DSP and network) into ``cache``; return the cached songs."""
    net = default_net()
    folder = cache / part
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for name, path, ref, counted in songs(part, root):
        f = folder / (hashlib.sha1(name.encode()).hexdigest()[:12] + ".npz")
        if not f.exists():
            y, sr = load_audio(path)
            try:
                grid, info = track_beats(y, sr, return_info=True)
            except GpchoreoError as exc:
                print(f"  {name}: refused ({exc})")
                continue
            feat = info["features"]
            np.savez_compressed(f, ref_t=ref.times, ref_n=ref.beat_numbers, dsp_t=grid.times, dsp_n=grid.beat_numbers,
                                tracked=info["beats"],
                                act=net.activations(y, sr), fps=feat.fps, duration=feat.duration,
                                **{k: getattr(feat, k) for k in FEATURES})
        with np.load(f, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
        d["feat"] = Features(*(d[k] for k in FEATURES), float(d["fps"]), float(d["duration"]))
        d.update(name=name, counted=counted, part=part)
        out.append(d)
    return out


def score(d: dict, times: np.ndarray, numbers: np.ndarray) -> bool:
    fb = mir_eval.beat.f_measure(d["ref_t"], times)
    fd = mir_eval.beat.f_measure(d["ref_t"][d["ref_n"] == 1], times[numbers == 1])
    return fb >= 0.9 and fd >= 0.8


def _tempo(beats: np.ndarray) -> float:
    return 60.0 / float(np.median(np.diff(beats)))


def default_rules(d: dict, weight: float) -> tuple[np.ndarray, np.ndarray]:
    """Beats and beat numbers under the default tracker's rules with downbeat weight ``weight``."""
    switched = thirds_switch(d["act"], d["tracked"], BPM_RANGE)
    t = d["tracked"] if switched is None else switched
    sync = M.beat_sync(d["feat"], t)
    choice = M.infer_meter_phase(sync, extra_cue=weight * downbeat_evidence(d["act"], t) if weight else None)
    beats, n_before = extend_to_sound(t, d["feat"])
    return beats, choice.numbers(beats.size, n_before)


def sweep(rows: list[dict], weights) -> None:
    names = ["dsp"] + [f"R{w:g}" for w in weights]
    for part in dict.fromkeys(r["part"] for r in rows):
        sel = [r for r in rows if r["part"] == part and r["counted"]]
        counts = [sum(score(r, r["dsp_t"], r["dsp_n"]) for r in sel)]
        counts += [sum(score(r, *default_rules(r, w)) for r in sel) for w in weights]
        print(f"  {part:6s} {len(sel):3d} songs, right: " + "  ".join(f"{n} {c}" for n, c in zip(names, counts)))


def tempi(rows: list[dict]) -> None:
    print(f"  {'part':6s} {'song':44s} net/DSP  DSP/ref  net/ref")
    for r in rows:
        if not r["counted"]:
            continue
        nb = net_beats(r["act"])
        ref, dsp, net = _tempo(r["ref_t"]), _tempo(r["dsp_t"]), _tempo(nb)
        if 0.83 < net / dsp < 1.2:
            continue
        print(f"  {r['part']:6s} {r['name'][-44:]:44s} {net / dsp:7.2f}  {dsp / ref:7.2f}  {net / ref:7.2f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--parts", default="tune,a", help="comma-separated: tune, report, a, b, d")
    ap.add_argument("--root", type=Path, default=Path("/work/fresh"), help="the fresh set (benchmarks/fresh.py)")
    ap.add_argument("--cache", type=Path, required=True, help="a folder for the per-song cache")
    ap.add_argument("--weights", default="0,0.5,1,2,3,4", help="downbeat weights to sweep")
    ap.add_argument("--tempi", action="store_true", help="print the tempo table instead of the sweep")
    a = ap.parse_args(argv)
    rows = [d for part in a.parts.split(",") for d in build(part.strip(), a.root, a.cache)]
    if a.tempi:
        tempi(rows)
    else:
        sweep(rows, [float(w) for w in a.weights.split(",")])
    return 0


if __name__ == "__main__":
    sys.exit(main())
