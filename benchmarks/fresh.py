"""A second, fresh set of real music for the beat tracker: the soundtracks of four Debian game packages.

Issue 9's REPORT part has been looked at after every round, so it is weak evidence now. This set was never
used for any constant when it was first scored (issue 9, session 5): about 110 real tracks (pop, rock,
electronic, chiptune, orchestral, folk, ambient) by a few dozen composers, from Debian packages that install
offline. Nothing of it goes into the repository; this script lists the tracks, makes madmom's grid of each
(in a scratch venv with ``pip install -e .[madmom]``, the settings of ``../shared/data/reference_beats``) and
scores our tracker against them with the right-rule of ``benchmarks/beats.py`` (beat F >= 0.9 and downbeat F
>= 0.8 against madmom).

Parts, split by package (so by game and mostly by composer, never by track): **A** (supertux-data,
extremetuxracer-data) may be tuned on; **B** (supertuxkart-data, hedgewars-data, frozen-bubble-data) is only
reported. madmom is a reference, not truth: no grid here was checked by ear, and game music has more
tempo changes, rubato and beatless stretches than dance music, so expect some of its grids to be wrong.

Build (once; about 20 minutes on 2 cores)::

    mkdir -p /work/fresh && cd /work/fresh
    apt-get download supertuxkart-data supertux-data hedgewars-data frozen-bubble-data extremetuxracer-data
    for d in *.deb; do n=${d%%_*}; mkdir -p x/$n; dpkg-deb --fsys-tarfile $d | tar -x -C x/$n --wildcards '*.ogg'; done
    python3 -m venv mvenv && mvenv/bin/pip install -e 'REPO[madmom]'
    mvenv/bin/python REPO/benchmarks/fresh.py --root /work/fresh --grids-only

Score (in the project's venv)::

    python benchmarks/fresh.py --root /work/fresh [--part a|b|all] [--excerpts]
"""

from __future__ import annotations

import argparse
import hashlib
import re
import sys
import time
from pathlib import Path

import numpy as np

#: the packages of each part (the folder each was unpacked to under ROOT/x/)
PARTS = {"A": ("supertux-data", "extremetuxracer-data"),
         "B": ("supertuxkart-data", "hedgewars-data", "frozen-bubble-data")}
MIN_SECONDS = 30.0   # shorter tracks are jingles
#: where each package keeps its music (frozen-bubble mixes music and sound effects in one folder)
MUSIC = re.compile(r"/music/|/Music/|mainzik|introzik")
#: supertuxkart ships a faster copy of some tracks for the last lap: the same music, left out
COPY = re.compile(r"_fast\.ogg$|farm_f\.ogg$")
EXCERPTS = 2
EXCERPT_SECONDS = 30.0


def tracks(root: Path, part: str) -> list[Path]:
    """The part's music tracks under ``root/x`` (sorted), at least ``MIN_SECONDS`` long."""
    import soundfile as sf

    out = []
    for pkg in PARTS[part]:
        for p in sorted((root / "x" / pkg).rglob("*.ogg")):
            if MUSIC.search(str(p)) and not COPY.search(p.name) and sf.info(str(p)).duration >= MIN_SECONDS:
                out.append(p)
    return out


def grid_path(root: Path, track: Path) -> Path:
    return root / "grids" / (str(track.relative_to(root / "x")).replace("/", "__").rsplit(".", 1)[0] + ".beats")


def make_grids(root: Path) -> None:
    """madmom's grid of every track (skips those already made); run in a venv with the madmom extra."""
    from gpchoreo.io.audio import load_audio
    from gpchoreo.music.beatgrid import write_grid
    from gpchoreo.music.tracking import track_beats_madmom

    (root / "grids").mkdir(exist_ok=True)
    for part in PARTS:
        for p in tracks(root, part):
            out = grid_path(root, p)
            if out.exists():
                continue
            t0 = time.perf_counter()
            y, sr = load_audio(p)
            try:
                grid = track_beats_madmom(y, sr, name=p.name)
            except Exception as exc:  # noqa: BLE001 - a reference we cannot make is reported, not fatal
                print(f"{p.name}: no grid ({exc})", flush=True)
                continue
            write_grid(grid, out)  # written atomically
            print(f"{p.name}: {grid.tempo:.1f} BPM, {grid.meter}/4, {time.perf_counter() - t0:.0f} s", flush=True)


def cuts(track: Path, duration: float, ref) -> list[tuple[float, float]]:
    """``EXCERPTS`` seeded 30-s cuts, none starting within a quarter beat of a reference bar line."""
    length = min(EXCERPT_SECONDS, 0.6 * duration)
    period = float(np.median(np.diff(ref.times)))
    rng = np.random.default_rng(int(hashlib.sha1(track.name.encode()).hexdigest()[:8], 16))
    out = []
    for k in range(EXCERPTS):
        for _ in range(100):
            start = (k + rng.uniform()) * (duration - length) / EXCERPTS
            if ref.downbeats.size == 0 or np.min(np.abs(ref.downbeats - start)) > 0.25 * period:
                break
        out.append((float(start), float(length)))
    return out


def run(root: Path, parts: list[str], excerpts: bool) -> None:
    import mir_eval  # the project's test extra (not in the madmom venv)

    from gpchoreo.errors import GpchoreoError
    from gpchoreo.io.audio import load_audio
    from gpchoreo.music.beatgrid import read_grid
    from gpchoreo.music.tracking import track_beats

    for part in parts:
        rows = []
        print(f"== part {part} ({', '.join(PARTS[part])}): F against madmom's grid")
        for p in tracks(root, part):
            gp = grid_path(root, p)
            if not gp.exists():
                print(f"  {p.name:40s} no madmom grid")
                continue
            ref = read_grid(gp)
            y, sr = load_audio(p)
            cases = [(0.0, y.size / sr)] + (cuts(p, y.size / sr, ref) if excerpts else [])
            for start, length in cases:
                label = p.name if start == 0.0 and length == y.size / sr else f"{p.name}@{start:.0f}"
                seg = y[int(round(start * sr)):int(round((start + length) * sr))]
                t0 = time.perf_counter()
                try:
                    est = track_beats(seg, sr, name=label)
                except GpchoreoError as exc:
                    print(f"  {label:40s} REFUSED: {exc}")
                    rows.append({"name": label, "refused": True, "right": False, "whole": start == 0.0})
                    continue
                dt = time.perf_counter() - t0
                edge = 0.3 if start > 0 else 0.0
                keep = (ref.times - start >= edge) & (ref.times - start <= length - edge)
                rt = ref.times[keep] - start
                rd = rt[ref.beat_numbers[keep] == 1]
                et = est.times[(est.times >= edge) & (est.times <= length - edge)]
                ed = est.downbeats[(est.downbeats >= edge) & (est.downbeats <= length - edge)]
                fb = mir_eval.beat.f_measure(rt, et)
                fd = mir_eval.beat.f_measure(rd, ed)
                right = fb >= 0.9 and fd >= 0.8
                conf = est.confidence.overall if getattr(est, "confidence", None) is not None else float("nan")
                print(f"  {label:40s} {fb:6.3f} {fd:6.3f} {est.tempo:6.1f} {est.tempo / ref.tempo:6.3f} "
                      f"{est.meter}/mm{ref.meter} conf {conf:4.2f} {dt:4.1f} s  {'right' if right else 'WRONG'}",
                      flush=True)
                rows.append({"name": label, "refused": False, "right": right, "fb": fb, "fd": fd,
                             "ratio": est.tempo / ref.tempo, "meter_ok": est.meter == ref.meter,
                             "conf": conf, "whole": start == 0.0})
        for kind, sel in (("songs", [r for r in rows if r["whole"]]), ("excerpts", [r for r in rows if not r["whole"]])):
            if not sel:
                continue
            ok = [r for r in sel if not r["refused"]]
            n_right = sum(r["right"] for r in sel)
            med = lambda k: float(np.median([r[k] for r in ok])) if ok else float("nan")  # noqa: E731
            print(f"  part {part} {kind}: right {n_right}/{len(sel)} ({100 * n_right / len(sel):.0f} %), "
                  f"refused {sum(r['refused'] for r in sel)}, meter as madmom's {sum(r['meter_ok'] for r in ok)}/{len(ok)}; "
                  f"medians beat F {med('fb'):.3f}, downbeat F {med('fd'):.3f}, tempo ratio {med('ratio'):.3f}")
            wrong = [r for r in ok if not r["right"]]
            if wrong:
                kinds = {"tempo x2/x0.5": sum(abs(np.log2(r["ratio"])) > 0.4 for r in wrong),
                         "beats off (F<0.9, tempo right)": sum(abs(np.log2(r["ratio"])) <= 0.4 and r["fb"] < 0.9 for r in wrong),
                         "bar lines only": sum(r["fb"] >= 0.9 for r in wrong)}
                print(f"  part {part} {kind} wrong by kind: {kinds}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--root", type=Path, default=Path("/work/fresh"))
    ap.add_argument("--part", choices=("a", "b", "all"), default="all")
    ap.add_argument("--grids-only", action="store_true", help="make madmom's grids (needs the madmom extra)")
    ap.add_argument("--excerpts", action="store_true", help=f"also {EXCERPTS} seeded 30-s excerpts per track")
    a = ap.parse_args(argv)
    if not (a.root / "x").is_dir():
        sys.exit(f"{a.root}/x not found: build the set first (see this script's docstring)")
    if a.grids_only:
        make_grids(a.root)
        return 0
    run(a.root, ["A", "B"] if a.part == "all" else [a.part.upper()], a.excerpts)
    return 0


if __name__ == "__main__":
    sys.exit(main())
