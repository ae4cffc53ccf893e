"""The beat network's input features and its forward pass, in numpy only (issue 21).

The network is a small temporal convolutional network (TCN) over a log-mel spectrogram at 100 frames/s, in
the family of madmom's TCN and Beat This!: a linear stem, residual blocks of non-causal dilated convolutions
(dilation doubling per block, so nine blocks see about 20 s of music), and a 1x1 head with two outputs per
frame, beat and downbeat (logits; :func:`activations` applies the sigmoid).

Training happens elsewhere (``scripts/train_beat_model.py``, PyTorch, the ``train`` extra); this module must
never import a training library, so that ``gpchoreo.track_beats`` stays light. The trainer's forward pass
and :func:`forward` agree to 1e-5 on the same weights (``tests/test_beat_net.py``). Weights travel as an
``.npz`` (``allow_pickle=False``): one array per parameter under the names :func:`parameter_shapes` lists,
plus ``config`` (a JSON string) and ``feature_mean`` / ``feature_std`` (the training set's statistics).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, asdict

import numpy as np

from ..errors import InvalidFileError, ParameterError

FPS = 100            # feature and activation frames per second
NET_SR = 22050       # the features are defined at this sample rate; other rates are resampled to it
N_FFT = 1024         # 46 ms window at NET_SR
N_MELS = 80
FMIN, FMAX = 30.0, 11000.0
LOG_SCALE = 1000.0   # log1p(LOG_SCALE * magnitude): compresses the dynamic range, finite at silence


def _hz_to_mel(f):
    # the HTK mel scale: a smooth formula, no table
    return 2595.0 * np.log10(1.0 + np.asarray(f, dtype=np.float64) / 700.0)


def _mel_to_hz(m):
    return 700.0 * (10.0 ** (np.asarray(m, dtype=np.float64) / 2595.0) - 1.0)


def mel_filters(sr: int = NET_SR, n_fft: int = N_FFT, n_mels: int = N_MELS, fmin: float = FMIN,
                fmax: float = FMAX) -> np.ndarray:
    """Triangular mel filters of unit height.

    Returns
    -------
    ndarray of float32, shape (n_fft // 2 + 1, n_mels)
        Column ``j`` weights the rfft bins of band ``j``; neighbouring triangles cross at half height. Every
        band covers at least one bin (a band narrower than a bin takes its nearest bin), so none is dead.
    """
    freqs = np.arange(n_fft // 2 + 1) * sr / n_fft
    edges = _mel_to_hz(np.linspace(_hz_to_mel(fmin), _hz_to_mel(fmax), n_mels + 2))
    lo, mid, hi = edges[:-2, None], edges[1:-1, None], edges[2:, None]
    up = (freqs[None, :] - lo) / (mid - lo)
    down = (hi - freqs[None, :]) / (hi - mid)
    w = np.maximum(0.0, np.minimum(up, down))
    empty = w.max(axis=1) == 0
    w[empty, np.argmin(np.abs(freqs[None, :] - mid[empty]), axis=1)] = 1.0
    return w.T.astype(np.float32)


def n_frames(n_samples: int, sr: int) -> int:
    """Frames of a signal of ``n_samples`` at ``sr`` Hz: one every 1/FPS s from time 0 to its end."""
    return 1 + (int(n_samples) * FPS) // int(sr)


def log_mel(y: np.ndarray, sr: int, chunk_frames: int = 6000) -> np.ndarray:
    """The network's input: a log-mel magnitude spectrogram at :data:`FPS` frames per second.

    Frame ``f`` is centred on time ``f / FPS`` s (sample ``round(f * NET_SR / FPS)`` after resampling to
    :data:`NET_SR`; the hop is 220.5 samples, so the centres are rounded, never drift), zero-padded at the
    ends, with a Hann window normalised to unit sum (a full-scale sine reads 0.5 in its bin).

    Parameters
    ----------
    y : ndarray of float, shape (n,)
        Mono audio.
    sr : int
        Its sample rate, Hz.
    chunk_frames : int
        Frames computed at a time (bounds the memory on hour-long songs).

    Returns
    -------
    ndarray of float32, shape (n_frames(n, sr), N_MELS)
        ``log1p(LOG_SCALE * mel magnitude)``.
    """
    y = np.asarray(y, dtype=np.float32).reshape(-1)
    total = n_frames(y.size, sr)
    if sr != NET_SR:
        from scipy.signal import resample_poly
        g = np.gcd(int(sr), NET_SR)
        y = resample_poly(y, NET_SR // g, int(sr) // g).astype(np.float32)
    half = N_FFT // 2
    pad = np.zeros(y.size + N_FFT + NET_SR, dtype=np.float32)  # room for rounding past the end
    pad[half:half + y.size] = y
    window = np.hanning(N_FFT + 1)[:-1].astype(np.float32)
    window /= window.sum()
    fb = mel_filters()
    out = np.empty((total, N_MELS), dtype=np.float32)
    offs = np.arange(N_FFT)
    for f0 in range(0, total, chunk_frames):
        f1 = min(total, f0 + chunk_frames)
        starts = np.rint(np.arange(f0, f1) * (NET_SR / FPS)).astype(np.int64)
        frames = pad[starts[:, None] + offs[None, :]]
        mag = np.abs(np.fft.rfft(frames * window, axis=1)).astype(np.float32)
        out[f0:f1] = np.log1p(LOG_SCALE * (mag @ fb))
    return out


@dataclass(frozen=True)
class NetConfig:
    """The TCN's shape.

    Parameters
    ----------
    n_in : int
        Input bands (N_MELS).
    channels : int
        Width of every block.
    kernel : int
        Taps of the dilated convolutions (odd: the convolution is centred, non-causal).
    dilations : tuple of int
        One residual block per dilation, in frames.
    stem_kernel : int
        Taps of the first convolution (odd).
    tempo_bins : int
        Bins of the optional tempo head (0: none), log-spaced over :data:`TEMPO_RANGE` (:func:`tempo_bpms`):
        a softmax over the tempo of each 30-s stretch, from the time-average of the features the frame head
        reads (the multi-task set-up of Boeck, Davies and Knees, ISMIR 2019).
    """

    n_in: int = N_MELS
    channels: int = 32
    kernel: int = 5
    dilations: tuple = (1, 2, 4, 8, 16, 32, 64, 128, 256)
    stem_kernel: int = 3
    tempo_bins: int = 0

    def __post_init__(self):
        object.__setattr__(self, "dilations", tuple(int(d) for d in self.dilations))
        if self.kernel % 2 == 0 or self.stem_kernel % 2 == 0:
            raise ParameterError("beat net: kernels must be odd (centred convolutions)")
        if min(self.n_in, self.channels, self.kernel, self.stem_kernel) < 1 or not self.dilations \
                or min(self.dilations) < 1 or self.tempo_bins < 0:
            raise ParameterError("beat net: sizes and dilations must be positive")

    def to_json(self) -> str:
        return json.dumps(asdict(self))

    @classmethod
    def from_json(cls, text: str) -> "NetConfig":
        d = json.loads(text)
        return cls(**d)


def parameter_shapes(cfg: NetConfig) -> dict:
    """Name -> shape of every parameter (the trainer uses the same names; convolution weights are
    (out, in, taps) as in PyTorch's Conv1d)."""
    c = cfg.channels
    shapes = {"stem.weight": (c, cfg.n_in, cfg.stem_kernel), "stem.bias": (c,)}
    for i in range(len(cfg.dilations)):
        shapes[f"blocks.{i}.dil.weight"] = (c, c, cfg.kernel)
        shapes[f"blocks.{i}.dil.bias"] = (c,)
        shapes[f"blocks.{i}.mix.weight"] = (c, c, 1)
        shapes[f"blocks.{i}.mix.bias"] = (c,)
    shapes["head.weight"] = (2, c, 1)
    shapes["head.bias"] = (2,)
    if cfg.tempo_bins:
        shapes["tempo.weight"] = (cfg.tempo_bins, c)
        shapes["tempo.bias"] = (cfg.tempo_bins,)
    return shapes


#: Tempi (BPM) the tempo head's bins span, log-spaced from the first to the last.
TEMPO_RANGE = (30.0, 300.0)
#: Frames of music per tempo estimate (the training crops' length) and the hop between estimates.
TEMPO_WINDOW, TEMPO_HOP = 3000, 1500


def tempo_bpms(n_bins: int) -> np.ndarray:
    """The tempo head's bin centres, BPM, shape (n_bins,): log-spaced over :data:`TEMPO_RANGE`."""
    return np.exp(np.linspace(np.log(TEMPO_RANGE[0]), np.log(TEMPO_RANGE[1]), int(n_bins)))


def _elu(x: np.ndarray) -> np.ndarray:
    return np.where(x > 0, x, np.expm1(np.minimum(x, 0.0)))


def _conv(x: np.ndarray, w: np.ndarray, b: np.ndarray, dilation: int = 1) -> np.ndarray:
    """Centred dilated 1-D convolution with zero padding: x (T, in), w (out, in, taps) -> (T, out)."""
    taps = w.shape[2]
    reach = dilation * (taps - 1) // 2
    t = x.shape[0]
    xp = np.zeros((t + 2 * reach, x.shape[1]), dtype=x.dtype) if reach else x
    if reach:
        xp[reach:reach + t] = x
    out = np.broadcast_to(b, (t, w.shape[0])).astype(x.dtype, copy=True)
    for k in range(taps):
        out += xp[k * dilation:k * dilation + t] @ w[:, :, k].T
    return out


def forward(params: dict, cfg: NetConfig, feats: np.ndarray) -> np.ndarray:
    """The TCN's logits.

    Parameters
    ----------
    params : dict of name -> ndarray
        As :func:`parameter_shapes`.
    cfg : NetConfig
    feats : ndarray of float32, shape (T, n_in)
        Normalised features (already minus the mean, over the std).

    Returns
    -------
    ndarray of float32, shape (T, 2)
        Beat and downbeat logits per frame.
    """
    return forward_with_tempo(params, cfg, feats)[0]


def _tempo_logits(p: dict, top: np.ndarray) -> np.ndarray:
    """The tempo head's logits (n_windows, tempo_bins) over windows of :data:`TEMPO_WINDOW` frames of ``top``
    (the head's input, (T, channels)), :data:`TEMPO_HOP` apart; one window for a shorter song."""
    t = top.shape[0]
    last = max(0, t - TEMPO_WINDOW)  # the last window ends with the song
    starts = sorted(set(range(0, last + 1, TEMPO_HOP)) | {last})
    pooled = np.stack([top[a:a + TEMPO_WINDOW].mean(axis=0) for a in starts])
    return pooled @ p["tempo.weight"].T + p["tempo.bias"]


def forward_with_tempo(params: dict, cfg: NetConfig, feats: np.ndarray):
    """:func:`forward`, and the tempo head's logits per window when the network has one.

    Returns
    -------
    logits : ndarray of float32, shape (T, 2)
    tempo : ndarray of float32, shape (n_windows, cfg.tempo_bins), or None without a tempo head
    """
    p = {k: np.asarray(v, dtype=np.float32) for k, v in params.items()}
    h = _conv(np.asarray(feats, dtype=np.float32), p["stem.weight"], p["stem.bias"])
    for i, d in enumerate(cfg.dilations):
        z = _elu(_conv(_elu(h), p[f"blocks.{i}.dil.weight"], p[f"blocks.{i}.dil.bias"], d))
        h = h + _conv(z, p[f"blocks.{i}.mix.weight"], p[f"blocks.{i}.mix.bias"])
    top = _elu(h)
    tempo = _tempo_logits(p, top) if cfg.tempo_bins else None
    return _conv(top, p["head.weight"], p["head.bias"]), tempo


@dataclass(frozen=True)
class BeatNet:
    """Loaded weights: the config, the parameters and the feature normalisation."""

    cfg: NetConfig
    params: dict
    mean: np.ndarray
    std: np.ndarray

    def activations(self, y: np.ndarray, sr: int) -> np.ndarray:
        """Beat and downbeat probabilities of a song, shape (n_frames, 2), at :data:`FPS` frames/s."""
        return self.analyse(y, sr)[0]

    def analyse(self, y: np.ndarray, sr: int):
        """:meth:`activations`, and the tempo head's probabilities over :func:`tempo_bpms` (the mean of its
        softmax over the song's windows, shape (tempo_bins,); None without a tempo head)."""
        x = (log_mel(y, sr) - self.mean) / self.std
        z, tz = forward_with_tempo(self.params, self.cfg, x)
        act = (1.0 / (1.0 + np.exp(-np.clip(z, -60, 60)))).astype(np.float32)
        if tz is None:
            return act, None
        e = np.exp(tz - tz.max(axis=1, keepdims=True))
        return act, (e / e.sum(axis=1, keepdims=True)).mean(axis=0)


def load_net(path) -> BeatNet:
    """Read exported weights (``.npz``, no pickle), checking every shape against the config.

    Raises
    ------
    InvalidFileError
        Not an npz, a missing or misshapen array, or a config that does not parse.
    """
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        cfg = NetConfig.from_json(str(arrays.pop("config")))
    except (OSError, ValueError, KeyError, TypeError, ParameterError) as exc:
        raise InvalidFileError(str(path), f"not beat-net weights ({exc})") from None
    mean, std = arrays.pop("feature_mean", None), arrays.pop("feature_std", None)
    shapes = parameter_shapes(cfg)
    for name, shape in shapes.items():
        if name not in arrays or arrays[name].shape != shape:
            got = arrays[name].shape if name in arrays else "missing"
            raise InvalidFileError(str(path), f"beat-net weight {name}: expected {shape}, got {got}")
    if mean is None or std is None or mean.shape != (cfg.n_in,) or std.shape != (cfg.n_in,) or np.any(std <= 0):
        raise InvalidFileError(str(path), "beat-net weights lack a valid feature_mean / feature_std")
    return BeatNet(cfg, {k: arrays[k].astype(np.float32) for k in shapes}, mean.astype(np.float32),
                   std.astype(np.float32))
