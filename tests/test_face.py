"""The face (issue 23): the voice found in a real mix, lip sync, blinks, the measures, the commands, the file."""

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import soundfile as sf

from gpchoreo.body.face import blink_onsets, blink_stats, mouth_curve, smooth, top_vowel_share
from gpchoreo.cli import main
from gpchoreo.errors import InvalidFileError, ParameterError
from gpchoreo.io.audio import load_audio
from gpchoreo.io.morphs import make_morph_keys, morph_key_names, sample_morphs
from gpchoreo.io.vmd import VmdMotion, read_vmd, read_vmd_bytes, vmd_to_bytes
from gpchoreo.learn.face_stats import NEUTRAL, FaceStats, face_stats_of, learn_face_stats
from gpchoreo.learn.style import load_default_style, load_style, save_style
from gpchoreo.make.face import FaceCues, FaceOptions, big_move_ends, face_for_song, make_face
from gpchoreo.make.timeline import output_times
from gpchoreo.measure.face_metrics import (balanced_accuracy, compare_mouths, face_measures, mouth_correlation,
                                           open_windows)
from gpchoreo.music.voice import SR, analyse_voice

WAVEFILE_START = 155
HALF = 1504          # WAVEFILE's track split in the middle: the voice thresholds were tuned on frames 0..1503


def run(capsys, *argv):
    rc = main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


@pytest.fixture(scope="module")
def wavefile(data_dir):
    stereo, sr = load_audio(data_dir / "songs/wavefile_short.mp3", sr=SR, mono=False)
    real = read_vmd(data_dir / "dances/wavefile/wavefile_v2.vmd")
    return stereo, sr, real


@pytest.fixture(scope="module")
def wavefile_face(wavefile):
    stereo, sr, _ = wavefile
    times = output_times(len(stereo) / sr, WAVEFILE_START, 30.0)
    return face_for_song(stereo, sr, times, stats=face_stats_of(load_default_style())), len(times)


@pytest.fixture(scope="module")
def clip(tmp_path_factory, wavefile):
    """20 s of WAVEFILE's song (sung throughout but for a rest at 20.7-22.3 s), stereo, as a wav."""
    stereo, sr, _ = wavefile
    path = tmp_path_factory.mktemp("song") / "wavefile20.wav"
    sf.write(path, stereo[10 * sr:30 * sr], sr)
    return path


# -- the voice on real audio ---------------------------------------------------------------------------

def test_the_voice_is_found_in_wavefiles_held_out_half(wavefile, wavefile_face):
    _, _, real_vmd = wavefile
    keys, n = wavefile_face
    mouth, real = mouth_curve(keys, n), mouth_curve(real_vmd, real_vmd.n_frames)
    ba, r = compare_mouths(mouth, real)
    assert ba >= 0.9 and r >= 0.58, (ba, r)                  # measured 0.921 / 0.613
    ba2, r2 = compare_mouths(mouth, real, HALF)
    assert ba2 >= 0.72 and r2 >= 0.35, (ba2, r2)             # held out: measured 0.767 / 0.422
    # the instrumental break at song time 51.1-51.9 s (in the held-out half) closes the mouth
    f = WAVEFILE_START + int(51.3 * 30)
    assert mouth[f:f + 12].max() <= 0.2


def test_the_centre_of_the_mix_is_what_finds_the_voice(wavefile):
    stereo, sr, real_vmd = wavefile
    real = mouth_curve(real_vmd, real_vmd.n_frames)
    times = output_times(len(stereo) / sr, WAVEFILE_START, 30.0)
    va_stereo = analyse_voice(stereo, sr)
    va_mono = analyse_voice(stereo.mean(axis=1), sr)
    assert va_stereo.stereo and not va_mono.stereo
    scores = [compare_mouths(mouth_curve(make_face(times, va, NEUTRAL), len(times)), real)[0]
              for va in (va_stereo, va_mono)]
    assert scores[0] > scores[1] + 0.05, scores


def test_a_silent_intro_keeps_the_mouth_shut_and_the_song_after_it_sings(wavefile):
    stereo, sr, _ = wavefile
    rng = np.random.default_rng(0)
    silence = (rng.normal(0, 1e-4, (5 * sr, 2))).astype(np.float32)
    va = analyse_voice(np.concatenate([silence, stereo[:20 * sr]]), sr)
    alone = analyse_voice(stereo[:20 * sr], sr)
    assert not va.sung[: int(4.5 * va.fps)].any()
    a, b = int(6 * va.fps), int(15 * va.fps)
    shift = int(5 * va.fps)
    assert va.sung[a:b].mean() > 0.7
    assert np.mean(va.sung[a:b] == alone.sung[a - shift:b - shift]) > 0.9     # the silence changes little (measured 0.95)


def test_bad_samples_are_refused():
    with pytest.raises(ParameterError, match="sample rate"):
        analyse_voice(np.zeros(1000, np.float32), 0)
    with pytest.raises(ParameterError, match="shaped"):
        analyse_voice(np.zeros((0, 2), np.float32), SR)


# -- blinks, vowels, keys ---------------------------------------------------------------------------------

def test_blinks_at_a_dancers_rate_irregular_and_shaped_like_real_ones(wavefile_face):
    keys, n = wavefile_face
    onsets = blink_onsets(keys, n)
    rate, cv = blink_stats(onsets, n)
    assert 15 <= rate <= 35 and cv >= 0.4, (rate, cv)
    names = np.array(morph_key_names(keys))
    blink = keys[names == "まばたき"]
    f0 = int(onsets[3]) - 2       # the rise passes 0.5 on its second frame
    shape = [(int(k["frame"]) - f0, float(k["weight"])) for k in blink if f0 <= k["frame"] <= f0 + 6]
    assert shape == [(0, 0.0), (2, 1.0), (3, 1.0), (6, 0.0)]
    # the seed changes them, and only them
    times = output_times(30.0, 0, 30.0)
    va = analyse_voice(np.zeros((30 * SR, 2), np.float32) + 1e-4, SR)
    a = make_face(times, va, NEUTRAL, options=FaceOptions(mode="eyes", seed=1))
    b = make_face(times, va, NEUTRAL, options=FaceOptions(mode="eyes", seed=2))
    assert vmd_to_bytes(VmdMotion(morph_keys=a)) == vmd_to_bytes(
        VmdMotion(morph_keys=make_face(times, va, NEUTRAL, options=FaceOptions(mode="eyes", seed=1))))
    assert not np.array_equal(blink_onsets(a, len(times)), blink_onsets(b, len(times)))
    assert set(morph_key_names(a)) == {"まばたき"}


def test_blinks_come_when_a_big_move_ends():
    from gpchoreo.body.motion import Motion
    n = 300
    q = np.zeros((n, 1, 4))
    q[:, 0, 3] = 1.0
    angle = np.zeros(n)
    angle[100:130] = np.linspace(0, 1.5, 30)        # a big turn of the upper body, frames 100-129
    angle[130:] = 1.5
    q[:, 0, 1], q[:, 0, 3] = np.sin(angle / 2), np.cos(angle / 2)
    ends = big_move_ends(Motion(["上半身"], np.zeros((n, 1, 3)), q))
    assert len(ends) == 1 and 128 <= ends[0] <= 136, ends
    times = output_times(60.0, 0, 30.0)
    va = analyse_voice(np.zeros((60 * SR, 2), np.float32) + 1e-4, SR)
    moves = np.arange(45, len(times) - 10, 75)
    onsets = blink_onsets(make_face(times, va, NEUTRAL, FaceCues(move_ends=moves), FaceOptions(mode="eyes")),
                          len(times))
    at_moves = np.isin(onsets - 2, moves).mean()      # a blink passes 0.5 two frames after it starts
    assert at_moves > 0.6, at_moves


def test_vowels_vary_and_keys_sit_where_shapes_change(wavefile_face):
    keys, n = wavefile_face
    assert top_vowel_share(keys, n) <= 0.5
    names = np.array(morph_key_names(keys))
    for v in ("あ", "い", "う", "お"):
        assert (names == v).sum() > 20
    assert len(keys) < 0.5 * n                                 # far fewer keys than frames
    pairs = set(zip(names.tolist(), keys["frame"].tolist()))
    assert len(pairs) == len(keys)                            # one key per morph and frame
    assert np.all(np.diff(keys["frame"].astype(np.int64)) >= 0)


def test_expressions_follow_the_style_and_the_loud_bars():
    times = output_times(40.0, 0, 30.0)
    va = analyse_voice(np.zeros((40 * SR, 2), np.float32) + 1e-4, SR)
    bars = np.stack([np.arange(0, 40, 2.0), np.arange(2, 42, 2.0)], axis=1)
    loud = np.zeros(len(bars))
    loud[[3, 4, 12]] = 10.0
    stats = FaceStats(expressions=({"name": "笑い", "share": 0.15, "weight": 0.8, "energy_corr": 0.3},))
    keys = make_face(times, va, stats, FaceCues(bars=bars, bar_loudness=loud, repeats={13: 3}))
    smile = sample_morphs(keys, ["笑い"], len(times))[:, 0]
    on_bars = [b for b in range(len(bars)) if smile[int(bars[b, 0] * 30) + 15] > 0.5]
    assert on_bars == [3, 4, 12, 13]           # the three loudest, and the bar that repeats bar 3
    neutral = make_face(times, va, NEUTRAL, FaceCues(bars=bars, bar_loudness=loud))
    assert "笑い" not in morph_key_names(neutral)


# -- the measures against hand-computed values ---------------------------------------------------------

def _track(*morphs):
    names, frames, weights = [], [], []
    for name, pts in morphs:
        for f, w in pts:
            names.append(name), frames.append(f), weights.append(w)
    return VmdMotion(morph_keys=make_morph_keys(names, frames, weights))


def test_mouth_windows_and_balanced_accuracy_by_hand():
    dance = _track(("あ", [(0, 0.0), (10, 1.0), (20, 0.0)]))
    mouth = mouth_curve(dance, 32)
    np.testing.assert_allclose(mouth[:21], np.r_[np.arange(11) / 10, 0.9 - np.arange(10) / 10], atol=1e-6)
    assert open_windows(mouth).tolist() == [True, True, True, False]   # frames 16-19 reach 0.4
    real = _track(("い", [(8, 0.0), (9, 0.5), (23, 0.5), (24, 0.0)]), ("まばたき", [(0, 1.0)]))
    assert open_windows(mouth_curve(real, 32)).tolist() == [False, True, True, False]
    # open windows: both hit (1.0); closed: window 0 missed, window 3 hit (0.5)
    assert balanced_accuracy(open_windows(mouth), open_windows(mouth_curve(real, 32))) == pytest.approx(0.75)
    assert np.isnan(balanced_accuracy(np.ones(3, bool), np.ones(3, bool)))


def test_mouth_correlation_matches_an_independent_smoothing():
    rng = np.random.default_rng(3)
    a, b = rng.random(200), rng.random(200)
    ones = np.ones(15)

    def box(x):     # the centred 15-frame mean, the ends averaging what exists
        return np.convolve(x, ones, "same") / np.convolve(np.ones_like(x), ones, "same")

    np.testing.assert_allclose(smooth(a, 15), box(a), atol=1e-12)
    assert mouth_correlation(a, b) == pytest.approx(np.corrcoef(box(a), box(b))[0, 1], abs=1e-12)


def test_blink_rate_cv_and_top_vowel_by_hand():
    blinks = [(f + d, w) for f in (30, 90, 210) for d, w in ((0, 0.0), (2, 1.0), (4, 0.0))]
    track = _track(("まばたき", blinks), ("ウィンク", [(500, 0.0), (502, 1.0), (504, 0.0)]),
                   ("あ", [(0, 0.0), (100, 0.0), (101, 0.6), (110, 0.6), (111, 0.0)]),
                   ("い", [(200, 0.0), (201, 0.3), (210, 0.3), (211, 0.0)]))
    onsets = blink_onsets(track, 1800)
    assert onsets.tolist() == [32, 92, 212, 502]      # the frame each rise passes 0.5
    rate, cv = blink_stats(onsets, 1800)
    gaps = np.array([60, 120, 290.0])
    assert rate == pytest.approx(4.0) and cv == pytest.approx(gaps.std() / gaps.mean())
    assert top_vowel_share(track, 1800) == pytest.approx(6.0 / 9.0)   # あ 0.6 x 10 frames, い 0.3 x 10
    m = face_measures(track, track)
    assert m["face_open_balanced_accuracy"] == pytest.approx(1.0) and m["face_mouth_correlation"] == pytest.approx(1.0)


def test_morph_sampling_holds_before_and_after_and_the_last_key_of_a_frame_wins():
    track = _track(("あ", [(10, 0.5), (20, 1.0), (20, 0.2)]))
    w = sample_morphs(track, ["あ", "い"], 25)
    assert w[0, 0] == pytest.approx(0.5) and w[15, 0] == pytest.approx(0.35) and w[24, 0] == pytest.approx(0.2)
    assert not w[:, 1].any()


# -- style ---------------------------------------------------------------------------------------------------

def test_the_style_learns_a_face_and_an_old_or_faceless_style_falls_back_to_neutral(data_dir, tmp_path):
    wf = read_vmd(data_dir / "dances/wavefile/wavefile_v2.vmd")
    stats = learn_face_stats([wf])
    assert stats.n_dances == 1 and 15 < stats.blinks_per_min < 30
    assert max(stats.vowel_shares) == pytest.approx(top_vowel_share(wf, wf.n_frames), abs=1e-4)
    assert stats.vowel_shares[3] == 0.0 and sum(stats.vowel_shares) == pytest.approx(1.0, abs=1e-3)  # no え in it
    assert learn_face_stats([read_vmd(data_dir / "dances/dance_loops/02_dance_loop.vmd")]) == NEUTRAL
    style = load_default_style()
    assert face_stats_of(style).n_dances > 0
    # a version-2 file (before the face) still loads, and dances with the neutral face
    old = tmp_path / "old.npz"
    style.metadata.pop("face")
    save_style(style, old)
    import zipfile
    with zipfile.ZipFile(old) as z:
        parts = {n: z.read(n) for n in z.namelist()}
    meta = json.loads(np.load(old)["metadata"].tobytes())
    meta["schema_version"] = 2
    buf = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    import io
    b = io.BytesIO()
    np.save(b, buf)
    parts["metadata.npy"] = b.getvalue()
    with zipfile.ZipFile(old, "w") as z:
        for n, data in parts.items():
            z.writestr(n, data)
    assert face_stats_of(load_style(old)) == NEUTRAL


def test_a_style_with_a_broken_face_is_refused(tmp_path):
    style = load_default_style()
    for bad in ({"blinks_per_min": "many"}, {"vowel_shares": [1, 2]}, {"expressions": [{"name": 3}]}):
        style.metadata["face"] = {**NEUTRAL.to_metadata(), **bad}
        with pytest.raises(InvalidFileError, match="face"):
            style.validate(tmp_path / "x.npz")


# -- the commands and the file ------------------------------------------------------------------------------

def test_face_off_writes_no_morph_keys_and_the_face_command_agrees_with_dance(capsys, clip, tmp_path, data_dir):
    full, off, face = tmp_path / "full.vmd", tmp_path / "off.vmd", tmp_path / "face.vmd"
    assert run(capsys, "-q", "dance", clip, "-o", full, "--audio-start-frame", 30)[0] == 0
    assert run(capsys, "-q", "dance", clip, "-o", off, "--audio-start-frame", 30, "--face", "off")[0] == 0
    rc, _, err = run(capsys, "face", clip, "-o", face, "--audio-start-frame", 30)
    assert rc == 0 and "morph keys" in err
    v_full, v_off, v_face = read_vmd(full), read_vmd(off), read_vmd(face)
    assert len(v_off.morph_keys) == 0 and len(v_full.morph_keys) > 100
    np.testing.assert_array_equal(v_full.bone_keys, v_off.bone_keys)           # the face leaves the body alone
    assert len(v_face.bone_keys) == 0 and v_face.n_frames == v_full.n_frames
    n = v_full.n_frames
    share = [open_windows(mouth_curve(v, n)).mean() for v in (v_full, v_face)]
    assert abs(share[0] - share[1]) <= 0.05 and share[0] > 0.5
    # the same mouth; the dance's blinks also wait for its body's big moves, which the face alone has not
    np.testing.assert_array_equal(mouth_curve(v_full, n), mouth_curve(v_face, n))
    rates = [blink_stats(blink_onsets(v, n), n)[0] for v in (v_full, v_face)]
    assert abs(rates[0] - rates[1]) < 8, rates
    # nothing sings before the song starts at frame 30
    assert mouth_curve(v_full, n)[:30].max() == 0.0
    eyes = tmp_path / "eyes.vmd"
    assert run(capsys, "-q", "dance", clip, "-o", eyes, "--face", "eyes")[0] == 0
    assert set(morph_key_names(read_vmd(eyes).morph_keys)) == {"まばたき"}
    rc, out, _ = run(capsys, "evaluate", face, "--ref", full, "--json")
    doc = json.loads(out)
    assert rc == 0 and doc["face"]["face_open_balanced_accuracy"] == pytest.approx(1.0)
    # beside the body's metrics, a real dance without a face is still a --ref (its stage): the face is measured alone
    loop = data_dir / "dances/dance_loops/02_dance_loop.vmd"
    rc, out, err = run(capsys, "evaluate", full, "--audio", clip, "--audio-start-frame", 30, "--ref", loop, "--json")
    doc = json.loads(out)
    assert rc == 0, err
    assert "face_open_balanced_accuracy" not in doc["face"] and doc["face"]["face_open_share"] > 0.5


def test_a_dance_with_a_face_reads_back_byte_exact(clip, tmp_path, capsys):
    out = tmp_path / "d.vmd"
    assert run(capsys, "-q", "dance", clip, "-o", out, "--keys", "reduced")[0] == 0
    data = out.read_bytes()
    vmd = read_vmd_bytes(data)
    assert len(vmd.morph_keys) > 100 and vmd_to_bytes(vmd) == data
    assert {"あ", "い", "まばたき"} <= set(morph_key_names(vmd.morph_keys))


ORACLE = Path(__file__).parent / "oracle"


@pytest.mark.skipif(shutil.which("node") is None or not (ORACLE / "node_modules" / "mmd-parser").is_dir(),
                    reason="node or tests/oracle/node_modules missing (run: cd tests/oracle && npm install)")
def test_the_vmd_oracle_reads_the_face(clip, tmp_path, capsys):
    out = tmp_path / "d.vmd"
    assert run(capsys, "-q", "dance", clip, "-o", out)[0] == 0
    ref = json.loads(subprocess.run([shutil.which("node"), str(ORACLE / "vmd_json.js"), str(out)],
                                    capture_output=True, check=True, timeout=60).stdout)
    vmd = read_vmd(out)
    names = morph_key_names(vmd.morph_keys)
    assert ref["morphCount"] == len(vmd.morph_keys)
    assert ref["firstMorph"] == {"name": names[0], "frame": int(vmd.morph_keys[0]["frame"]),
                                 "weight": pytest.approx(float(vmd.morph_keys[0]["weight"]))}
    assert ref["lastMorph"]["name"] == names[-1]
    assert ref["morphFrameSum"] == int(vmd.morph_keys["frame"].astype(np.int64).sum())
    assert ref["morphWeightSum"] == pytest.approx(float(vmd.morph_keys["weight"].astype(np.float64).sum()), abs=1e-4)
    assert ref["motionCount"] == len(vmd.bone_keys)


@pytest.mark.parametrize("case", ["missing", "not_vmd", "start_frame", "bad_ref", "ref_no_face", "no_face_no_audio"])
def test_bad_input_is_one_line_exit_2(capsys, clip, tmp_path, data_dir, case):
    out = tmp_path / "f.vmd"
    argv = {"missing": ("face", tmp_path / "nope.mp3", "-o", out),
            "not_vmd": ("face", clip, "-o", tmp_path / "f.txt"),
            "start_frame": ("face", clip, "-o", out, "--audio-start-frame", -1),
            "bad_ref": ("evaluate", data_dir / "dances/wavefile/wavefile_v2.vmd", "--ref", clip),
            "ref_no_face": ("evaluate", data_dir / "dances/wavefile/wavefile_v2.vmd", "--ref",
                            data_dir / "dances/dance_loops/02_dance_loop.vmd"),
            "no_face_no_audio": ("evaluate", data_dir / "dances/dance_loops/02_dance_loop.vmd")}[case]
    rc, _, err = run(capsys, *argv)
    assert rc == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    assert not out.exists() and not (tmp_path / "f.txt").exists()


def test_the_api_dance_has_the_face_and_evaluate_measures_it(clip, tmp_path):
    import gpchoreo

    m = gpchoreo.dance(clip)
    assert m.morph_keys is not None and len(m.morph_keys) > 100
    m.to_vmd(tmp_path / "api.vmd")
    assert len(read_vmd(tmp_path / "api.vmd").morph_keys) == len(m.morph_keys)
    result = gpchoreo.evaluate(m, song=clip, ref=tmp_path / "api.vmd")
    assert result["face_open_balanced_accuracy"] == pytest.approx(1.0)
    assert 0.5 < result["face_open_share"] <= 1.0
    bare = gpchoreo.dance(clip, face="off")
    assert bare.morph_keys is None and "face_open_share" not in gpchoreo.evaluate(bare, song=clip)
    with pytest.raises(ParameterError, match="face"):
        gpchoreo.dance(clip, face="mouth")


def test_a_training_task_reads_the_body_speed_from_the_motion_it_sampled(data_dir):
    """dance_face(vmd, motion) takes the body's speed from the training motion instead of sampling the VMD
    again: the same numbers but for the last bits of the correlations (rounded to 3 digits in a style)."""
    from gpchoreo.body.motion import sample_vmd
    from gpchoreo.body.pose import PoseEncoder
    from gpchoreo.io.vmd import read_vmd
    from gpchoreo.learn.face_stats import dance_face
    from gpchoreo.learn.motion_bars import training_bones

    compared = 0
    for path in sorted((data_dir / "dances").glob("*/*.vmd")):
        vmd = read_vmd(path)
        alone = dance_face(vmd)
        if alone is None or not alone["expr"]:
            continue
        shared = dance_face(vmd, sample_vmd(vmd, bones=training_bones(vmd, PoseEncoder())))
        rest = [repr({k: v for k, v in f.items() if k not in ("expr", "vowels")}) for f in (shared, alone)]
        assert rest[0] == rest[1]     # repr: a blink cv may be nan
        assert np.array_equal(shared["vowels"], alone["vowels"]) and shared["expr"].keys() == alone["expr"].keys()
        for name, (share, weight, corr) in alone["expr"].items():
            assert shared["expr"][name][:2] == (share, weight)
            assert abs(shared["expr"][name][2] - corr) < 1e-12
        compared += 1
    assert compared >= 3
