"""The face's figures (issue 23), run by ``python benchmarks/dance.py --face``: lip sync against real and known
vocal timelines, blinks, vowels, cost. A helper of benchmarks/dance.py (the face is part of the dance; the folder
keeps to twelve scripts). Makes: README, "The face": the table "the face, measured".

1. WAVEFILE's song against its creator's lip track (wavefile_v2.vmd, audio frame 155): balanced accuracy of the
   8-frame open windows and the 15-frame smoothed mouth correlation over the whole track (what
   `gpchoreo evaluate DANCE --ref wavefile_v2.vmd` prints), over its first half (frames 0-1503: what the voice
   thresholds were tuned on), its second half (held out) and the song's frames alone (from frame 155: the
   closed intro before the song is easy). Also the mono fallback (the song mixed down), and the naive baseline
   (the harmonic part's loudness in 250-3500 Hz over a threshold), for scale.
2. A synthetic check the thresholds never saw: espeak-ng speaks phrases at known times over a stereo
   instrumental (vibe_ace, brahms from songs_more), the voice in the centre at 0 and -4 dB against the backing
   (also panned off-centre with a little stereo echo, and mixed to mono); the truth is where the clean voice
   sounds. Skipped without espeak-ng (`apt-get install espeak-ng`).
3. Blinks a minute and their CV, top vowel share, open share, morph keys: of the WAVEFILE face; and how often its
   vowel is the real track's, on the frames both have the mouth open, against chance (the product of the two
   tracks' vowel shares), over the whole track and its held-out half.
4. Cost on a 4-minute stereo mp3 (WAVEFILE's song three times, cut at 240 s), target <= 3 s on top of the dance:
   decoding the song with its channels + the voice + the keys, in this process (median of 3) and in a fresh
   process (first run, empty NUMBA_CACHE_DIR: nothing of the face uses numba); and end to end, `gpchoreo dance`
   with `--face full` against `--face off`, each twice in fresh processes (the dance decodes the song once for
   both, so its face costs less than the first figures).

Run: python benchmarks/dance.py --face [--no-synthetic]
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
SONG = DATA / "songs" / "wavefile_short.mp3"
REAL = DATA / "dances" / "wavefile" / "wavefile_v2.vmd"
START = 155
HALF = 1504                    # the middle of the track, on an 8-frame window boundary
INSTRUMENTALS = ("vibe_ace.ogg", "brahms_hungarian_dance_5.ogg")


def face_of(stereo, sr, start, n_frames=None):
    """Morph keys and the frame count of the default style's face for samples, the song at VMD frame ``start``."""
    from gpchoreo.learn.face_stats import face_stats_of
    from gpchoreo.learn.style import load_default_style
    from gpchoreo.make.face import face_for_song
    from gpchoreo.make.timeline import output_times

    times = output_times(len(stereo) / sr, start, 30.0)
    return face_for_song(stereo, sr, times, stats=face_stats_of(load_default_style())), len(times)


def row(name, mouth, real, parts):
    from gpchoreo.measure.face_metrics import compare_mouths

    cells = []
    for label, a, b in parts:
        ba, r = compare_mouths(mouth, real, a, b)
        cells.append(f"{label} {ba:.3f} / {r:.3f}")
    print(f"  {name:34s} " + "   ".join(cells))


def naive_mouth(mono, sr, start, n_frames, threshold_q):
    """The issue's baseline: the harmonic part's loudness in 250-3500 Hz, open above a percentile of it."""
    import librosa

    S = np.abs(librosa.stft(mono, n_fft=2048, hop_length=735))
    H, _ = librosa.decompose.hpss(S)
    f = librosa.fft_frequencies(sr=sr, n_fft=2048)
    band = (f >= 250) & (f <= 3500)
    loud = 10 * np.log10((H[band] ** 2).sum(axis=0) + 1e-10)
    frames = np.arange(n_frames) - start
    inside = (frames >= 0) & (frames < len(loud))
    x = np.where(inside, loud[np.clip(frames, 0, len(loud) - 1)], -200.0)
    return np.where(x > np.percentile(loud, threshold_q), 0.5, 0.0)


def wavefile(stereo, sr):
    from gpchoreo.body.face import blink_onsets, blink_stats, mouth_curve, top_vowel_share
    from gpchoreo.io.vmd import read_vmd
    from gpchoreo.measure.face_metrics import open_windows

    real_vmd = read_vmd(REAL)
    real = mouth_curve(real_vmd, real_vmd.n_frames)
    parts = [("whole", 0, None), ("1st half (tuned)", 0, HALF), ("2nd half (held out)", HALF, None),
             ("song only", START, None)]
    print("1. WAVEFILE against its real lip track: balanced accuracy / mouth correlation")
    keys, n = face_of(stereo, sr, START)
    row("gpchoreo (stereo)", mouth_curve(keys, n), real, parts)
    mono = stereo.mean(axis=1)
    mkeys, mn = face_of(mono, sr, START)
    row("gpchoreo, song mixed to mono", mouth_curve(mkeys, mn), real, parts)
    for q in (10, 20):
        row(f"naive baseline (open above p{q})", naive_mouth(mono, sr, START, n, q), real, parts)
    rate, cv = blink_stats(blink_onsets(keys, n), n)
    print("3. the WAVEFILE face (stereo):")
    print(f"  blinks {rate:.1f} a minute, CV {cv:.2f}; top vowel share {top_vowel_share(keys, n):.2f}; "
          f"open share {open_windows(mouth_curve(keys, n)).mean():.2f}; {len(keys)} morph keys over {n} frames")
    for label, a in (("whole", 0), ("held-out half", HALF)):
        agree, chance = vowel_agreement(keys, real_vmd, a)
        print(f"  vowel as the real track's ({label}): {agree:.2f} of the frames both open (chance {chance:.2f})")
    rr, rcv = blink_stats(blink_onsets(real_vmd, real_vmd.n_frames), real_vmd.n_frames)
    print(f"  (the real track: blinks {rr:.1f} a minute, CV {rcv:.2f}, top vowel share "
          f"{top_vowel_share(real_vmd, real_vmd.n_frames):.2f}, open share {open_windows(real).mean():.2f})")


def vowel_agreement(keys, real_vmd, start=0):
    """(share of frames where both mouths are open with the same largest vowel, the share chance would give)."""
    from gpchoreo.body.face import VOWELS
    from gpchoreo.io.morphs import sample_morphs

    n = real_vmd.n_frames
    a, r = sample_morphs(keys, VOWELS, n)[start:], sample_morphs(real_vmd, VOWELS, n)[start:]
    both = (a.max(axis=1) > 0.2) & (r.max(axis=1) > 0.2)
    va, vr = a.argmax(axis=1)[both], r.argmax(axis=1)[both]
    chance = float((np.bincount(va, minlength=5) / len(va) * np.bincount(vr, minlength=5) / len(vr)).sum())
    return float((va == vr).mean()), chance


PHRASES = ["the night is bright and we are dancing", "hold my hand and sing along with me",
           "every star is shining on the way home", "never let the music fade away",
           "one more time we go around again", "call my name and I will answer you",
           "over the sea and under the moon", "we can fly when the morning comes"]


def synthetic_vocal(duration, sr, seed, tmp):
    """A spoken vocal line over ``duration`` s: an intro, two verses of phrases with rests, a break, an outro.

    Returns the clean vocal (n,) and the truth (per 30 fps frame, the voice sounding)."""
    from gpchoreo.io.audio import load_audio

    rng = np.random.default_rng(seed)
    voice = np.zeros(int(duration * sr), dtype=np.float32)
    t = 0.12 * duration                                   # instrumental intro
    brk = (0.45 * duration, 0.58 * duration)              # instrumental break
    end = 0.88 * duration                                 # outro
    i = 0
    while t < end:
        if brk[0] <= t < brk[1]:
            t = brk[1]
            continue
        wav = Path(tmp) / f"p{seed}_{i}.wav"
        text = PHRASES[(i + seed) % len(PHRASES)]
        subprocess.run(["espeak-ng", "-v", "en-us", "-p", str(int(rng.integers(40, 80))), "-s",
                        str(int(rng.integers(130, 170))), "-w", str(wav), text], check=True)
        clip, _ = load_audio(wav, sr=sr)
        a = int(t * sr)
        b = min(len(voice), a + len(clip))
        voice[a:b] += clip[:b - a]
        t += len(clip) / sr + rng.uniform(0.4, 1.6)
        i += 1
    hop = sr // 30
    n = len(voice) // hop
    rms = np.sqrt((voice[:n * hop].reshape(n, hop).astype(np.float64) ** 2).mean(axis=1))
    sounding = rms > rms.max() * 10 ** (-35 / 20)
    # a stop inside a word (under 0.15 s) is no rest: the mouth of a singer stays in the line
    from scipy import ndimage
    sounding = ndimage.binary_closing(np.r_[False, sounding, False], structure=np.ones(5))[1:-1]
    return voice, sounding


def echo(x, sr, delays, gain):
    """A little stereo echo: the input plus delayed copies (different per channel)."""
    y = x.copy()
    for d in delays:
        k = int(d * sr)
        y[k:] += gain * x[:-k]
    return y


def synthetic(sr):
    from gpchoreo.body.face import mouth_curve
    from gpchoreo.io.audio import load_audio

    if shutil.which("espeak-ng") is None:
        print("2. synthetic check skipped: no espeak-ng (apt-get install espeak-ng)")
        return
    print("2. synthetic mixes (espeak-ng over an instrumental), against the known vocal timeline:")
    with tempfile.TemporaryDirectory() as tmp:
        for seed, name in enumerate(INSTRUMENTALS):
            music, _ = load_audio(DATA / "songs_more" / name, sr=sr, mono=False)
            music = music[:, :2]
            voice, truth = synthetic_vocal(len(music) / sr, sr, seed, tmp)
            on = np.repeat(truth, sr // 30)[:len(voice)]
            on = np.r_[on, np.zeros(len(voice) - len(on), bool)]
            v_rms = np.sqrt(np.mean(voice[on] ** 2))
            m_rms = np.sqrt(np.mean(music[on] ** 2))
            real = np.where(truth, 0.5, 0.0)
            parts = [("whole", 0, None)]
            for db in (0.0, -4.0):
                g = m_rms / v_rms * 10 ** (db / 20)
                v = voice * g
                centred = music + v[:, None]
                pan = music + np.stack([echo(v, sr, (0.031, 0.089), 0.3) * 0.58,
                                        echo(v, sr, (0.047, 0.113), 0.3) * 0.42], axis=1)
                for label, mix in ((f"centre, {db:+.0f} dB", centred), (f"off-centre + echo, {db:+.0f} dB", pan),
                                   (f"mono, {db:+.0f} dB", centred.mean(axis=1))):
                    peak = np.abs(mix).max()
                    mix = (mix / peak * 0.9).astype(np.float32) if peak > 0.9 else mix.astype(np.float32)
                    keys, n = face_of(mix, sr, 0)
                    row(f"{name.split('.')[0]}: {label}", mouth_curve(keys, n), real, parts)


def cost(stereo, sr):
    from gpchoreo.io.audio import load_audio

    print("4. cost of the face on a 4-minute stereo mp3 (decode with channels + voice + keys):")
    with tempfile.TemporaryDirectory() as tmp:
        song = Path(tmp) / "four_minutes.mp3"
        long = np.tile(stereo, (3, 1))[:240 * sr]
        import imageio_ffmpeg
        ff = imageio_ffmpeg.get_ffmpeg_exe()
        raw = Path(tmp) / "x.f32"
        long.astype("<f4").tofile(raw)
        subprocess.run([ff, "-loglevel", "error", "-f", "f32le", "-ar", str(sr), "-ac", "2", "-i", str(raw),
                        "-b:a", "192k", str(song)], check=True)
        runs = []
        for _ in range(3):
            t0 = time.perf_counter()
            x, _ = load_audio(song, sr=sr, mono=False)
            face_of(x, sr, 0)
            runs.append(time.perf_counter() - t0)
        print(f"  in this process: median {np.median(runs):.2f} s (runs {', '.join(f'{r:.2f}' for r in runs)})")
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "numba"))
        code = ("import time, sys; t0 = time.perf_counter(); sys.path.insert(0, %r); import _face as F; "
                "from gpchoreo.io.audio import load_audio; t1 = time.perf_counter(); "
                "x, sr = load_audio(%r, sr=22050, mono=False); F.face_of(x, sr, 0); "
                "print(f'{time.perf_counter() - t1:.2f} {t1 - t0:.2f}')") % (str(Path(__file__).parent), str(song))
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
        face_s, import_s = out.stdout.split()
        print(f"  in a fresh process, first run: {face_s} s (after {import_s} s of imports the dance has made anyway)")
        walls = {}
        for mode in ("off", "full", "off", "full"):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "gpchoreo", "-q", "dance", str(song), "-o",
                            str(Path(tmp) / f"{mode}.vmd"), "--face", mode], env=env, check=True)
            walls.setdefault(mode, []).append(time.perf_counter() - t0)
        print(f"  gpchoreo dance, fresh processes: --face off {min(walls['off']):.1f} s, --face full "
              f"{min(walls['full']):.1f} s (best of 2 each): the face adds {min(walls['full']) - min(walls['off']):.1f} s")


def run(synthetic_mixes: bool = True) -> int:
    """Every face figure (``benchmarks/dance.py --face``; ``synthetic_mixes=False``: ``--no-synthetic``)."""
    from gpchoreo.io.audio import load_audio
    from gpchoreo.music.voice import SR

    stereo, sr = load_audio(SONG, sr=SR, mono=False)
    wavefile(stereo, sr)
    if synthetic_mixes:
        synthetic(sr)
    cost(stereo, sr)
    return 0
