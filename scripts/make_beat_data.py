"""Build the beat network's training set (issue 21), deterministic from a seed, outside the repository.

Run (the ``train`` extra: mido; Debian's ``fluidsynth`` as a tool, ``apt-get install fluidsynth``):

    nice -n 19 python scripts/make_beat_data.py --out /work/beatdata --hours 3 --seed 0

Steps:

1. ``apt-get download`` (not install) fluid-soundfont-gm (FluidR3_GM, MIT), musescore-general-soundfont-small
   (MuseScore_General_Lite, MIT) and freedoom (BSD-style), and unpack them with ``dpkg-deb -x`` into
   ``OUT/root``.
2. Plan the pieces from the seed: every freedoom song (the MIDI lumps inside its two WADs), a share of Groove
   MIDI Dataset drum performances alone (CC BY 4.0), and the rest procedurally composed songs over Groove
   grooves (``scripts/beat_arrange.py``), until ``--hours`` of audio.
3. Render each with fluidsynth (a random soundfont, reverb and chorus), augment it (gain, EQ, compression,
   a synthetic room, noise, a random lead-in), compute the network's features
   (:func:`gpchoreo.music.beat_net.log_mel`), and take the labels from the MIDI grid
   (:func:`beat_arrange.midi_grid`) — never from another tracker.
4. Write ``OUT/set/shard_NNNN.npz`` (features float16 (frames, 80), per-piece frame offsets, beat times and
   beat numbers) and ``OUT/set/manifest.json`` (every piece: source, licence, what was drawn).

Pieces are rendered in parallel (``--jobs``) but each from its own seed, so the set is the same for any
number of jobs.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import struct
import subprocess
import sys
import tempfile
import time
from multiprocessing import Pool
from pathlib import Path

import numpy as np
import soundfile as sf
from scipy import signal

sys.path.insert(0, str(Path(__file__).resolve().parent))
import beat_arrange  # noqa: E402
import beat_styles  # noqa: E402
import mido  # noqa: E402

from gpchoreo.music.beat_net import FPS, NET_SR, log_mel  # noqa: E402

DEBS = ["fluid-soundfont-gm", "musescore-general-soundfont-small", "freedoom"]
GROOVE = Path(__file__).resolve().parents[2] / "shared" / "data" / "midi" / "groove"
LICENCES = {
    "groove": "Groove MIDI Dataset (Gillick, Roberts, Engel, Eck, Bamman 2019), CC BY 4.0",
    "freedoom": "Freedoom 0.12.1 music (Debian package freedoom), BSD-style 3-clause licence",
    "composed": "composed by this script (gpchoreo, MIT) over Groove MIDI Dataset drums (CC BY 4.0)",
    "styled": "composed by this script in a named style (gpchoreo, MIT), some over Groove MIDI Dataset drums "
              "(CC BY 4.0)",
    "FluidR3_GM.sf2": "FluidR3_GM soundfont (Frank Wen; Debian fluid-soundfont-gm), MIT",
    "MuseScore_General_Lite.sf3": "MuseScore_General Lite soundfont (S. Christian Collins; Debian "
                                  "musescore-general-soundfont-small), MIT",
}
PIECE_SECONDS = 150.0   # cap on one rendered piece
CROP_SECONDS = {"freedoom": 60.0, "groove": 60.0}  # a random window of these sources (their grid is whole)
GROOVE_SHARE = 0.15     # of --hours: Groove performances alone; freedoom's songs once each; the rest composed
COMPOSED_SECONDS = 110.0
SHARD_PIECES = 40
VAL_SHARE = 0.06        # pieces kept out of training (by index, from the seed)
# recipe 2 (data v2): styled songs (scripts/beat_styles.py) and Groove performances alone, no freedoom (its
# songs are in the first set already); Groove's 3/4 and 6/8 performances are always among them
STYLED_SECONDS = 180.0
GROOVE_SHARE_2 = 0.08


# ------------------------------------------------------------------------------------------ sources
def fetch(out: Path) -> Path:
    """apt-get download the Debian packages (once) and unpack them under ``out/root``."""
    debs, root = out / "debs", out / "root"
    debs.mkdir(parents=True, exist_ok=True)
    for name in DEBS:
        if not list(debs.glob(f"{name}_*.deb")):
            subprocess.run(["apt-get", "download", name], cwd=debs, check=True)
        deb = sorted(debs.glob(f"{name}_*.deb"))[-1]
        stamp = root / f".{deb.name}.unpacked"
        if not stamp.exists():
            root.mkdir(parents=True, exist_ok=True)
            subprocess.run(["dpkg-deb", "-x", str(deb), str(root)], check=True)
            stamp.write_text("ok\n")
    return root


def wad_midis(wad: Path):
    """(lump name, MIDI bytes) of every music lump (D_*) of a Doom WAD that is a standard MIDI file."""
    b = wad.read_bytes()
    _, n, off = struct.unpack("<4sii", b[:12])
    out = []
    for i in range(n):
        pos, size, name = struct.unpack("<ii8s", b[off + 16 * i:off + 16 * i + 16])
        name = name.rstrip(b"\0").decode("ascii", "replace")
        if name.startswith("D_") and b[pos:pos + 4] == b"MThd":
            out.append((name, b[pos:pos + size]))
    return out


def groove_table():
    rows = list(csv.DictReader(open(GROOVE / "info.csv", newline="")))
    return [r for r in rows if r["time_signature"] in ("4-4", "3-4", "6-8")]


def _seed_and_split(pieces, rng):
    """Number the pieces, give each its own seed and keep VAL_SHARE of them out of training."""
    for i, p in enumerate(pieces):
        p["index"] = i
        p["seed"] = int(rng.integers(2**31))
    val = set(rng.permutation(len(pieces))[: max(1, int(VAL_SHARE * len(pieces)))].tolist())
    for p in pieces:
        p["split"] = "val" if p["index"] in val else "train"
    return pieces


def plan2(seed: int, hours: float, styles=None):
    """Recipe 2's pieces (dicts), deterministic from ``seed``: styled songs and Groove performances alone
    (only styled songs of ``styles``, when given: a supplement in those styles)."""
    rng = np.random.default_rng(seed)
    beats = [r for r in groove_table() if r["beat_type"] == "beat" and float(r["duration"]) >= 20]
    triple = [r for r in beats if r["time_signature"] != "4-4"]
    quad = [r for r in beats if r["time_signature"] == "4-4"]
    n_groove = int(GROOVE_SHARE_2 * hours * 3600 / CROP_SECONDS["groove"])
    chosen = [] if styles else \
        triple + [quad[k] for k in rng.permutation(len(quad))[:max(0, n_groove - len(triple))]]
    pieces = [{"kind": "groove", "file": r["midi_filename"], "meter": r["time_signature"],
               "seconds": min(CROP_SECONDS["groove"], float(r["duration"]))} for r in chosen]
    budget = hours * 3600 - sum(p["seconds"] for p in pieces)
    names = sorted(styles or beat_styles.STYLES)
    w = np.array([beat_styles.STYLES[n]["weight"] for n in names])
    while budget > 0:
        style = names[int(rng.choice(len(names), p=w / w.sum()))]
        pieces.append({"kind": "styled", "style": style, "seconds": STYLED_SECONDS})
        budget -= 140.0  # about what a styled song lasts (they stop at a bar line before STYLED_SECONDS)
    return _seed_and_split(pieces, rng)


# ------------------------------------------------------------------------------------------ planning
def plan(root: Path, seed: int, hours: float):
    """The list of pieces (dicts), deterministic from ``seed``."""
    rng = np.random.default_rng(seed)
    pieces = []
    for wad in sorted((root / "usr/share/games/doom").glob("freedoom*.wad")):
        for name, _ in wad_midis(wad):
            pieces.append({"kind": "freedoom", "wad": wad.name, "lump": name, "seconds": CROP_SECONDS["freedoom"]})
    rows = groove_table()
    beats = [r for r in rows if r["beat_type"] == "beat" and float(r["duration"]) >= 20]
    n_groove = int(GROOVE_SHARE * hours * 3600 / CROP_SECONDS["groove"])
    for k in rng.permutation(len(beats))[:n_groove]:
        pieces.append({"kind": "groove", "file": beats[k]["midi_filename"],
                       "seconds": min(CROP_SECONDS["groove"], float(beats[k]["duration"]))})
    budget = hours * 3600 - sum(p["seconds"] for p in pieces)
    while budget > 0:
        pieces.append({"kind": "composed", "seconds": COMPOSED_SECONDS})
        budget -= COMPOSED_SECONDS
    return _seed_and_split(pieces, rng)


# ------------------------------------------------------------------------------------------ rendering
def _soundfonts(root: Path):
    return sorted(list((root / "usr/share/sounds/sf2").glob("FluidR3_GM.sf2")) +
                  list((root / "usr/share/sounds/sf3").glob("MuseScore_General*.sf3")))


def render(mid_path: Path, sf2: Path, rng, tmp: Path) -> np.ndarray:
    """fluidsynth renders a MIDI file to mono float32 at NET_SR."""
    wav = tmp / "out.wav"
    room = rng.uniform(0.0, 0.9)
    cmd = ["fluidsynth", "-ni", "-q", "-r", str(NET_SR), "-g", f"{rng.uniform(0.3, 0.8):.2f}",
           "-o", f"synth.reverb.active={int(rng.random() < 0.7)}", "-o", f"synth.reverb.room-size={room:.2f}",
           "-o", f"synth.reverb.level={rng.uniform(0.2, 0.9):.2f}",
           "-o", f"synth.chorus.active={int(rng.random() < 0.4)}",
           "-o", "synth.dynamic-sample-loading=1",  # loads only the samples a song uses: same output, faster
           "-F", str(wav), str(sf2), str(mid_path)]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=600)
    y, sr = sf.read(wav, dtype="float32", always_2d=True)
    assert sr == NET_SR, sr
    return y.mean(axis=1)


def _biquad_peak(f0, gain_db, q, sr):
    a = 10 ** (gain_db / 40)
    w = 2 * np.pi * f0 / sr
    alpha = np.sin(w) / (2 * q)
    b = np.array([1 + alpha * a, -2 * np.cos(w), 1 - alpha * a])
    den = np.array([1 + alpha / a, -2 * np.cos(w), 1 - alpha / a])
    return b / den[0], den / den[0]


def augment(y: np.ndarray, rng, sr: int = NET_SR):
    """Gain, EQ, compression, a synthetic room, noise and clipping, each drawn from ``rng``.

    Returns the signal and a dict of what was applied (for the manifest).
    """
    what = {}
    y = y.astype(np.float64)
    for _ in range(int(rng.integers(0, 4))):  # peaking EQ bands
        f0 = float(np.exp(rng.uniform(np.log(60), np.log(9000))))
        g = float(rng.uniform(-10, 10))
        b, a = _biquad_peak(f0, g, rng.uniform(0.5, 2.0), sr)
        y = signal.lfilter(b, a, y)
        what.setdefault("eq", []).append([round(f0), round(g, 1)])
    r = rng.random()
    if r < 0.1:  # a band-limited "radio" or "phone" sound
        lo, hi = rng.uniform(150, 400), rng.uniform(2500, 5000)
        y = signal.sosfilt(signal.butter(2, [lo, hi], "bandpass", fs=sr, output="sos"), y)
        what["band"] = [round(lo), round(hi)]
    elif r < 0.2:
        hi = rng.uniform(3000, 8000)
        y = signal.sosfilt(signal.butter(4, hi, "lowpass", fs=sr, output="sos"), y)
        what["lowpass"] = round(hi)
    if rng.random() < 0.25:  # a room: exponentially decaying noise
        rt = rng.uniform(0.2, 1.8)
        n = int(rt * sr)
        ir = rng.standard_normal(n) * np.exp(-6.9 * np.arange(n) / n)
        ir[0] = 0
        ir *= rng.uniform(0.1, 0.5) / np.sqrt(np.sum(ir ** 2))
        ir[0] = 1.0
        y = signal.fftconvolve(y, ir)[: y.size]
        what["room_rt60"] = round(rt, 2)
    peak = np.max(np.abs(y)) + 1e-9
    y = y / peak
    if rng.random() < 0.5:  # compression: a smoothed level over a threshold, a ratio
        env = np.sqrt(signal.lfilter([0.002], [1, -0.998], y ** 2) + 1e-12)
        thr, ratio = rng.uniform(0.05, 0.4), rng.uniform(2, 8)
        gain = np.where(env > thr, (thr * (env / thr) ** (1 / ratio)) / env, 1.0)
        y = y * gain
        y /= np.max(np.abs(y)) + 1e-9
        what["compress"] = [round(thr, 2), round(ratio, 1)]
    if rng.random() < 0.5:
        colour = rng.choice(["white", "pink", "brown"])
        nz = rng.standard_normal(y.size)
        if colour == "pink":
            nz = signal.lfilter([0.049922, -0.095993, 0.050613, -0.004408], [1, -2.494956, 2.017265, -0.522189], nz)
        elif colour == "brown":
            nz = signal.lfilter([1.0], [1, -0.995], nz)
        snr = rng.uniform(8, 40)
        nz *= np.sqrt(np.mean(y ** 2) / (np.mean(nz ** 2) + 1e-12)) * 10 ** (-snr / 20)
        y = y + nz
        what["noise"] = [str(colour), round(snr, 1)]
    level = 10 ** (rng.uniform(-24, 0) / 20)
    y = y / (np.max(np.abs(y)) + 1e-9) * level
    if rng.random() < 0.08:
        y = np.clip(y * 3, -level, level)
        what["clip"] = True
    what["level_db"] = round(20 * np.log10(level), 1)
    return y.astype(np.float32), what


def augment2(y: np.ndarray, rng, sr: int = NET_SR):
    """Recipe 2's mixing variety: a spectral tilt and more EQ before :func:`augment`."""
    what = {}
    y = y.astype(np.float64)
    if rng.random() < 0.5:  # a tilt: a first-order low or high shelf, +-9 dB
        fc = float(np.exp(rng.uniform(np.log(200), np.log(3000))))
        g = float(rng.uniform(-9, 9))
        lo = signal.sosfilt(signal.butter(1, fc, "lowpass", fs=sr, output="sos"), y)
        y = y + (10 ** (g / 20) - 1) * lo
        what["tilt"] = [round(fc), round(g, 1)]
    for _ in range(int(rng.integers(0, 3))):
        f0 = float(np.exp(rng.uniform(np.log(40), np.log(10000))))
        g = float(rng.uniform(-14, 14))
        b, a = _biquad_peak(f0, g, rng.uniform(0.4, 3.0), sr)
        y = signal.lfilter(b, a, y)
        what.setdefault("eq2", []).append([round(f0), round(g, 1)])
    y, more = augment((y / (np.max(np.abs(y)) + 1e-9)).astype(np.float32), rng, sr)
    what.update(more)
    return y, what


def make_piece(args):
    """Render one piece: (features float16, beat times, beat numbers, manifest entry)."""
    piece, root, grooves_files, beat_idx, fill_idx = args
    rng = np.random.default_rng(piece["seed"])
    fonts = _soundfonts(root)
    font = fonts[int(rng.integers(len(fonts)))]
    entry = dict(piece, soundfont=font.name, licence=LICENCES[piece["kind"]], soundfont_licence=LICENCES[font.name])
    with tempfile.TemporaryDirectory(prefix="beatdata_") as tmp:
        tmp = Path(tmp)
        if piece["kind"] == "freedoom":
            data = dict(beat_arrange_wads(root))[piece["wad"], piece["lump"]]
            mid = mido.MidiFile(file=__import__("io").BytesIO(data))
        elif piece["kind"] == "groove":
            mid = mido.MidiFile(GROOVE / piece["file"])
            kit = int(rng.choice(beat_arrange.KITS))
            mid.tracks[0].insert(0, mido.Message("program_change", channel=9, program=kit, time=0))
            entry["kit"] = kit
        elif piece["kind"] == "styled":
            grooves = beat_arrange.Grooves(grooves_files)
            mid, desc = beat_styles.compose_styled(rng, grooves, beat_idx, fill_idx, max_seconds=STYLED_SECONDS,
                                                   style=piece["style"])
            entry["composed"] = desc
        else:
            grooves = beat_arrange.Grooves(grooves_files)
            mid, desc = beat_arrange.compose(rng, grooves, beat_idx, fill_idx, max_seconds=PIECE_SECONDS)
            entry["composed"] = desc
        path = tmp / "piece.mid"
        mid.save(path)
        y = render(path, font, rng, tmp)
    times, numbers = beat_arrange.midi_grid(mid, end_seconds=y.size / NET_SR)
    crop = CROP_SECONDS.get(piece["kind"], STYLED_SECONDS + 10 if piece["kind"] == "styled" else PIECE_SECONDS)
    start = int(rng.integers(0, max(1, y.size - int(crop * NET_SR)))) if y.size > crop * NET_SR else 0
    y = y[start:start + int(crop * NET_SR)]
    keep = (times >= start / NET_SR) & (times <= (start + y.size) / NET_SR)
    times, numbers = times[keep] - start / NET_SR, numbers[keep]
    entry["crop_start"] = round(start / NET_SR, 4)
    y, what = augment2(y, rng) if piece["kind"] == "styled" else augment(y, rng)
    lead = float(rng.uniform(0, 2.0)) if rng.random() < 0.5 else 0.0  # a lead-in of silence
    if lead:
        y = np.concatenate([np.zeros(int(round(lead * NET_SR)), np.float32), y])
        times = times + round(lead * NET_SR) / NET_SR
    entry.update(augment=what, lead_in=lead, n_beats=int(times.size), audio_seconds=round(y.size / NET_SR, 3))
    feats = log_mel(y, NET_SR).astype(np.float16)
    return feats, times, numbers, entry


_WADS = {}


def beat_arrange_wads(root: Path):
    """{(wad name, lump name): MIDI bytes} of freedoom's WADs, read once per process."""
    if not _WADS:
        for wad in sorted((root / "usr/share/games/doom").glob("freedoom*.wad")):
            for name, data in wad_midis(wad):
                _WADS[wad.name, name] = data
    return _WADS.items()


def write_shard(path: Path, items):
    feats = np.concatenate([f for f, _, _, _ in items])
    frame_off = np.cumsum([0] + [f.shape[0] for f, _, _, _ in items]).astype(np.int64)
    beat_off = np.cumsum([0] + [t.size for _, t, _, _ in items]).astype(np.int64)
    times = np.concatenate([t for _, t, _, _ in items]).astype(np.float64)
    nums = np.concatenate([n for _, _, n, _ in items]).astype(np.int16)
    index = np.array([e["index"] for _, _, _, e in items], dtype=np.int64)
    val = np.array([e["split"] == "val" for _, _, _, e in items])
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, feats=feats, frame_offsets=frame_off, beat_offsets=beat_off, beat_times=times,
             beat_numbers=nums, piece_index=index, is_val=val, fps=np.int64(FPS))
    os.replace(tmp, path)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=Path("/work/beatdata"))
    ap.add_argument("--hours", type=float, default=3.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--set", default="set", help="the set's folder under --out (another seed: another folder)")
    ap.add_argument("--recipe", type=int, default=1, choices=(1, 2),
                    help="1: the first set (freedoom, Groove, beat_arrange.compose); 2: styled songs "
                         "(beat_styles.compose_styled) and Groove performances, a third or more in triple meter")
    ap.add_argument("--styles", nargs="+", choices=sorted(beat_styles.STYLES),
                    help="recipe 2: only styled songs of these styles (a supplement)")
    ap.add_argument("--debs", type=Path, help="where the Debian packages are unpacked (default: --out)")
    a = ap.parse_args(argv)
    root = fetch(a.debs or a.out)
    pieces = plan(root, a.seed, a.hours) if a.recipe == 1 else plan2(a.seed, a.hours, a.styles)
    rows = groove_table()
    files = [GROOVE / r["midi_filename"] for r in rows if r["time_signature"] == "4-4"]
    types = [r["beat_type"] for r in rows if r["time_signature"] == "4-4"]
    fill_idx = [i for i, t in enumerate(types) if t == "fill"]
    if a.recipe == 1:
        beat_idx = [i for i, t in enumerate(types) if t == "beat"]
    else:  # per Groove style, for the styles that borrow Groove drums
        styles = [r["style"].split("/")[0] for r in rows if r["time_signature"] == "4-4"]
        beat_idx = {}
        for i, (t, s) in enumerate(zip(types, styles)):
            if t == "beat":
                beat_idx.setdefault(s, []).append(i)
    out = a.out / a.set
    out.mkdir(parents=True, exist_ok=True)
    manifest = {"seed": a.seed, "hours": a.hours, "recipe": a.recipe, "styles": a.styles, "fps": FPS, "sample_rate": NET_SR, "licences": LICENCES,
                "pieces": []}
    jobs = [(p, root, files, beat_idx, fill_idx) for p in pieces]
    t0 = time.time()
    shard, k = [], 0
    with Pool(a.jobs) as pool:
        for feats, times, numbers, entry in pool.imap(make_piece, jobs):
            shard.append((feats, times, numbers, entry))
            manifest["pieces"].append(entry)
            if len(shard) == SHARD_PIECES:
                write_shard(out / f"shard_{k:04d}.npz", shard)
                shard, k = [], k + 1
            print(f"{len(manifest['pieces'])}/{len(pieces)} {entry['kind']:9s} {entry['audio_seconds']:7.1f} s "
                  f"{entry['n_beats']:4d} beats  ({time.time() - t0:.0f} s)", flush=True)
    if shard:
        write_shard(out / f"shard_{k:04d}.npz", shard)
    (out / "manifest.json").write_text(json.dumps(manifest, indent=1))
    total = sum(e["audio_seconds"] for e in manifest["pieces"])
    print(f"done: {len(pieces)} pieces, {total / 3600:.2f} h of audio in {k + 1} shards, {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
