"""A second, fresh set of real music for the beat tracker: game soundtracks and rock songs from Debian packages.

Makes: README, Figures: the rows on the fresh set (part B held out, part D, part C against the charts) and
docs/beats.md's table of fresh parts; needs the fresh set built under ``--root`` (below).

::

    python benchmarks/fresh.py --part b   # also --part a, c, d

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

Part **C** (session 6, reported only) is eight rock and metal songs of the Frets on Fire song packs
(fretsonfire-songs-muldjord, fretsonfire-songs-sectoid), each shipped as stems (backing, guitar) that are
mixed here, with the game's chart ``notes.mid``. The chart's tempo map and time signature were written by
the charter (here the composers themselves) so that its notes fall on the song's beats: its beat grid is a
human-made reference, independent of madmom. It is not perfect either (a chart can sit a constant offset
from the audio or count bars from a pickup), so part C prints both trackers against it, and counts a song
right against the chart; the two charts found in doubt on the first run are listed in ``CHART_DOUBT``
and counted apart.

Part **D** (session 7, reported only, never tuned on) is beat-driven game music, the kind closest to what
MikuMikuDance users dance to: 43 tracks (2.5 hours), mostly electronic (techno, drum and bass, chiptune), of
nexuiz-music, xmoto-data, freedroidrpg-data and powermanga-data: each package's whole music folder but one
sound effect (``NOT_MUSIC``); ``PART_D_NOTES`` says why the other candidate packages are left out. Like A
and B it is scored against madmom's grid.

Build (once; about an hour on 2 cores: madmom takes some 85 minutes of one core for the 159 tracks, so run
two ``--grids-only`` processes, one per part)::

    mkdir -p /work/fresh && cd /work/fresh
    apt-get download supertuxkart-data supertux-data hedgewars-data frozen-bubble-data extremetuxracer-data
    for d in *.deb; do n=${d%%_*}; mkdir -p x/$n; dpkg-deb --fsys-tarfile $d | tar -x -C x/$n --wildcards '*.ogg'; done
    apt-get download fretsonfire-songs-muldjord fretsonfire-songs-sectoid      # part C
    for d in fretsonfire*.deb; do n=${d%%_*}; mkdir -p x/$n; dpkg-deb --fsys-tarfile $d | tar -x -C x/$n; done
    apt-get download nexuiz-music xmoto-data freedroidrpg-data powermanga-data              # part D
    for n in xmoto-data freedroidrpg-data powermanga-data; do
        mkdir -p x/$n; dpkg-deb --fsys-tarfile ${n}_*.deb | tar -x -C x/$n --wildcards '*.ogg'; done
    dpkg-deb --fsys-tarfile nexuiz-music_*.deb | tar -xO --wildcards '*/music.pk3' > music.pk3   # a pk3 is a zip
    mkdir -p x/nexuiz-music && unzip -q music.pk3 'sound/cdtracks/*' -d x/nexuiz-music && rm music.pk3
    python3 -m venv mvenv && mvenv/bin/pip install -e 'REPO[madmom]' mido
    mvenv/bin/python REPO/benchmarks/fresh.py --root /work/fresh --grids-only [--part a|b|c|d|all]

Score (in the project's venv)::

    python benchmarks/fresh.py --root /work/fresh [--part a|b|c|d|all] [--excerpts]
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
         "B": ("supertuxkart-data", "hedgewars-data", "frozen-bubble-data"),
         "C": ("fretsonfire-songs-muldjord", "fretsonfire-songs-sectoid"),
         "D": ("nexuiz-music", "xmoto-data", "freedroidrpg-data", "powermanga-data")}
#: the other packages looked at for part D (session 7) and why they are not in it
PART_D_NOTES = {
    "warzone2100-music": "30 Opus tracks of 3 to 14 minutes (4 hours; the other four packages, 2.5), 27 of them "
                         "by one composer (LupusMechanicus), who would have made most of part D",
    "lincity-ng-data": "3 tracks, 2 of them calm (City Blues, Architectural Contemplations): not mostly beat-driven",
    "openarena-data": "no music in its pk3s (sound effects and voices only)",
    "trigger-rally-data": "no music in its data.zip (co-driver calls and sound effects only)",
    "neverball-data": "no audio at all (maps and pictures)",
    "pingus-data": "its music is Impulse Tracker and Scream Tracker modules (.it, .s3m), which soundfile cannot read",
}
MIN_SECONDS = 30.0   # shorter tracks are jingles
#: where each package keeps its music (frozen-bubble mixes music and sound effects in one folder; nexuiz keeps
#: its music in sound/cdtracks, xmoto in Textures/Musics, powermanga its Ogg renderings as sound/*/music_*.ogg;
#: freedroidrpg's titles/ are voice acting, left out)
MUSIC = re.compile(r"/music/|/Music/|mainzik|introzik|/cdtracks/|/Musics/|/music_[a-z]+\.ogg$")
#: supertuxkart ships a faster copy of some tracks for the last lap: the same music, left out
COPY = re.compile(r"_fast\.ogg$|farm_f\.ogg$")
#: in a music folder but no music: nexuiz's cdtracks/thunder.ogg is four thunderclaps (48 s, not one held pitch)
NOT_MUSIC = re.compile(r"/cdtracks/thunder\.ogg$")
#: part-C charts in doubt, found on the first run (session 6) where madmom and our tracker agree with each
#: other and not with the chart: Metal madness (150 BPM in the chart, both trackers 150 too, but their beats
#: sit -0.16 s or +0.03 s from the chart's by stretch: the recording is not on the chart's steady grid) and
#: Mutilated Mime (both trackers' bar lines on every chart beat 2: the chart counts its bars from a pickup)
CHART_DOUBT = {"Metal_madness.flac": "the recording drifts off the chart's steady 150-BPM grid",
               "mutilated_mime.flac": "the chart's bars start one beat before both trackers' (a pickup)"}
EXCERPTS = 2
EXCERPT_SECONDS = 30.0

def tracks(root: Path, part: str) -> list[Path]:
    """The part's music tracks under ``root/x`` (sorted), at least ``MIN_SECONDS`` long; for part C the
    stem mixes under ``root/mix`` (made by :func:`make_grids`)."""
    import soundfile as sf

    if part == "C":
        return sorted((root / "mix").glob("*.flac"))
    out = []
    for pkg in PARTS[part]:
        for p in sorted((root / "x" / pkg).rglob("*.ogg")):
            if (MUSIC.search(str(p)) and not COPY.search(p.name) and not NOT_MUSIC.search(str(p))
                    and sf.info(str(p)).duration >= MIN_SECONDS):
                out.append(p)
    return out

def grid_path(root: Path, track: Path) -> Path:
    """Where madmom's grid of ``track`` is kept."""
    base = root / "mix" if track.parent == root / "mix" else root / "x"
    return root / "grids" / (str(track.relative_to(base)).replace("/", "__").rsplit(".", 1)[0] + ".beats")

def chart_path(root: Path, track: Path) -> Path:
    """Where the chart's beat grid of a part-C mix is kept."""
    return root / "charts" / (track.stem + ".beats")

def chart_grid(mid: Path, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """Beat times (s) and beat numbers (1 = bar line) of a Frets on Fire chart's tempo map, up to ``duration``.

    The beat is the time signature's denominator note; bars count from tick 0 and restart at every
    time-signature event. Needs ``mido`` (the scratch venv only).
    """
    import mido

    midi = mido.MidiFile(str(mid))
    tpb = midi.ticks_per_beat
    events, tick = [], 0
    for msg in midi.tracks[0]:  # tempo and time signatures live in the first track
        tick += msg.time
        if msg.is_meta and msg.type in ("set_tempo", "time_signature"):
            events.append((tick, msg))
    tempo, num, den, bar_tick = 500000, 4, 4, 0   # MIDI's defaults: 120 BPM, 4/4
    t_sec, t_tick, beat_tick, i = 0.0, 0, 0, 0
    times, numbers = [], []
    while True:
        while i < len(events) and events[i][0] <= beat_tick:
            tk, msg = events[i]
            t_sec += (tk - t_tick) * tempo / 1e6 / tpb
            t_tick = tk
            if msg.type == "set_tempo":
                tempo = msg.tempo
            else:
                num, den, bar_tick = msg.numerator, msg.denominator, tk
            i += 1
        t = t_sec + (beat_tick - t_tick) * tempo / 1e6 / tpb
        if t > duration:
            break
        step = tpb * 4 // den
        times.append(t)
        numbers.append((beat_tick - bar_tick) // step % num + 1)
        beat_tick += step
    return np.asarray(times), np.asarray(numbers, dtype=int)

def make_mixes(root: Path) -> None:
    """Part C: mix each Frets on Fire song's stems into ``root/mix/NAME.flac`` and write its chart grid."""
    import soundfile as sf

    (root / "mix").mkdir(exist_ok=True)
    (root / "charts").mkdir(exist_ok=True)
    for pkg in PARTS["C"]:
        for mid in sorted((root / "x" / pkg).rglob("notes.mid")):
            song = mid.parent
            out = root / "mix" / (song.name.replace(" ", "_") + ".flac")
            if not out.exists():
                stems = [sf.read(str(p), always_2d=True) for p in sorted(song.glob("*.ogg"))]
                rate = stems[0][1]
                mix = np.zeros((max(a.shape[0] for a, _ in stems), 2))
                for a, r in stems:
                    if r != rate:
                        raise SystemExit(f"{song}: stems at different sample rates")
                    mix[:a.shape[0]] += a if a.shape[1] == 2 else np.repeat(a, 2, axis=1)
                mix /= max(1.0, float(np.abs(mix).max()))
                sf.write(str(out), mix.astype(np.float32), rate)
            times, numbers = chart_grid(mid, sf.info(str(out)).duration)
            np.savetxt(chart_path(root, out), np.column_stack([times, numbers]), fmt=["%.4f", "%d"], delimiter="\t")
            print(f"{out.name}: {times.size} chart beats, {60 / np.median(np.diff(times)):.1f} BPM", flush=True)

def make_grids(root: Path, parts: list[str]) -> None:
    """madmom's grid of every track of ``parts`` (skips those already made); run in a venv with the madmom
    extra. Two processes may share the work, one per part (each grid is written atomically)."""
    from gpchoreo.io.audio import load_audio
    from gpchoreo.music.beatgrid import write_grid
    from gpchoreo.music.madmom_tracker import track_beats_madmom

    (root / "grids").mkdir(exist_ok=True)
    if "C" in parts:
        make_mixes(root)
    for part in parts:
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

def run(root: Path, parts: list[str], excerpts: bool, track) -> None:
    """Score ``track`` (``f(samples, sr, name=...) -> BeatGrid``, ``_common.tracker``) on ``parts``."""
    import mir_eval  # the project's test extra (not in the madmom venv)

    from gpchoreo.errors import GpchoreoError
    from gpchoreo.io.audio import load_audio
    from gpchoreo.music.beatgrid import read_grid

    from gpchoreo.music.beatgrid import BeatGrid
    from gpchoreo.music.features import compute_features
    from gpchoreo.music.tracking import sound_span

    def f_pair(ref, times, downbeats, start, length):
        """Beat F and downbeat F of ``times`` / ``downbeats`` (s, in the cut) against ``ref`` cut the same way."""
        edge = 0.3 if start > 0 else 0.0
        keep = (ref.times - start >= edge) & (ref.times - start <= length - edge)
        rt = ref.times[keep] - start
        rd = rt[ref.beat_numbers[keep] == 1]
        inside = lambda t: t[(t >= edge) & (t <= length - edge)]  # noqa: E731
        return mir_eval.beat.f_measure(rt, inside(times)), mir_eval.beat.f_measure(rd, inside(downbeats))

    for part in parts:
        rows = []
        against = "the chart's grid (madmom's F against it in brackets)" if part == "C" else "madmom's grid"
        print(f"== part {part} ({', '.join(PARTS[part])}): F against {against}")
        for p in tracks(root, part):
            gp = grid_path(root, p)
            if not gp.exists():
                print(f"  {p.name:40s} no madmom grid")
                continue
            ref = mm = read_grid(gp)
            y, sr = load_audio(p)
            if part == "C":
                # the chart's grid, from the first to the last audible beat (a chart counts through silence)
                chart = np.loadtxt(chart_path(root, p), ndmin=2)
                first, last = sound_span(compute_features(y, sr))
                keep = (chart[:, 0] >= first - 0.05) & (chart[:, 0] <= last)
                ref = BeatGrid(chart[keep, 0], chart[keep, 1].astype(int))
            cases = [(0.0, y.size / sr)] + (cuts(p, y.size / sr, ref) if excerpts else [])
            for start, length in cases:
                label = p.name if start == 0.0 and length == y.size / sr else f"{p.name}@{start:.0f}"
                seg = y[int(round(start * sr)):int(round((start + length) * sr))]
                t0 = time.perf_counter()
                try:
                    est = track(seg, sr, name=label)
                except GpchoreoError as exc:
                    print(f"  {label:40s} REFUSED: {exc}")
                    rows.append({"name": label, "refused": True, "right": False, "whole": start == 0.0})
                    continue
                dt = time.perf_counter() - t0
                fb, fd = f_pair(ref, est.times, est.downbeats, start, length)
                right = fb >= 0.9 and fd >= 0.8
                row = {"name": label, "refused": False, "right": right, "fb": fb, "fd": fd,
                       "ratio": est.tempo / ref.tempo, "meter_ok": est.meter == ref.meter, "whole": start == 0.0}
                extra = ""
                if part == "C":
                    mt = mm.times[(mm.times >= start) & (mm.times <= start + length)] - start
                    md = mm.downbeats[(mm.downbeats >= start) & (mm.downbeats <= start + length)] - start
                    row["mm_fb"], row["mm_fd"] = f_pair(ref, mt, md, start, length)
                    row["mm_right"] = row["mm_fb"] >= 0.9 and row["mm_fd"] >= 0.8
                    extra = f"  [madmom {row['mm_fb']:.3f} {row['mm_fd']:.3f} {mm.tempo:6.1f}]"
                conf = est.confidence.overall if getattr(est, "confidence", None) is not None else float("nan")
                row["warned"] = bool(getattr(est, "confidence", None) is not None and est.confidence.doubtful)
                print(f"  {label:40s} {fb:6.3f} {fd:6.3f} {est.tempo:6.1f} {est.tempo / ref.tempo:6.3f} "
                      f"{est.meter}/{'ch' if part == 'C' else 'mm'}{ref.meter} conf {conf:4.2f} {dt:4.1f} s  "
                      f"{'right' if right else 'WRONG'}{' (warned)' if row['warned'] else ''}{extra}", flush=True)
                rows.append(row)
        for kind, sel in (("songs", [r for r in rows if r["whole"]]), ("excerpts", [r for r in rows if not r["whole"]])):
            if not sel:
                continue
            ok = [r for r in sel if not r["refused"]]
            n_right = sum(r["right"] for r in sel)
            med = lambda k: float(np.median([r[k] for r in ok])) if ok else float("nan")  # noqa: E731
            print(f"  part {part} {kind}: right {n_right}/{len(sel)} ({100 * n_right / len(sel):.0f} %), "
                  f"refused {sum(r['refused'] for r in sel)}, meter as {'the chart' if part == 'C' else 'madmom'}'s {sum(r['meter_ok'] for r in ok)}/{len(ok)}; "
                  f"medians beat F {med('fb'):.3f}, downbeat F {med('fd'):.3f}, tempo ratio {med('ratio'):.3f}")
            if part == "C":
                print(f"  part C {kind}: madmom right against the chart {sum(r['mm_right'] for r in ok)}/{len(sel)}; "
                      f"medians beat F {med('mm_fb'):.3f}, downbeat F {med('mm_fd'):.3f}")
                sure = [r for r in sel if r["name"].split("@")[0] not in CHART_DOUBT]
                print(f"  part C {kind} whose chart is not in doubt (CHART_DOUBT): ours right {sum(r['right'] for r in sure)}"
                      f"/{len(sure)}, madmom {sum(r.get('mm_right', False) for r in sure)}/{len(sure)}")
            wrong = [r for r in ok if not r["right"]]
            print(f"  part {part} {kind}: `dance` warns (doubtful grid) on {sum(r['warned'] for r in wrong)}/{len(wrong)} "
                  f"wrong and {sum(r['warned'] for r in ok if r['right'])}/{n_right} right")
            if wrong:
                kinds = {"tempo x2/x0.5": int(sum(abs(np.log2(r["ratio"])) > 0.4 for r in wrong)),
                         "beats off (F<0.9, tempo right)": int(sum(abs(np.log2(r["ratio"])) <= 0.4 and r["fb"] < 0.9 for r in wrong)),
                         "bar lines only": int(sum(r["fb"] >= 0.9 for r in wrong))}
                print(f"  part {part} {kind} wrong by kind: {kinds}")

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--root", type=Path, default=Path("/work/fresh"))
    ap.add_argument("--part", choices=("a", "b", "c", "d", "all"), default="all")
    ap.add_argument("--grids-only", action="store_true", help="make madmom's grids (needs the madmom extra)")
    ap.add_argument("--excerpts", action="store_true", help=f"also {EXCERPTS} seeded 30-s excerpts per track")
    ap.add_argument("--tracker", choices=("default", "dsp", "net", "hybrid"), default="default",
                    help="default: the DSP tracker with the shipped beat network (as `gpchoreo beats`); dsp: the "
                         "DSP tracker alone; net or hybrid: exported weights alone or in the older hybrid "
                         "(needs --weights)")
    ap.add_argument("--weights", metavar="NPZ", help="the exported beat-network weights")
    a = ap.parse_args(argv)
    if not (a.root / "x").is_dir():
        sys.exit(f"{a.root}/x not found: build the set first (see this script's docstring)")
    parts = list(PARTS) if a.part == "all" else [a.part.upper()]
    if a.grids_only:
        make_grids(a.root, parts)
        return 0
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _common import tracker

    run(a.root, parts, a.excerpts, tracker(a.tracker, a.weights))
    return 0

if __name__ == "__main__":
    sys.exit(main())
