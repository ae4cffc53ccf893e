"""Where the lead voice sings in a mix, its syllables and a rough vowel colour: audio -> arrays, no model, no MMD.

The lead vocal of a produced song is mixed to the centre: the same signal in both channels. Its harmonics stand
out of the spectrum as narrow peaks between 1 and 4 kHz, where the voice's formants put their energy and most
backing (bass, kick, pads) has little. So the voice is measured as the energy of the time-frequency bins that are
both *centred* (left and right agree in level and phase) and *peaky* (well above their spectral neighbourhood),
in 1-4 kHz. A mono file has no centre to find; there the peaky energy alone is used (it cannot tell a centred
voice from a keyboard, and scores lower: see the README's face figures).

The voice sings where that energy is within :data:`DROP_DB` of its running median over :data:`CONTEXT` seconds
(a rest or an instrumental break drops well below the sung lines around it) and not far below the song's loud
vocal level (:data:`GLOBAL_DB`: an instrumental intro, whose running median is itself low, stays quiet).
Syllables start where the energy rises steeply (:data:`ONSET_DB` dB in :data:`ONSET_SPAN` s).
The vowel colour is the centred spectrum's balance of the first-formant region (250-1000 Hz) against the second
(1000-3000 Hz), each as an energy-weighted mean frequency.

Tried and not kept: a minimum rest (rests under 0.1-0.4 s ignored) moved WAVEFILE's first half by -0.02..+0.01 in
balanced accuracy and cost the held-out half up to 0.06; a learned classifier (logistic regression on loudness,
MFCC and their variances, trained on the first half) fit it perfectly and scored 0.59 on the second; the
frame-to-frame pitch movement of spectral peaks (vibrato, glides) and the voice's ratio to the side channel told
sung from unsung no better than the energy itself (AUC 0.52-0.63).

All thresholds were tuned on the first half of WAVEFILE's song against its creator's lip track and checked on
the second half and on a synthetic mix whose vocal timeline is known (``python benchmarks/dance.py --face``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import fft as sfft, ndimage

from .spectrum import frame_chunks

__all__ = ["VoiceAnalysis", "analyse_voice", "bar_loudness", "SR", "HOP"]

#: Analysis sample rate (the songs are decoded at it), FFT window and hop, samples: 46 ms windows every 11.6 ms.
SR = 22050
N_FFT = 1024
HOP = 256
#: The voice's band, Hz.
BAND = (1000.0, 4000.0)
#: Formant regions for the vowel colour, Hz.
F1_BAND = (250.0, 1000.0)
F2_BAND = (1000.0, 3000.0)
#: A bin is centred when its left/right level ratio and phase agreement both exceed this.
CENTRE = 0.9
#: A bin is peaky when its log power exceeds the mean over 15 neighbouring bins by this (natural log: 1 = 4.3 dB).
PEAK = 1.0
#: Smoothing of the voice energy before the decision, seconds.
SMOOTH = 0.1
#: Running median of the voice energy, seconds: what "the sung lines around it" means.
CONTEXT = 6.0
#: The voice rests where its energy drops more than this below the running median, dB.
DROP_DB = 4.0
#: ... or more than this below the song's loud vocal level (its 90th percentile), dB.
GLOBAL_DB = 18.0
#: A syllable onset: the energy rises by ONSET_DB within ONSET_SPAN seconds; onsets at least MIN_SYLLABLE apart.
ONSET_DB = 3.0
ONSET_SPAN = 0.05
MIN_SYLLABLE = 0.12
#: Audio analysed per block, seconds (bounds memory on long songs).
CHUNK_SECONDS = 30.0


@dataclass(frozen=True)
class VoiceAnalysis:
    """The lead voice of a song, frame by frame.

    Attributes
    ----------
    fps : float
        Analysis frames per second (``SR / HOP``); frame ``i`` is centred on ``i / fps`` seconds.
    energy : ndarray, shape (n,)
        The voice's energy (centred peaky bins in 1-4 kHz), dB, smoothed over :data:`SMOOTH` seconds.
    sung : ndarray of bool, shape (n,)
        Where the voice sings.
    level : ndarray, shape (n,)
        How loud the voice is within the song, 0 (its rests) .. 1 (its loudest), 0 where it does not sing.
    onsets : ndarray of int, shape (n_syllables,)
        Frames where syllables start, increasing, all inside sung frames.
    f1, f2 : ndarray, shape (n,)
        Energy-weighted mean frequency of the voice's spectrum in the first and second formant regions, Hz.
    stereo : bool
        Whether a centre could be found (a stereo file); False: the mono fallback.
    """

    fps: float
    energy: np.ndarray
    sung: np.ndarray
    level: np.ndarray
    onsets: np.ndarray
    f1: np.ndarray
    f2: np.ndarray
    stereo: bool

    @property
    def n_frames(self) -> int:
        return len(self.energy)


def _band(freqs: np.ndarray, band) -> slice:
    lo, hi = np.searchsorted(freqs, band)
    return slice(int(lo), int(hi))


def _frame_features(channels: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per STFT frame: the voice's energy (linear), and its f1 / f2 region mean frequencies (Hz).

    ``channels`` (n, c): c = 1 (mono fallback) or 2 (left, right). Frame ``i`` is centred on sample ``i * HOP``.
    """
    freqs = np.fft.rfftfreq(N_FFT, 1.0 / SR)
    wide = _band(freqs, (F1_BAND[0], BAND[1]))
    f_wide = freqs[wide]
    voice = (f_wide >= BAND[0]) & (f_wide < BAND[1])
    r1 = (f_wide >= F1_BAND[0]) & (f_wide < F1_BAND[1])
    r2 = (f_wide >= F2_BAND[0]) & (f_wide < F2_BAND[1])
    n_frames = 1 + channels.shape[0] // HOP
    energy = np.zeros(n_frames)
    f1 = np.zeros(n_frames)
    f2 = np.zeros(n_frames)
    # the channels' blocks side by side: the same frames of left and right
    for block in zip(*(frame_chunks(ch, SR, N_FFT, HOP, CHUNK_SECONDS) for ch in channels.T)):
        a_f, b_f = block[0][:2]
        # scipy's FFT: numpy's takes ten times as long on these float32 frames
        spectra = [sfft.rfft(frames, axis=1)[:, wide] for _, _, frames in block]
        if len(spectra) == 2:
            left, right = spectra
            mid = 0.5 * (left + right)
            cross = left * np.conj(right)
            power = np.abs(left) ** 2 + np.abs(right) ** 2 + 1e-20
            # |L R*| / (|L|² + |R|²) is 1/2 for equal levels; the real part of L R* / |L R*| is the phase agreement
            centred = (2.0 * np.abs(cross) / power > CENTRE) & (cross.real > CENTRE * np.abs(cross))
        else:
            mid = spectra[0]
            centred = np.ones(mid.shape, dtype=bool)
        p = np.abs(mid).astype(np.float64) ** 2
        logp = np.log(p + 1e-20)
        peaky = logp > ndimage.uniform_filter1d(logp, 15, axis=1, mode="nearest") + PEAK
        keep = centred & peaky
        e = np.where(keep, p, 0.0)
        energy[a_f:b_f] = e[:, voice].sum(axis=1)
        pc = np.where(centred, p, 0.0)
        for out, region in ((f1, r1), (f2, r2)):
            w = pc[:, region]
            out[a_f:b_f] = (w * f_wide[region]).sum(axis=1) / np.maximum(w.sum(axis=1), 1e-20)
    return energy, f1, f2


def _running_median(x: np.ndarray, seconds: float, fps: float) -> np.ndarray:
    """Median of ``x`` over ``seconds`` around each frame (on a 4x decimated copy: the median of a smooth curve
    hardly changes, and the full-rate median filter costs ten times as much)."""
    step = 4
    size = max(3, int(seconds * fps / step) | 1)
    med = ndimage.median_filter(x[::step], size=size, mode="nearest")
    return np.repeat(med, step)[:len(x)]


def analyse_voice(samples, sr: int) -> VoiceAnalysis:
    """Find the lead voice in a song.

    Parameters
    ----------
    samples : ndarray of float32, shape (n,) or (n, channels)
        The song; two channels (left, right) let the centre be found, one (or a mono array, or two equal ones)
        falls back to the peaky energy alone; more than two: the first two.
    sr : int
        Sample rate, Hz (other rates than :data:`SR` are resampled to it first).

    Returns
    -------
    VoiceAnalysis
    """
    from ..errors import ParameterError

    x = np.asarray(samples, dtype=np.float32)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] == 0:
        raise ParameterError(f"samples must be shaped (n,) or (n, channels), got {np.shape(samples)}")
    if not (isinstance(sr, (int, np.integer)) and sr > 0):
        raise ParameterError(f"the sample rate must be a positive whole number of Hz, got {sr!r}")
    if int(sr) != SR:
        from math import gcd

        from scipy.signal import resample_poly
        g = gcd(int(sr), SR)
        x = resample_poly(x, SR // g, int(sr) // g, axis=0).astype(np.float32)
    stereo = x.shape[1] >= 2 and not np.array_equal(x[:, 0], x[:, 1])
    x = x[:, :2] if stereo else x[:, :1] if x.shape[1] == 1 else x.mean(axis=1, keepdims=True)
    fps = SR / HOP
    raw, f1, f2 = _frame_features(x)
    energy = 10.0 * np.log10(ndimage.uniform_filter1d(raw, max(1, int(round(SMOOTH * fps))), mode="nearest") + 1e-10)
    loud = float(np.percentile(energy, 90)) if len(energy) else 0.0
    sung = (energy > _running_median(energy, CONTEXT, fps) - DROP_DB) & (energy > loud - GLOBAL_DB)
    level = np.where(sung, np.clip((energy - (loud - GLOBAL_DB)) / GLOBAL_DB, 0.0, 1.0), 0.0)
    onsets = _onsets(energy, sung, fps)
    return VoiceAnalysis(fps=fps, energy=energy, sung=sung, level=level, onsets=onsets, f1=f1, f2=f2,
                         stereo=bool(stereo))


def _onsets(energy: np.ndarray, sung: np.ndarray, fps: float) -> np.ndarray:
    """Syllable onsets: steep rises of the voice energy inside sung frames, at least MIN_SYLLABLE apart, and the
    first frame of every sung run."""
    span = max(1, int(round(ONSET_SPAN * fps)))
    rise = np.zeros_like(energy)
    rise[span:] = energy[span:] - energy[:-span]
    peak = (rise >= ndimage.maximum_filter1d(rise, max(3, int(MIN_SYLLABLE * fps) | 1), mode="nearest")) \
        & (rise > ONSET_DB) & sung
    starts = np.nonzero(sung & ~np.r_[False, sung[:-1]])[0]
    cand = np.union1d(np.nonzero(peak)[0], starts)
    is_start = np.isin(cand, starts)
    keep, last = [], -np.inf
    gap = MIN_SYLLABLE * fps
    for f, start in zip(cand.tolist(), is_start.tolist()):
        if start or f - last >= gap:    # a sung run always starts with a syllable
            keep.append(f)
            last = f
    return np.asarray(keep, dtype=np.int64)


def bar_loudness(samples, sr: int, bars) -> np.ndarray:
    """The song's loudness in every bar: RMS level of its samples, dB (-100 for a bar outside the song).

    Parameters
    ----------
    samples : ndarray, shape (n,) or (n, channels)
    sr : int
        Sample rate, Hz.
    bars : ndarray, shape (n_bars, 2)
        Bar start and end, audio seconds.

    Returns
    -------
    ndarray, shape (n_bars,)
    """
    x = np.asarray(samples, dtype=np.float32)
    if x.ndim == 2:
        x = x.mean(axis=1)
    bars = np.asarray(bars, dtype=np.float64).reshape(-1, 2)
    c = np.concatenate([[0.0], np.cumsum(x.astype(np.float64) ** 2)])
    a = np.clip(np.rint(bars[:, 0] * sr).astype(np.int64), 0, len(x))
    b = np.clip(np.rint(bars[:, 1] * sr).astype(np.int64), 0, len(x))
    power = (c[b] - c[a]) / np.maximum(b - a, 1)
    return np.where(b > a, 10.0 * np.log10(power + 1e-10), -100.0)
