"""The beat network's numpy forward pass, its features and its weight files (issue 21)."""

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from gpchoreo.errors import InvalidFileError
from gpchoreo.music import beat_net as bn

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


def _random_params(cfg, seed=0):
    rng = np.random.default_rng(seed)
    return {k: (rng.standard_normal(s) * 0.2).astype(np.float32) for k, s in bn.parameter_shapes(cfg).items()}


def test_dilated_convolution_matches_scipy():
    rng = np.random.default_rng(1)
    x = rng.standard_normal((200, 3)).astype(np.float32)
    w = rng.standard_normal((4, 3, 5)).astype(np.float32)
    b = rng.standard_normal(4).astype(np.float32)
    for d in (1, 3, 16):
        got = bn._conv(x, w, b, d)
        # independent: the kernel with d-1 zeros between taps, scipy's centred cross-correlation
        ref = np.zeros((200, 4))
        for o in range(4):
            for i in range(3):
                k = np.zeros(4 * d + 1)
                k[::d] = w[o, i]
                ref[:, o] += signal.correlate(x[:, i].astype(np.float64), k, mode="same")
            ref[:, o] += b[o]
        np.testing.assert_allclose(got, ref, atol=1e-4)


def test_numpy_forward_matches_the_trainer():
    torch = pytest.importorskip("torch")
    pytest.importorskip("mido")
    spec = importlib.util.spec_from_file_location("train_beat_model", SCRIPTS / "train_beat_model.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["train_beat_model"] = mod
    spec.loader.exec_module(mod)
    cfg = bn.NetConfig(channels=16, dilations=(1, 2, 4, 8, 16, 32))
    model = mod.BeatTCN(cfg).eval()
    params = _random_params(cfg, seed=2)
    model.load_state_dict({k: torch.from_numpy(v) for k, v in params.items()})
    x = np.random.default_rng(3).standard_normal((700, cfg.n_in)).astype(np.float32)
    with torch.no_grad():
        ref = model(torch.from_numpy(x)[None])[0].numpy()
    got = bn.forward(params, cfg, x)
    assert got.shape == (700, 2)
    np.testing.assert_allclose(got, ref, atol=1e-5, rtol=1e-5)

    # with a tempo head: one window (a crop shorter than TEMPO_WINDOW) is the trainer's masked mean
    cfg = bn.NetConfig(channels=16, dilations=(1, 2, 4), tempo_bins=24)
    model = mod.BeatTCN(cfg).eval()
    params = _random_params(cfg, seed=4)
    model.load_state_dict({k: torch.from_numpy(v) for k, v in params.items()})
    with torch.no_grad():
        z, tz = model(torch.from_numpy(x)[None], torch.ones(1, 700))
    got, gtz = bn.forward_with_tempo(params, cfg, x)
    np.testing.assert_allclose(got, z[0].numpy(), atol=1e-5, rtol=1e-5)
    assert gtz.shape == (1, 24)
    np.testing.assert_allclose(gtz[0], tz[0].numpy(), atol=1e-4, rtol=1e-4)


def _write(path, cfg, params, **extra):
    arrays = dict(params, config=np.asarray(cfg.to_json()), feature_mean=np.zeros(cfg.n_in, np.float32),
                  feature_std=np.ones(cfg.n_in, np.float32))
    arrays.update(extra)
    np.savez(path, **arrays)


def test_weights_round_trip_and_bad_files(tmp_path):
    cfg = bn.NetConfig(channels=8, dilations=(1, 2))
    params = _random_params(cfg)
    good = tmp_path / "w.npz"
    _write(good, cfg, params)
    net = bn.load_net(good)
    assert net.cfg == cfg
    y = np.random.default_rng(0).standard_normal(22050).astype(np.float32) * 0.1
    act = net.activations(y, 22050)
    assert act.shape == (bn.n_frames(22050, 22050), 2) and np.all((act >= 0) & (act <= 1))

    bad = dict(params)
    bad["head.weight"] = bad["head.weight"][:1]
    _write(tmp_path / "shape.npz", cfg, bad)
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    _write(tmp_path / "cfg.npz", cfg, params, config=np.asarray(json.dumps({"kernel": 4})))
    _write(tmp_path / "std.npz", cfg, params, feature_std=np.zeros(cfg.n_in, np.float32))
    for name, words in (("shape.npz", "head.weight"), ("junk.npz", "not beat-net"), ("cfg.npz", "odd"),
                        ("std.npz", "feature_std")):
        with pytest.raises(InvalidFileError, match=words):
            bn.load_net(tmp_path / name)


def test_tempo_head_windows_shapes_and_checks(tmp_path):
    cfg = bn.NetConfig(channels=8, dilations=(1, 2), tempo_bins=12)
    params = _random_params(cfg, seed=5)
    rng = np.random.default_rng(6)
    # windows of TEMPO_WINDOW frames TEMPO_HOP apart, the last one flush with the end
    n = 2 * bn.TEMPO_WINDOW + 700
    x = rng.standard_normal((n, cfg.n_in)).astype(np.float32)
    _, tz = bn.forward_with_tempo(params, cfg, x)
    starts = [0, 1500, 3000, n - bn.TEMPO_WINDOW]
    assert tz.shape == (len(starts), 12)
    # each window's logits are the head applied to that window alone's mean features: moving the input
    # outside the first window (beyond the convolutions' reach) leaves the first window's logits nearly alone
    x2 = x.copy()
    x2[bn.TEMPO_WINDOW + 50:] = rng.standard_normal((n - bn.TEMPO_WINDOW - 50, cfg.n_in))
    _, tz2 = bn.forward_with_tempo(params, cfg, x2)
    assert np.allclose(tz2[0], tz[0], atol=1e-3) and not np.allclose(tz2[-1], tz[-1], atol=1e-3)
    # no head: no tempo; the frame logits are the same function either way
    plain = bn.NetConfig(channels=8, dilations=(1, 2))
    z_plain, none = bn.forward_with_tempo({k: params[k] for k in bn.parameter_shapes(plain)}, plain, x)
    assert none is None and np.array_equal(z_plain, bn.forward(params, cfg, x))
    # the loaded network's tempo probabilities: a distribution over tempo_bpms
    _write(tmp_path / "t.npz", cfg, params)
    net = bn.load_net(tmp_path / "t.npz")
    act, probs = net.analyse(rng.standard_normal(22050 * 3).astype(np.float32) * 0.1, 22050)
    assert act.shape == (301, 2) and probs.shape == (12,) and abs(probs.sum() - 1) < 1e-5
    bpms = bn.tempo_bpms(12)
    assert bpms[0] == pytest.approx(bn.TEMPO_RANGE[0]) and bpms[-1] == pytest.approx(bn.TEMPO_RANGE[1])
    bad = dict(params)
    bad["tempo.weight"] = bad["tempo.weight"][:, :3]
    _write(tmp_path / "bad.npz", cfg, bad)
    with pytest.raises(InvalidFileError, match="tempo.weight"):
        bn.load_net(tmp_path / "bad.npz")


def test_log_mel_frames_clicks_and_bands():
    sr = 44100
    y = np.zeros(3 * sr, np.float32)
    clicks = [0.5, 1.25, 2.0]
    for t in clicks:
        y[int(t * sr):int(t * sr) + 40] = 0.8
    x = bn.log_mel(y, sr)
    assert x.shape == (bn.n_frames(y.size, sr), bn.N_MELS) == (301, 80)
    flux = np.maximum(np.diff(x, axis=0), 0).sum(axis=1)
    top = np.sort(np.argsort(flux)[-3:] + 1)
    np.testing.assert_allclose(top / bn.FPS, clicks, atol=0.015)  # the click's frame (46 ms window)
    # a 1 kHz sine lights the band whose centre is nearest 1 kHz
    t = np.arange(sr) / sr
    s = bn.log_mel(0.5 * np.sin(2 * np.pi * 1000 * t).astype(np.float32), sr)
    centres = bn._mel_to_hz(np.linspace(bn._hz_to_mel(bn.FMIN), bn._hz_to_mel(bn.FMAX), bn.N_MELS + 2))[1:-1]
    assert abs(int(np.argmax(s[50])) - int(np.argmin(np.abs(centres - 1000)))) <= 1
    fb = bn.mel_filters()
    assert fb.shape == (bn.N_FFT // 2 + 1, bn.N_MELS) and np.all(fb.max(axis=0) > 0)


@pytest.mark.parametrize("samples, error, words", [
    (np.zeros(22050 * 5, np.float32), "NoBeatError", "the audio is silent"),
    (np.full(22050, 0.1, np.float32), "NoBeatError", "1.0 s is too short"),
    (np.r_[np.full(22050 * 3, 0.1, np.float32), np.nan], "ParameterError", "NaN or infinite"),
])
def test_the_network_refuses_what_every_tracker_refuses(tmp_path, samples, error, words):
    import gpchoreo.errors as errors
    from gpchoreo.music.net_tracker import track_beats_net

    cfg = bn.NetConfig(channels=8, dilations=(1, 2))
    _write(tmp_path / "w.npz", cfg, _random_params(cfg))
    with pytest.raises(getattr(errors, error), match=words):
        track_beats_net(samples, 22050, tmp_path / "w.npz", name="clip")
