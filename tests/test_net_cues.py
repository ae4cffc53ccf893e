"""What the default tracker takes from the shipped beat network (issue 21): its beats where the tempi stand
3 : 2, its downbeat evidence beside the DSP's bar-phase cues, and the weights shipped in the package."""

import subprocess
import sys

import mir_eval
import numpy as np
import pytest

from gpchoreo.music import meter as M
from gpchoreo.music import net_cues as nc
from gpchoreo.music.beat_net import FPS


def _activation(period_s: float, seconds: float = 60.0, down_every: int = 4, down_at: int = 0) -> np.ndarray:
    """(T, 2) activations with a beat every ``period_s`` and a downbeat on every ``down_every``-th beat."""
    act = np.full((int(seconds * FPS), 2), 0.02, dtype=np.float32)
    beats = np.arange(0.5, seconds - 0.5, period_s)
    for i, t in enumerate(beats):
        f = int(round(t * FPS))
        act[f, 0] = 0.9
        act[f, 1] = 0.8 if i % down_every == down_at else 0.05
    return act


def test_the_network_beats_replace_the_dsp_beats_only_at_three_to_two():
    act = _activation(0.4)                         # the network: 150 BPM
    net_times = np.arange(0.5, 59.5, 0.4)
    for dsp_period, switch in ((0.6, True), (0.8, False), (0.4, False), (0.2, False), (0.62, False)):
        dsp = np.arange(0.5, 59.5, dsp_period)
        got = nc.thirds_switch(act, dsp)
        if switch:
            assert got is not None
            assert mir_eval.beat.f_measure(net_times, got) > 0.99
        else:
            assert got is None, dsp_period


def test_the_beat_decoder_tries_every_whole_frame_period():
    """At 84.5 BPM (71 frames) the default 60 log-spaced periods hold 70 and 72 but not 71; every period
    is tried here, so the beats keep to the song's tempo instead of alternating between two."""
    from gpchoreo.music.beat_decode import decode_beats

    act = _activation(0.71, seconds=120.0)
    beats = nc.net_beats(act)
    on_tempo = lambda b: np.mean(np.abs(np.diff(b) - 0.71) < 0.005)  # noqa: E731
    assert on_tempo(beats) > 0.95
    coarse = decode_beats(act[:, 0], FPS, (60.0, 215.0))      # the decoder's default 60 periods
    assert on_tempo(coarse) < 0.5                             # 0.70, 0.72, 0.70, ...
    assert nc._n_periods(FPS, (60.0, 215.0)) == 100 - 27 + 1


def test_downbeat_evidence_is_z_scored_and_flat_where_the_network_is():
    act = _activation(0.5, down_every=3, down_at=1)
    beats = np.arange(0.5, 59.5, 0.5) + nc.NET_LAG
    ev = nc.downbeat_evidence(act, beats)
    assert ev.shape == beats.shape
    assert abs(ev.mean()) < 1e-9 and abs(ev.std() - 1) < 1e-9
    assert np.all(ev[1::3] > 1) and np.all(ev[0::3] < 0)
    act[:, 1] = 0.3
    assert np.all(nc.downbeat_evidence(act, beats) == 0)


def test_an_extra_cue_moves_the_bar_phase_and_zeros_change_nothing():
    rng = np.random.default_rng(3)
    n = 96
    sync = {k: rng.standard_normal(n) for k in ("low", "onset", "high", "change", "bass_change", "change_pushed",
                                                 "bass_change_pushed", "loud")}
    sync["low"][0::4] += 1.5                        # the DSP's cues: beat 1 on beats 0, 4, 8, ...
    sync["chroma"] = np.abs(rng.standard_normal((n, 12)))
    sync["bass_chroma"] = np.abs(rng.standard_normal((n, 12)))
    plain = M.infer_meter_phase(sync, 4)
    assert plain.phase == 0
    same = M.infer_meter_phase(sync, 4, extra_cue=np.zeros(n))
    assert same.phase == plain.phase and np.array_equal(same.phase_scores, plain.phase_scores)
    extra = np.full(n, -1.0)
    extra[2::4] = 3.0                               # the network: beat 1 on beats 2, 6, 10, ...
    moved = M.infer_meter_phase(sync, 4, extra_cue=3.0 * extra)
    assert moved.phase == 2 and moved.meter == 4


def test_the_shipped_weights_load_and_are_small():
    assert nc.WEIGHTS.is_file() and nc.WEIGHTS.stat().st_size <= 5 * 2 ** 20
    net = nc.default_net()
    assert nc.default_net() is net                  # loaded once per process
    n_params = sum(v.size for v in net.params.values())
    assert n_params <= 1_000_000
    cards = list(nc.WEIGHTS.parent.glob("*CARD*"))
    assert cards and "Groove MIDI Dataset" in cards[0].read_text()


def test_the_default_tracker_finds_the_bar_lines_the_dsp_missed(data_dir):
    """choice_drum_bass (REPORT, never tuned on): drums and bass only, every beat alike to the DSP's cues;
    the DSP tracker put beat 1 on another beat of the bar (downbeat F 0 against madmom), the network's
    downbeat output puts it where madmom does."""
    from gpchoreo.io.audio import load_audio
    from gpchoreo.music.beatgrid import read_grid
    from gpchoreo.music.tracking import track_beats

    y, sr = load_audio(data_dir / "songs_more" / "choice_drum_bass.ogg")
    ref = read_grid(data_dir / "reference_beats" / "songs_more__choice_drum_bass.beats")
    dsp = track_beats(y, sr)
    ours = track_beats(y, sr, net=nc.default_net())
    assert mir_eval.beat.f_measure(ref.times, dsp.times) > 0.95
    assert np.array_equal(ours.times, dsp.times)    # same tempo: the DSP's beats stay
    assert mir_eval.beat.f_measure(ref.downbeats, dsp.downbeats) < 0.2
    assert mir_eval.beat.f_measure(ref.downbeats, ours.downbeats) > 0.95


def test_tracker_dsp_does_not_run_the_network(monkeypatch):
    from gpchoreo.music import grid_options as go

    t = np.arange(0, 20, 1 / 22050)
    y = (np.sin(2 * np.pi * 80 * t) * (t % 0.5 < 0.05)).astype(np.float32)

    def refuse():
        raise AssertionError("the network was loaded")

    monkeypatch.setattr(nc, "default_net", refuse)
    grid = go.grid_for_song(None, go.GridOptions(tracker="dsp"), samples=y, sr=22050)
    assert abs(grid.tempo - 120) < 2
    with pytest.raises(AssertionError, match="network was loaded"):
        go.grid_for_song(None, go.GridOptions(), samples=y, sr=22050)


def test_the_default_tracker_imports_no_training_library():
    code = ("import sys, numpy as np, gpchoreo; t = np.arange(0, 20, 1 / 22050); "
            "y = (np.sin(2 * np.pi * 60 * t) * (t % 0.5 < 0.05)).astype('float32'); "
            "g = gpchoreo.track_beats((y, 22050)); "
            "print(sorted(m for m in ('torch', 'tensorflow', 'jax', 'keras', 'onnxruntime') if m in sys.modules), "
            "'gpchoreo.music.net_cues' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "[] True"
