"""Beat tracker figures on every shared song, split into a TUNE part and a REPORT part.

Makes: README, Figures: the rows on the REPORT and TUNE parts of the shared songs (right, excerpts, meter, medians,
the annotated clips, beat-tracking time), and the table "Why the DSP tracker is the default" (``--grids DIR``).

::

    python benchmarks/beats.py --part all              # the REPORT and TUNE rows
    python benchmarks/beats.py --part all --excerpts   # the excerpt rows
    python benchmarks/beats.py --part tune             # the TUNE row
    python benchmarks/beats.py --hour                  # also the one-hour input (slow: ~2 minutes to encode)
    python benchmarks/beats.py --grids DIR             # another tracker's grids in the same table
    python benchmarks/beats.py --tracker net --weights W.npz   # the beat network (issue 21), exported weights
    python benchmarks/beats.py --tracker hybrid --weights W.npz   # the network with the DSP tracker
    python benchmarks/beats.py --fof [--weights W.npz]  # DSP (and net) on 8 charted recordings (_fof.py)

The songs (``../shared/data``: songs_more/*, ballroom_songs/*, songs/wavefile_short.mp3 and the two annotated
clips in beats/) are split once, here, into a part the tracker's constants may be tuned on (TUNE) and a part
that is only ever reported (REPORT). Genres are mixed in both. Do not move a song between the parts after
looking at its result, and never fit a constant to one file.

The REPORT part is no longer untouched: its failures (the tango T_2 and the drum-and-bass stem, bar lines one
beat off) were looked at, as a diagnosis of which kind of error they are, in the session that changed the bar
phase (issue 9: the onsets above the bass count against beat 1). Every method and constant of that change was
chosen on TUNE (``benchmarks/studies/bar_phase.py --table``: per-song margins, leave one song out), and REPORT was run
once afterwards. A figure on REPORT is still evidence about songs nobody tuned *on*, but not about songs
nobody looked at; a new held-out set of songs is what would be.

This is the second look at REPORT. Round 2 of issue 9 added the *pushed* reading of the chord and bass-note
changes (a change up to half a beat before a beat belongs to that beat). The idea came partly from the
round-1 diagnosis of a REPORT song (the drum-and-bass stem, thought to push its bass ahead of the bar line)
and partly from TUNE songs (the jazz song's and a cha-cha's chords changing early); its weight was chosen on
TUNE only (``benchmarks/studies/bar_phase.py --table``), and REPORT was run once afterwards (still 6 of 7). REPORT
is weaker evidence now than before either look.

Round 3 (issue 9) is the third look. The excerpt table (``--excerpts``) was printed for both parts on main
first, as the baseline; the change (beat 1 against beat 3 left to the weighted cues, the two-bar harmony
change no longer overruling them, and the bar-unity cue, :func:`gpchoreo.music.meter.bar_unity`) was chosen
from the TUNE songs and excerpts only (``benchmarks/studies/bar_phase.py --table``), and REPORT was run once afterwards.

Round 4 (issue 9) is the fourth look: what is refused. The held-pitch sign (:mod:`gpchoreo.music.tonality`)
has its two constants set between synthetic non-music (``benchmarks/refusal.py``) and the TUNE part's
drumless waltz excerpts; REPORT's three refused excerpts were known from round 3, and REPORT was run once
afterwards.

Round 5 (issue 9) is the fifth look: half-beat slips of the beat path and the octave of excerpts. A second
beat path on the song's own band contrast and the equal-span tempo comb were chosen on the TUNE songs and
excerpts only (a small grid around the constants, leave one song out), and REPORT was run once afterwards
(songs 6 of 7 as before, excerpts 18 of 28, was 19: a cha-cha excerpt lost to the second path). The second
path was then dropped, as REPORT gave it no support; only the comb shipped (the sixth look measured that).

Per song: beat F and downbeat F (mir_eval, +-70 ms) against madmom's grid in ``reference_beats/`` (a
strong tracker, not the truth; the annotated clips are also scored against their human annotation), the
tempo ratio ours / madmom's, our meter against the genre's (waltz 3, other ballroom genres 4), the
confidence the tracker reports, and seconds. A song is *right* when beat F >= 0.9 and downbeat F >= 0.8 (for the
annotated clips: against the human annotation).
It is counted only where madmom's grid is not in doubt (``DOUBT``: ``songs_more/README.md`` says the beat
level of the three slow rumbas is uncertain, and the Brahms changes tempo and is 2/4, which madmom cannot
answer); ``--strict`` also leaves out the songs that README marks with a tempo warning although it judges
madmom probably right there (``TEMPO_FLAG``).

``--excerpts`` prints, instead, a table of excerpts: every song cut at ``EXCERPTS`` seeded starts
(:func:`excerpt_cuts`: 30 s, or 60 % of a short song, never starting near a bar line), each tracked alone
and scored against madmom's grid of the whole song restricted to the excerpt, with the same right-rule.
Whole songs tell the tracker where the music starts (often on a bar line); excerpts do not, so they show
whether the bar phase leans on that, with four times the cases (still the same songs: not new evidence
about unseen music, but the split holds).

``--hour`` also builds a one-hour input (the real songs concatenated, as .flac and, where PyAV has the
encoders, .mp3 and .m4a, in a temporary directory) and runs ``gpchoreo beats`` on each in a fresh process,
reporting wall time and peak RSS (slow: about 2 minutes to encode, ~20 s per run).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mir_eval
import numpy as np

from gpchoreo.errors import GpchoreoError
from gpchoreo.io.audio import load_audio
from gpchoreo.music.beatgrid import read_grid

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import DATA, TRACKERS, tracker  # noqa: E402
CLIPS = [("Ballroom Media-105901 (waltz)", "beats/ballroom/Media-105901.wav", "beats/ballroom/Media-105901.beats"),
         ("GTZAN country.00000", "beats/gtzan/country.00000.wav", "beats/gtzan/gtzan_country_00000.beats"),
         ("madmom sample (2.8 s)", "beats/madmom_tests/sample.wav", "beats/madmom_tests/sample.beats")]

# (audio path under data/, genre, meter of the genre or None). Fixed split: see the module docstring.
TUNE = [
    ("ballroom_songs/C_2/audio.mp3", "cha-cha", 4),
    ("songs_more/ballroom_C_3.mp3", "cha-cha", 4),
    ("ballroom_songs/R_2/audio.mp3", "rumba", 4),
    ("songs_more/ballroom_R_6.mp3", "rumba", 4),
    ("songs_more/ballroom_R_8.mp3", "rumba", 4),
    ("ballroom_songs/T_5/audio.mp3", "tango", 4),
    ("ballroom_songs/W_1/audio.mp3", "waltz", 3),
    ("songs_more/ballroom_W_4.mp3", "waltz", 3),
    ("songs_more/ballroom_W_6.mp3", "waltz", 3),
    ("songs_more/ballroom_W_15.mp3", "waltz", 3),
    ("songs_more/vibe_ace.ogg", "jazz", None),
    ("songs/wavefile_short.mp3", "pop", None),
    ("beats/ballroom/Media-105901.wav", "waltz", 3),
    ("beats/gtzan/country.00000.wav", "country", None),
]
REPORT = [
    ("songs_more/ballroom_C_1.mp3", "cha-cha", 4),
    ("songs_more/ballroom_R_1.mp3", "rumba", 4),
    ("songs_more/ballroom_R_7.mp3", "rumba", 4),
    ("songs_more/ballroom_T_2.mp3", "tango", 4),
    ("songs_more/ballroom_W_5.mp3", "waltz", 3),
    ("songs_more/ballroom_W_11.mp3", "waltz", 3),
    ("songs_more/ballroom_W_17.mp3", "waltz", 3),
    ("songs_more/ballroom_W_21.mp3", "waltz", 3),
    ("songs_more/choice_drum_bass.ogg", "drum+bass", None),
    ("songs_more/brahms_hungarian_dance_5.ogg", "classical", None),
]
#: madmom's grid is in doubt (songs_more/README.md): beat level uncertain, or tempo changes / 2/4 meter
DOUBT = {"songs_more/ballroom_R_1.mp3", "songs_more/ballroom_R_6.mp3", "songs_more/ballroom_R_7.mp3",
         "songs_more/brahms_hungarian_dance_5.ogg"}
#: tempo outside the competition range (a warning sign in songs_more/README.md) but judged probably right there
TEMPO_FLAG = {"songs_more/ballroom_C_3.mp3", "songs_more/ballroom_R_8.mp3", "songs_more/ballroom_W_5.mp3",
              "songs_more/ballroom_W_17.mp3"}
HUMAN = {c[1]: c[2] for c in CLIPS}

def regression_bpm(times):
    """Tempo from a straight-line fit of beat time vs. index (not limited by the frame rate)."""
    k = np.arange(times.size)
    return 60.0 / np.polyfit(k, times, 1)[0]

def reference_of(rel: str):
    return read_grid(DATA / "reference_beats" / (rel.rsplit(".", 1)[0].replace("/", "__") + ".beats"))

def score(rel, est):
    """Beat F, downbeat F against madmom's grid (and against the human annotation where there is one)."""
    ref = reference_of(rel)
    out = {"fb": mir_eval.beat.f_measure(ref.times, est.times),
           "fd": mir_eval.beat.f_measure(ref.downbeats, est.downbeats),
           "ratio": est.tempo / ref.tempo, "ref_meter": ref.meter}
    if rel in HUMAN:
        h = read_grid(DATA / HUMAN[rel])
        out["human"] = (mir_eval.beat.f_measure(h.times, est.times), mir_eval.beat.f_measure(h.downbeats, est.downbeats))
    return out

class GridFiles:
    """Grids another tracker wrote beforehand, one ``<path with / as __>.beats`` per song in ``folder``
    (as in reference_beats/), optionally with ``.beats.sec`` holding its seconds; scored like a tracker.
    This is how a tracker that cannot run in this venv (a learned model in a scratch venv) gets a row in
    the same table."""

    def __init__(self, folder):
        self.folder = Path(folder)

    def load(self, rel):
        name = rel.rsplit(".", 1)[0].replace("/", "__") + ".beats"
        sec = self.folder / (name + ".sec")
        seconds = sum(float(x) for x in sec.read_text().split()) if sec.exists() else float("nan")
        return read_grid(self.folder / name), seconds

def corpus(track, parts, strict=False):
    """Per-song table and per-part summary. Returns {part: [row dicts]}."""
    results = {}
    for part, songs in parts.items():
        print(f"== {part}: {len(songs)} songs (F vs madmom's grid; * = madmom in doubt, not counted; "
              f"~ = tempo-flagged by the data README)")
        print(f"  {'song':40s} {'genre':9s} {'beatF':>6s} {'downF':>6s} {'tempo':>6s} {'ratio':>6s} "
              f"{'meter':>9s} {'conf':>5s} {'sec':>5s}  verdict")
        rows = []
        for rel, genre, meter in songs:
            y, sr = load_audio(DATA / rel)
            t0 = time.perf_counter()
            try:
                if isinstance(track, GridFiles):
                    est, dt = track.load(rel)
                else:
                    est = track(y, sr)
                    dt = time.perf_counter() - t0
            except GpchoreoError as exc:
                dt = time.perf_counter() - t0
                print(f"  {rel:40s} {genre:9s} REFUSED ({dt:.1f} s): {exc}")
                rows.append({"rel": rel, "genre": genre, "refused": True, "counted": rel not in DOUBT})
                continue
            s = score(rel, est)
            conf = getattr(est, "confidence", None)
            counted = rel not in DOUBT and not (strict and rel in TEMPO_FLAG)
            # an annotated clip is judged by its human annotation (the truth), the rest by madmom's grid
            fb, fd = s["human"] if "human" in s else (s["fb"], s["fd"])
            right = fb >= 0.9 and fd >= 0.8
            mtxt = f"{est.meter}" + (f"/{meter} {'ok' if est.meter == meter else 'NO'}" if meter else f" (mm {s['ref_meter']})")
            mark = "*" if rel in DOUBT else ("~" if rel in TEMPO_FLAG else " ")
            verdict = ("right" if right else "WRONG") if counted else ("(right)" if right else "(wrong)")
            extra = f"  human beatF {s['human'][0]:.3f} downF {s['human'][1]:.3f}" if "human" in s else ""
            ctxt = f"{conf.overall:5.2f}" if conf is not None else "    -"
            print(f" {mark}{rel:40s} {genre:9s} {s['fb']:6.3f} {s['fd']:6.3f} {est.tempo:6.1f} {s['ratio']:6.3f} "
                  f"{mtxt:>9s} {ctxt} {dt:5.1f}  {verdict}{extra}")
            rows.append({"rel": rel, "genre": genre, "refused": False, "counted": counted, "right": right,
                         "meter_ok": (est.meter == meter) if meter else None, "sec": dt,
                         "dur": y.size / sr, **s})
        results[part] = rows
        counted = [r for r in rows if r["counted"]]
        n_right = sum(1 for r in counted if not r["refused"] and r["right"])
        ball = [r for r in rows if not r["refused"] and r.get("meter_ok") is not None]
        ok = [r for r in rows if not r["refused"]]
        refused = [r["rel"] for r in rows if r["refused"]]
        med = lambda k, rs: float(np.median([r[k] for r in rs])) if rs else float("nan")  # noqa: E731
        print(f"  {part}: right {n_right}/{len(counted)} ({100 * n_right / max(len(counted), 1):.0f} %) of the "
              f"songs where madmom is not in doubt; meter right on "
              f"{sum(r['meter_ok'] for r in ball)}/{sum(1 for r in rows if dict(zip([x[0] for x in songs], [x[2] for x in songs]))[r['rel']])} "
              f"ballroom songs; refused {len(refused)} {refused if refused else ''}")
        print(f"  {part}: medians over {len(ok)} tracked songs: beat F {med('fb', ok):.3f}, downbeat F "
              f"{med('fd', ok):.3f}, tempo ratio {med('ratio', ok):.3f}, {med('sec', ok):.2f} s per song "
              f"({med('dur', ok):.0f} s long)")
    return results

EXCERPTS = 4             # excerpts per song
EXCERPT_SECONDS = 30.0   # their length (at most EXCERPT_SHARE of the song)
EXCERPT_SHARE = 0.6
EXCERPT_EDGE = 0.3       # seconds at each end of an excerpt left out of the scoring (a beat cut in half)
EXCERPT_SEED = 0

def excerpt_cuts(rel: str, duration: float, n: int = EXCERPTS, seed: int = EXCERPT_SEED):
    """``n`` seeded (start, length) cuts of a song, in seconds, none starting near one of madmom's bar lines.

    The length is ``EXCERPT_SECONDS`` or ``EXCERPT_SHARE`` of the song, whichever is shorter. The starts are
    stratified (one uniform draw in each of ``n`` equal slices of ``[0, duration - length]``, so they spread
    over the song) and redrawn while within a quarter beat of a reference downbeat: an excerpt that starts
    on a bar line would tell the tracker the bar phase. Seeded by ``seed`` and the song's path (same cuts
    every run, different ones per song).
    """
    import zlib

    ref = reference_of(rel)
    length = min(EXCERPT_SECONDS, EXCERPT_SHARE * duration)
    period = float(np.median(np.diff(ref.times)))
    rng = np.random.default_rng([seed, zlib.crc32(rel.encode())])
    span = max(duration - length, 0.0)
    cuts = []
    for k in range(n):
        for _ in range(100):
            start = (k + rng.uniform()) * span / n
            if ref.downbeats.size == 0 or np.min(np.abs(ref.downbeats - start)) > 0.25 * period:
                break
        cuts.append((float(start), float(length)))
    return cuts

def score_excerpt(rel: str, est, start: float, length: float) -> dict:
    """Beat F, downbeat F of ``est`` (tracked on the excerpt, times from its start) against madmom's grid of
    the whole song restricted to the excerpt; both leave out ``EXCERPT_EDGE`` s at each end. Also which of
    madmom's beat numbers our beat 1 falls on most often (``ours_on``: 1 = the same bar phase)."""
    ref = reference_of(rel)
    lo, hi = EXCERPT_EDGE, length - EXCERPT_EDGE
    rt = ref.times - start
    keep = (rt >= lo) & (rt <= hi)
    rb, rnum = rt[keep], ref.beat_numbers[keep]
    rd = rb[rnum == 1]
    et = est.times[(est.times >= lo) & (est.times <= hi)]
    ed = est.downbeats[(est.downbeats >= lo) & (est.downbeats <= hi)]
    on = [int(rnum[np.argmin(np.abs(rb - d))]) for d in ed if rb.size and np.min(np.abs(rb - d)) < 0.07]
    return {"fb": mir_eval.beat.f_measure(rb, et), "fd": mir_eval.beat.f_measure(rd, ed),
            "ours_on": int(np.bincount(on).argmax()) if on else 0}

def excerpt_table(track, parts, strict=False):
    """Every song cut into :func:`excerpt_cuts`, each excerpt tracked alone and scored against madmom's grid
    restricted to it (:func:`score_excerpt`); the same right-rule as for whole songs, against madmom for all
    (the annotated clips too). Returns {part: [row dicts]}."""
    results = {}
    for part, songs in parts.items():
        print(f"== {part} excerpts: {EXCERPTS} per song, {EXCERPT_SECONDS:.0f} s (at most {EXCERPT_SHARE:.0%} of "
              f"the song), seed {EXCERPT_SEED}; * = madmom in doubt, not counted")
        print(f"  {'song':40s} {'start':>6s} {'len':>4s} {'beatF':>6s} {'downF':>6s} {'meter':>5s} {'ours on':>7s} "
              f"{'conf':>5s}  verdict")
        rows = []
        for rel, genre, meter in songs:
            y, sr = load_audio(DATA / rel)
            for start, length in excerpt_cuts(rel, y.size / sr):
                a = int(round(start * sr))
                seg = y[a:a + int(round(length * sr))]
                counted = rel not in DOUBT and not (strict and rel in TEMPO_FLAG)
                try:
                    est = track(seg, sr)
                except GpchoreoError as exc:
                    print(f"  {rel:40s} {start:6.1f} {length:4.0f} REFUSED: {exc}")
                    rows.append({"rel": rel, "start": start, "refused": True, "counted": counted, "right": False})
                    continue
                s = score_excerpt(rel, est, start, length)
                right = s["fb"] >= 0.9 and s["fd"] >= 0.8
                conf = getattr(est, "confidence", None)
                mark = "*" if rel in DOUBT else " "
                verdict = ("right" if right else "WRONG") if counted else ("(right)" if right else "(wrong)")
                mtxt = f"{est.meter}" + ("" if meter is None else ("" if est.meter == meter else "!"))
                ctxt = f"{conf.overall:5.2f}" if conf is not None else "    -"
                print(f" {mark}{rel:40s} {start:6.1f} {length:4.0f} {s['fb']:6.3f} {s['fd']:6.3f} {mtxt:>5s} "
                      f"{s['ours_on']:7d} {ctxt}  {verdict}")
                rows.append({"rel": rel, "start": start, "refused": False, "counted": counted, "right": right,
                             "meter_ok": (est.meter == meter) if meter else None, **s})
        results[part] = rows
        counted = [r for r in rows if r["counted"]]
        n_right = sum(r["right"] for r in counted)
        wrong = sorted({r["rel"] for r in counted if not r["right"]})
        phase_off = sum(1 for r in counted if not r["refused"] and r["fb"] >= 0.9 and r["fd"] < 0.8)
        ball = [r for r in rows if r.get("meter_ok") is not None]
        print(f"  {part} excerpts: right {n_right}/{len(counted)} ({100 * n_right / max(len(counted), 1):.0f} %) "
              f"where madmom is not in doubt; {phase_off} with the beats right and the bar lines wrong; meter "
              f"right on {sum(r['meter_ok'] for r in ball)}/{len(ball)} ballroom excerpts; refused "
              f"{sum(r['refused'] for r in rows)}; songs with a wrong excerpt: {', '.join(wrong) or 'none'}")
    return results

def clips(trackers):
    print("== the annotated clips: beat / downbeat F vs the human annotation (mir_eval, ±70 ms, no trimming)")
    for label, audio, beats in CLIPS:
        y, sr = load_audio(DATA / audio)
        ref = read_grid(DATA / beats)
        for tname, track in trackers.items():
            try:
                est = track(y, sr)
            except Exception as exc:  # report, don't stop the benchmark
                print(f"  {label:30s} {tname:8s} {type(exc).__name__}: {exc}")
                continue
            fb = mir_eval.beat.f_measure(ref.times, est.times)
            fd = mir_eval.beat.f_measure(ref.downbeats, est.downbeats) if ref.downbeats.size else float("nan")
            print(f"  {label:30s} {tname:8s} beat F {fb:.3f}  downbeat F {fd:.3f}  meter {est.meter} "
                  f"(ref {ref.meter})  tempo {regression_bpm(est.times):.1f} (ref {ref.tempo:.1f})")

def speed(track):
    """Seconds for one 4-minute song, and as a ratio to a fixed numpy workload timed in the same run
    (the machine is shared: the ratio is what compares across runs)."""
    rel = "songs_more/ballroom_R_7.mp3"  # 251 s
    y, sr = load_audio(DATA / rel)
    y4 = y[: 240 * sr]
    x = np.random.default_rng(0).standard_normal((240 * 43, 1025)).astype(np.float32)
    t0 = time.perf_counter()
    for _ in range(3):
        np.fft.irfft(x, axis=1)
    ref = (time.perf_counter() - t0) / 3
    t0 = time.perf_counter()
    est = track(y4, sr)
    dt = time.perf_counter() - t0
    print(f"== speed: 240 s of {rel}: {dt:.2f} s ({len(est)} beats); reference workload (irfft of a "
          f"10320x1025 array) {ref:.3f} s; ratio {dt / ref:.1f}")

def _write_hour(tmp: Path) -> list[Path]:
    """One hour of the real songs (stereo 44.1 kHz) as flac, and mp3/m4a where PyAV can encode them."""
    import av
    import soundfile as sf

    sr, need = 44100, 3600 * 44100
    parts = []
    for p, _, _ in TUNE[:12]:
        x, _ = load_audio(DATA / p, sr=sr, mono=False)
        parts.append(x if x.ndim == 2 and x.shape[1] == 2 else np.repeat(x.reshape(-1, 1)[:, :1], 2, axis=1))
    cat = np.concatenate(parts)

    def blocks():
        n = 0
        while n < need:
            k = min(cat.shape[0], need - n)
            for a in range(0, k, 10 * sr):
                yield cat[a:min(k, a + 10 * sr)]
            n += k

    out = [tmp / "hour.flac"]
    with sf.SoundFile(out[0], "w", sr, 2, format="FLAC") as f:
        for b in blocks():
            f.write(b)
    for ext, codec in (("mp3", "libmp3lame"), ("m4a", "aac")):
        try:
            av.codec.Codec(codec, "w")
        except Exception:
            print(f"  (no {codec} encoder: no .{ext})")
            continue
        path = tmp / f"hour.{ext}"
        with av.open(str(path), "w") as c:
            st = c.add_stream(codec, rate=sr, layout="stereo")
            st.bit_rate = 128000
            pts = 0
            for b in blocks():
                fr = av.AudioFrame.from_ndarray(np.ascontiguousarray(b.T), format="fltp", layout="stereo")
                fr.sample_rate, fr.pts = sr, pts
                pts += b.shape[0]
                for pkt in st.encode(fr):
                    c.mux(pkt)
            for pkt in st.encode(None):
                c.mux(pkt)
        out.append(path)
    return out

def hour():
    print("== one-hour input: `gpchoreo beats FILE -o OUT` in a fresh process (wall time, peak RSS)")
    # VmHWM (peak RSS of this address space) starts afresh at exec; ru_maxrss of a child would start from
    # this benchmark's own peak at fork time
    code = ("import sys\nfrom gpchoreo.cli import main\nrc = main(sys.argv[1:])\n"
            "hwm = [l.split()[1] for l in open('/proc/self/status') if l.startswith('VmHWM')]\n"
            "print('MAXRSS', hwm[0] if hwm else 'nan', file=sys.stderr)\nsys.exit(rc)")
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        files = _write_hour(Path(d))
        print(f"  built {', '.join(p.name for p in files)} in {time.perf_counter() - t0:.0f} s")
        for p in files:
            t0 = time.perf_counter()
            r = subprocess.run([sys.executable, "-c", code, "-q", "beats", str(p), "-o", str(p) + ".beats"],
                               capture_output=True, text=True)
            dt = time.perf_counter() - t0
            rss = [ln for ln in r.stderr.splitlines() if ln.startswith("MAXRSS")]
            mb = float(rss[0].split()[1]) / 1024 if rss else float("nan")
            print(f"  {p.name:10s} {os.path.getsize(p) / 2**20:5.0f} MB file: {dt:5.1f} s, peak RSS {mb:4.0f} MB, "
                  f"exit {r.returncode}: {r.stdout.strip() or r.stderr.strip()[-200:]}")

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--part", choices=("tune", "report", "all"), default="all")
    ap.add_argument("--tracker", choices=TRACKERS, default="default",
                    help="default: the DSP tracker with the shipped beat network (as `gpchoreo beats`); dsp: "
                         "the DSP tracker alone (--tracker dsp); net, hybrid: exported weights (--weights)")
    ap.add_argument("--weights", metavar="NPZ", help="--tracker net or hybrid: the exported beat-network weights "
                    "(scripts/train_beat_model.py --export)")
    ap.add_argument("--strict", action="store_true", help="also leave out the tempo-flagged songs")
    ap.add_argument("--hour", action="store_true", help="also measure a one-hour input (slow)")
    ap.add_argument("--grids", metavar="DIR", help="score the grids another tracker wrote to DIR (see GridFiles) "
                    "instead of running one; the clips' human-annotation rows and the speed are skipped")
    ap.add_argument("--no-speed", action="store_true")
    ap.add_argument("--excerpts", action="store_true", help="only the excerpt table: every song cut into "
                    f"{EXCERPTS} seeded excerpts, each tracked alone (see excerpt_table)")
    ap.add_argument("--fof", action="store_true", help="only the Frets on Fire recordings against their charted "
                    "tempo maps (benchmarks/_fof.py; needs mido), the DSP tracker and, with --weights, the network")
    ap.add_argument("--fof-root", default="/work/beatdata/fof", help="where their Debian packages were unpacked")
    a = ap.parse_args()
    if a.fof:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import _fof

        return _fof.main(["--root", a.fof_root] + (["--weights", a.weights] if a.weights else []))
    if a.tracker == "madmom" and importlib.util.find_spec("madmom") is None:
        sys.exit("madmom not installed: pip install gpchoreo[madmom]")
    track = tracker(a.tracker, a.weights)
    parts = {"TUNE": TUNE, "REPORT": REPORT}
    if a.part != "all":
        parts = {a.part.upper(): parts[a.part.upper()]}
    if a.grids:
        corpus(GridFiles(a.grids), parts, strict=a.strict)
        return
    if a.excerpts:
        excerpt_table(track, parts, strict=a.strict)
        return
    clips({a.tracker: track})
    corpus(track, parts, strict=a.strict)
    if not a.no_speed:
        speed(track)
    if a.hour:
        hour()

if __name__ == "__main__":
    main()
