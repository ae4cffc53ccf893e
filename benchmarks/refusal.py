"""What the beat tracker refuses: many seeded synthetic non-music signals, and every real song and excerpt.

Makes: README, Figures: the rows "what is refused" (seeded non-music) and "music refused" (``--no-synthetic``).

::

    python benchmarks/refusal.py --first-seed 4 --no-real   # held-out non-music
    python benchmarks/refusal.py --no-synthetic             # every song and excerpt

Non-music (all seeded; lengths 5-120 s): white, pink and brown noise; noise bursts at random times; clicks
at random times; speech-like signals (harmonic glottal pulses through moving formants, random pitch
contours, syllable-rate amplitude modulation, pauses, a little breath noise), and the same with every
syllable the same length (a chant); real synthesized speech from ``espeak-ng`` where it is installed
(several voices, speeds, pitches, languages and texts; with pauses between sentences, and reading on
without them), and espeak-ng words spoken one per beat (speech as
periodic as a metronome); silence, near-silence (dither) and a constant hum with noise. Each must be
refused (:class:`gpchoreo.errors.NoBeatError`). espeak-ng audio is made in a temporary folder at run time
and never kept. Seeds 0-3 (the default) are the ones the speech sign's constants were set on
(:mod:`gpchoreo.music.speech`); ``--first-seed 4`` draws held-out signals of the same kinds.

Music: every song of ``benchmarks/beats.py``'s TUNE and REPORT parts, whole and cut into its excerpts
(:func:`beats.excerpt_cuts`), and 5-s cuts at the song's start and at each excerpt's start; each must be
danced (tracked, not refused). The table prints the onset steadiness (``z``,
:func:`gpchoreo.music.tempo.estimate_tempo`), the held-pitch share
(:func:`gpchoreo.music.tonality.held_pitches`) and the speech sign's gap share and bass level
(:mod:`gpchoreo.music.speech`) of every signal, so the margin of each test shows, and the confidence line
of everything danced below :data:`gpchoreo.music.confidence.Z_REFUSE` or with gaps.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from gpchoreo.errors import NoBeatError  # noqa: E402
from gpchoreo.io.audio import load_audio  # noqa: E402
from gpchoreo.music.confidence import Z_REFUSE  # noqa: E402
from gpchoreo.music.features import compute_features  # noqa: E402
from gpchoreo.music.speech import bass_level, gap_share  # noqa: E402
from gpchoreo.music.tempo import estimate_tempo  # noqa: E402
from gpchoreo.music.tonality import held_pitches  # noqa: E402
from gpchoreo.music.tracking import track_beats  # noqa: E402

SR = 22050
LENGTHS = (5.0, 12.0, 30.0, 60.0, 120.0)

def coloured_noise(rng, n, exponent):
    """Noise with power ~ 1/f**exponent (0 white, 1 pink, 2 brown), unit standard deviation."""
    spec = np.fft.rfft(rng.standard_normal(n))
    f = np.fft.rfftfreq(n, 1.0 / SR)
    spec[1:] /= f[1:] ** (exponent / 2)
    spec[0] = 0
    x = np.fft.irfft(spec, n)
    return x / x.std()

def bursts(rng, n):
    """Noise bursts (20-600 ms, random colour) at random times, Poisson at 0.5-4 per second."""
    y = np.zeros(n)
    t = 0.0
    rate = rng.uniform(0.5, 4.0)
    while True:
        t += rng.exponential(1.0 / rate)
        a = int(t * SR)
        if a >= n:
            return y
        m = min(n - a, int(rng.uniform(0.02, 0.6) * SR))
        env = np.exp(-np.arange(m) / (rng.uniform(0.01, 0.2) * SR))
        y[a:a + m] += rng.uniform(0.1, 1.0) * coloured_noise(rng, max(m, 8), rng.uniform(0, 2))[:m] * env

def clicks(rng, n):
    """Single-sample clicks (and short ticks) at random times."""
    y = 0.001 * rng.standard_normal(n)
    k = rng.poisson(rng.uniform(1.0, 8.0) * n / SR)
    for a in rng.integers(0, n - 64, size=k):
        y[a:a + 32] += rng.uniform(0.2, 1.0) * np.exp(-np.arange(32) / 4.0) * rng.choice([-1, 1])
    return y

def speech_like(rng, n, regular=False):
    """Harmonic glottal pulses (random pitch contour around a speaker's mean), two or three moving
    formants, syllables at 3-6 per second with a pause every few words, breath noise. ``regular``:
    every syllable the same length and every word four syllables (a chant, a recited verse: speech
    whose onsets are as periodic as a drum's)."""
    from scipy.signal import lfilter

    t = np.arange(n) / SR
    mean_f0 = rng.uniform(90.0, 240.0)
    # pitch: slow random walk (phrase declination) plus a rise or fall per syllable
    walk = np.cumsum(rng.standard_normal(n // 512 + 2)) * 0.01
    f0 = mean_f0 * np.exp(np.interp(t, np.arange(walk.size) * 512 / SR, walk - walk.mean()))
    syl_rate = rng.uniform(3.0, 6.0)
    n_syl = int(n / SR * syl_rate) + 4
    edges = np.cumsum((np.ones(n_syl) if regular else rng.uniform(0.6, 1.4, size=n_syl)) / syl_rate)
    idx = np.searchsorted(edges, t)
    contour = rng.uniform(-0.15, 0.15, size=edges.size + 1)
    frac = (t - np.concatenate([[0], edges])[idx]) / np.diff(np.concatenate([[0], edges, [edges[-1] + 1]]))[idx]
    f0 *= np.exp(contour[idx] * (frac - 0.5))
    phase = np.cumsum(f0 / SR)
    pulses = np.diff(np.floor(phase), prepend=0.0)  # one impulse per glottal period
    source = lfilter([1.0], [1.0, -0.97], pulses)   # -6 dB/octave glottal roll-off
    # syllable envelope, and pauses (0.2-0.8 s) between words
    env = np.sin(np.pi * np.clip(frac, 0, 1)) ** 2
    word = np.arange(edges.size + 1) // 4 if regular else np.cumsum(rng.integers(1, 5, size=edges.size + 1))
    pause = np.zeros(edges.size + 1, bool)
    for w in np.unique(word):
        if rng.uniform() < 0.35:
            pause[word == w] = True
    env = env * ~pause[idx]
    voiced = source * env + 0.05 * rng.standard_normal(n) * env
    # formants move per syllable
    out = np.zeros(n)
    for lo, hi in ((300, 900), (900, 2300), (2300, 3200)):
        fc = rng.uniform(lo, hi, size=edges.size + 1)[idx]
        block = 1024
        for a in range(0, n, block):
            f = fc[a]
            r = np.exp(-np.pi * 120.0 / SR)
            c = 2 * r * np.cos(2 * np.pi * f / SR)
            out[a:a + block] += lfilter([1 - r], [1, -c, r * r], voiced[a:a + block])
    return out / max(out.std(), 1e-9)

ESPEAK_TEXTS = ["The quick brown fox jumps over the lazy dog while the weather report says rain is coming "
                "tomorrow afternoon, so bring an umbrella and a warm coat.",
                "In the beginning the committee met every second Tuesday to discuss the budget, the parking "
                "rules and the new library, and nobody ever agreed on anything at all.",
                "Please remember that the train to the airport leaves from platform nine at a quarter past "
                "seven, and the next one is not until half past eight in the evening."]

def espeak(rng, n):
    """Speech synthesized by espeak-ng: sentences one after another (each a random text, voice and speed,
    pauses of 0.2-1.5 s between them) until n samples; None without espeak-ng."""
    exe = shutil.which("espeak-ng")
    if exe is None:
        return None
    parts, total = [], 0
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "s.wav"
        while total < n:
            voice = rng.choice(["en", "en+f3", "en+m3", "de", "fr", "ja", "es"])
            text = ESPEAK_TEXTS[int(rng.integers(len(ESPEAK_TEXTS)))]
            words = text.split()
            a = int(rng.integers(0, len(words) // 2))
            text = " ".join(words[a:a + int(rng.integers(6, len(words) - a + 1))])
            subprocess.run([exe, "-v", str(voice), "-s", str(int(rng.integers(120, 210))), "-p",
                            str(int(rng.integers(20, 80))), "-w", str(out), text], check=True, capture_output=True)
            y, _ = load_audio(out, sr=SR)
            parts += [y.astype(np.float64), np.zeros(int(rng.uniform(0.2, 1.5) * SR))]
            total += y.size + parts[-1].size
    return np.concatenate(parts)[:n]

def espeak_fluent(rng, n):
    """espeak-ng reading all the texts on, without pauses between sentences (one voice and speed per
    signal; repeated until n samples). None without espeak-ng."""
    exe = shutil.which("espeak-ng")
    if exe is None:
        return None
    voice = str(rng.choice(["en", "en+f3", "en+m3", "de", "fr", "ja", "es"]))
    speed, pitch = int(rng.integers(120, 230)), int(rng.integers(20, 80))
    with tempfile.TemporaryDirectory() as d:
        y = _say(exe, " ".join(ESPEAK_TEXTS), voice, speed, pitch, Path(d) / "s.wav")
    return np.tile(y, n // y.size + 1)[:n]

def _say(exe, text, voice, speed, pitch, path):
    """One espeak-ng utterance as float64 samples at SR, its leading and trailing silence cut."""
    subprocess.run([exe, "-v", voice, "-s", str(speed), "-p", str(pitch), "-w", str(path), text], check=True,
                   capture_output=True)
    y, _ = load_audio(path, sr=SR)
    loud = np.flatnonzero(np.abs(y) > 0.01 * max(np.abs(y).max(), 1e-9))
    return y[loud[0]:loud[-1] + 1].astype(np.float64) if loud.size else y.astype(np.float64)

def espeak_on_grid(rng, n):
    """espeak-ng words spoken one at a time on a steady beat (90-140 BPM, a word every beat, a longer one
    over two), one voice per signal: speech as regular as a metronome, as in a counted-in rehearsal or a
    rap without its music. None without espeak-ng."""
    exe = shutil.which("espeak-ng")
    if exe is None:
        return None
    voice = str(rng.choice(["en", "en+f3", "en+m3", "de", "fr", "es"]))
    speed, pitch = int(rng.integers(150, 220)), int(rng.integers(20, 80))
    words = " ".join(ESPEAK_TEXTS).replace(",", "").replace(".", "").split()
    period = 60.0 / rng.uniform(90.0, 140.0)
    y = np.zeros(n)
    cache = {}
    with tempfile.TemporaryDirectory() as d:
        t = 0.0
        while int(t * SR) < n:
            w = words[int(rng.integers(len(words)))]
            if w not in cache:
                cache[w] = _say(exe, w, voice, speed, pitch, Path(d) / "w.wav")
            a, seg = int(t * SR), cache[w][: int(2 * period * SR)]
            m = min(seg.size, n - a)
            y[a:a + m] += seg[:m]
            t += period * (1 if seg.size < period * SR else 2)
    return y

def hum(rng, n):
    """A constant mains hum (50 or 60 Hz and harmonics) under pink noise: a recording with nothing in it."""
    t = np.arange(n) / SR
    f = rng.choice([50.0, 60.0])
    y = sum(0.3 / k * np.sin(2 * np.pi * k * f * t + rng.uniform(0, 6.3)) for k in range(1, 6))
    return y + 0.3 * coloured_noise(rng, n, 1.0)

KINDS = {"white noise": lambda r, n: coloured_noise(r, n, 0.0), "pink noise": lambda r, n: coloured_noise(r, n, 1.0),
         "brown noise": lambda r, n: coloured_noise(r, n, 2.0), "noise bursts": bursts, "clicks": clicks,
         "speech-like": speech_like, "chant-like": lambda r, n: speech_like(r, n, regular=True),
         "espeak speech": espeak, "espeak, fluent": espeak_fluent, "espeak on a beat": espeak_on_grid,
         "hum + noise": hum,
         "dither": lambda r, n: 3e-5 * r.standard_normal(n), "silence": lambda r, n: np.zeros(n)}

def measure(y, sr=SR):
    """(steadiness, (held-pitch share, semitones), (gap share, bass dB), None if tracked else the refusal
    line, confidence line)."""
    y = np.asarray(y, np.float32)
    feat = compute_features(y, sr)
    _, z = estimate_tempo(feat.onset + feat.low, feat.fps)
    held = held_pitches(y, sr)
    speech = (gap_share(feat.level, feat.fps), bass_level(y, sr))
    try:
        grid = track_beats(y, sr)
    except NoBeatError as exc:
        return z, held, speech, str(exc), ""
    conf = getattr(grid, "confidence", None)
    return z, held, speech, None, conf.describe() if conf is not None else ""

def _why(refused):
    """Which test refused: 'speech', 'onsets' or 'other'."""
    return "speech" if "sounds like speech" in refused else "onsets" if "periodic than noise" in refused else "other"

def synthetic(seeds):
    print(f"== synthetic non-music: seeds {seeds[0]}-{seeds[-1]} x {len(LENGTHS)} lengths {LENGTHS} s per kind "
          f"(must be refused)")
    print(f"  {'kind':16s} {'n':>3s} {'refused':>7s} {'by speech':>9s} {'z max':>6s} {'held max':>8s} "
          f"{'held median':>11s} {'notes max':>9s} {'gaps min':>8s} {'bass max':>8s}")
    total = accepted = 0
    by_length = {}
    for kind, make in KINDS.items():
        zs, hs, ss, ref, by_speech = [], [], [], 0, 0
        for seed in seeds:
            for length in LENGTHS:
                rng = np.random.default_rng([seed, int(length), len(kind)])
                y = make(rng, int(length * SR))
                if y is None:
                    continue
                y = 0.2 * y / max(np.abs(y).max(), 1e-9) if np.abs(y).max() > 1e-3 else y
                z, held, speech, refused, conf = measure(y)
                zs.append(z)
                hs.append(held)
                ss.append(speech)
                ref += refused is not None
                by_speech += refused is not None and _why(refused) == "speech"
                n, a = by_length.get(length, (0, 0))
                by_length[length] = (n + 1, a + (refused is None))
                if refused is None:
                    print(f"    ACCEPTED {kind} seed {seed} {length:.0f} s: z {z:.2f}, held {held[0]:.3f} on "
                          f"{held[1]} semitones, gaps {speech[0]:.3f}, bass {speech[1]:.1f} dB, {conf}")
        if not zs:
            print(f"  {kind:16s} (not available)")
            continue
        total += len(zs)
        accepted += len(zs) - ref
        share = [h[0] for h in hs]
        print(f"  {kind:16s} {len(zs):3d} {ref:7d} {by_speech:9d} {max(zs):6.2f} {max(share):8.3f} "
              f"{np.median(share):11.3f} {max(h[1] for h in hs):9d} {min(g for g, _ in ss):8.3f} "
              f"{max(b for _, b in ss):8.1f}")
    print("  accepted by length: " + ", ".join(f"{length:.0f} s {a} of {n}" for length, (n, a) in by_length.items()))
    print(f"  non-music accepted: {accepted} of {total}")

def real(parts):
    import beats as bench

    print(f"== real music (must be danced): whole songs, their excerpts, and 5-s cuts (at 0 s and at each "
          f"excerpt's start); z < {Z_REFUSE} or gaps >= 0.05 shown")
    for part, songs in parts.items():
        for label, short in (("songs and excerpts", False), ("5-s cuts", True)):
            n = refused = 0
            why = {}
            for rel, _genre, _meter in songs:
                y, sr = load_audio(bench.DATA / rel)
                cuts = [(0.0, y.size / sr)] + bench.excerpt_cuts(rel, y.size / sr)
                if short:
                    cuts = [(start, 5.0) for start, _ in cuts]
                for start, length in cuts:
                    seg = y[int(round(start * sr)):int(round((start + length) * sr))]
                    z, held, speech, ref, conf = measure(seg, sr)
                    n += 1
                    refused += ref is not None
                    if ref is not None:
                        why[_why(ref)] = why.get(_why(ref), 0) + 1
                    if ref is not None or z < Z_REFUSE or speech[0] >= 0.05:
                        print(f"  {part} {rel:40s} {start:6.1f} {length:5.0f} z {z:5.2f} held {held[0]:.3f} on "
                              f"{held[1]:2d} gaps {speech[0]:.3f} bass {speech[1]:6.1f}: "
                              f"{'REFUSED: ' + ref if ref else conf}")
            print(f"  {part} {label}: {n}, {refused} refused" + (f" ({why})" if why else ""))

def main():
    import beats as bench

    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--first-seed", type=int, default=0, help="0: the seeds the speech sign was set on; 4: held out")
    ap.add_argument("--part", choices=("tune", "report", "all"), default="all")
    ap.add_argument("--no-real", action="store_true")
    ap.add_argument("--no-synthetic", action="store_true")
    a = ap.parse_args()
    if not a.no_synthetic:
        synthetic(list(range(a.first_seed, a.first_seed + a.seeds)))
    if not a.no_real:
        parts = {"TUNE": bench.TUNE, "REPORT": bench.REPORT}
        if a.part != "all":
            parts = {a.part.upper(): parts[a.part.upper()]}
        real(parts)

if __name__ == "__main__":
    main()
