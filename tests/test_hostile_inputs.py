"""Headers that lie, text with control characters, names that are not UTF-8, options a command would ignore,
hints the options refuse, a checkout without the real data, an hour of silent lead-in."""

import os
import shutil
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from gpchoreo.cli import main


def _one_line_error(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("gpchoreo: error: ") and "Traceback" not in err, err
    return lines[0]


def _wav(path: Path, rate: int, n_samples: int = 44100, sparse_bytes: int = 0) -> Path:
    """A mono 16-bit WAV whose header says ``rate`` Hz (``sparse_bytes``: that much data, as a hole)."""
    n_data = sparse_bytes or 2 * n_samples
    fmt = struct.pack("<HHIIHH", 1, 1, rate, (2 * rate) % 2 ** 32, 2, 16)
    head = b"WAVE" + b"fmt " + struct.pack("<I", 16) + fmt + b"data" + struct.pack("<I", n_data)
    with open(path, "wb") as f:
        f.write(b"RIFF" + struct.pack("<I", len(head) + n_data) + head)
        if sparse_bytes:
            f.truncate(f.tell() + sparse_bytes)      # no disk used, and no memory to make it
        else:
            f.write(np.zeros(n_samples, "<i2").tobytes())
    return path


@pytest.fixture(scope="module")
def song(click_song):
    return click_song


# ------------------------------------------------------------------ audio headers
@pytest.mark.parametrize("case, expected", [
    ("1 Hz", "sample rate 1 Hz"),                  # 88 KB that claim 12 hours: 15 GB and minutes before
    ("4 GHz", "sample rate 4000000000 Hz"),        # libsndfile's "SF_INFO struct incomplete" before
    ("7 hours", "claims 7.0 hours"),               # a 200 MB hole at 8 kHz
])
@pytest.mark.parametrize("command", ["beats", "dance"])
def test_an_audio_header_out_of_range_is_refused_at_once(tmp_path, capsys, case, expected, command):
    path = {"1 Hz": lambda p: _wav(p, 1), "4 GHz": lambda p: _wav(p, 4_000_000_000),
            "7 hours": lambda p: _wav(p, 8000, sparse_bytes=2 * 8000 * 7 * 3600)}[case](tmp_path / "x.wav")
    t0 = time.perf_counter()
    rc = main(["-q", command, str(path), "--bpm", "120", "-o", str(tmp_path / "out.vmd")])
    took = time.perf_counter() - t0
    assert rc == 2 and expected in _one_line_error(capsys.readouterr().err)
    assert took < 1.0, took
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.wav"]


def test_rates_at_the_ends_of_the_range_are_read(tmp_path):
    from gpchoreo.io.audio import load_audio

    for rate in (8000, 384000):
        y, sr = load_audio(_wav(tmp_path / f"{rate}.wav", rate, n_samples=rate // 2))
        assert sr == 22050 and abs(y.shape[0] - 11025) <= 2


# ------------------------------------------------------------------ text in headers and on the screen
@pytest.mark.parametrize("command", ["dance", "face"])
@pytest.mark.parametrize("name", ["two\nlines", "bell\x01", "tab\there", "nul\x00"])
def test_a_model_name_with_control_characters_is_refused(song, tmp_path, capsys, name, command):
    rc = main(["-q", command, str(song), "--bpm", "120", "-o", str(tmp_path / "d.vmd"), "--model-name", name])
    assert rc == 2 and "--model-name" in _one_line_error(capsys.readouterr().err)
    assert list(tmp_path.iterdir()) == []


def test_info_escapes_what_a_hostile_vmd_holds(data_dir, tmp_path, capsys):
    from gpchoreo.io.vmd import read_vmd, write_vmd

    vmd = read_vmd(data_dir / "dances/dance_loops/02_dance_loop.vmd")
    vmd.model_name_raw = b"evil\nline\x1b[31m\x01".ljust(20, b"\0")
    keys = vmd.bone_keys.copy()
    keys["name"][keys["name"] == keys["name"][0]] = np.frombuffer(b"bo\nne".ljust(15, b"\0"), "V15")[0]
    vmd.bone_keys = keys
    write_vmd(vmd, tmp_path / "evil.vmd")
    assert main(["info", str(tmp_path / "evil.vmd")]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\x01" not in out
    assert "model name:  evil\\nline\\x1b[31m\\x01" in out and "bo\\nne" in out
    lines = out.splitlines()
    assert not any(line.startswith(("line", "ne")) for line in lines)   # no value spilled onto a line of its own


def test_a_name_that_is_not_utf8_is_shown_as_its_bytes(tmp_path, capsys):
    name = os.fsdecode(tmp_path / os.fsdecode(b"caf\xff\n.wav"))
    assert main(["-q", "beats", name]) == 2
    line = _one_line_error(capsys.readouterr().err)
    assert "caf\\xff\\n.wav: no such file" in line and "\\udc" not in line


def test_a_status_line_with_an_odd_name_stays_one_readable_line(song, tmp_path, capsys):
    odd = tmp_path / os.fsdecode(b"s\xe9\tong.wav")
    shutil.copy(song, odd)
    assert main(["beats", str(odd), "--bpm", "120"]) == 0
    captured = capsys.readouterr()
    assert "s\\xe9\\tong.wav: 6.0 s of audio" in captured.err
    assert captured.out.startswith("s\\xe9\\tong.wav: tempo 120.0 BPM") and captured.out.count("\n") == 1


# ------------------------------------------------------------------ options: ranges, ignored options, hints
@pytest.mark.parametrize("extra, option", [
    (["--bpm", "60"], "--bpm"), (["--meter", "3"], "--meter"), (["--bpm", "60", "--meter", "3"], "--bpm"),
    (["--bpm", "60", "--offset", "0.5"], "--bpm")])
def test_train_refuses_the_options_its_song_would_override(data_dir, tmp_path, capsys, extra, option):
    vmd = data_dir / "dances/wavefile/wavefile_v2.vmd"
    rc = main(["-q", "train", str(vmd), "--audio", str(data_dir / "songs/wavefile_short.mp3"), *extra,
               "-o", str(tmp_path / "s.npz")])
    line = _one_line_error(capsys.readouterr().err)
    assert rc == 2 and f"{option} would be ignored" in line and "--audio" in line
    rc = main(["-q", "train", str(vmd), "--beats", str(data_dir / "reference_beats/songs__wavefile_short.beats"),
               "--audio", str(data_dir / "songs/wavefile_short.mp3"), "-o", str(tmp_path / "s.npz")])
    assert rc == 2 and "--audio would be ignored: the beats come from --beats" in \
        _one_line_error(capsys.readouterr().err)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("extra, expected", [
    ("-o {d}/a.mp4 --fps 1e-9", "--fps (the video's frame rate) must be 1..120 frames a second, got 1e-09"),
    ("-o {d}/a.mp4 --fps 0.5", "must be 1..120"),
    ("-o {d}/a.png --start 5 --end 5", "--end 5 s must be after --start 5 s"),
    ("-o {d}/a.mp4 --start 5 --end 4.5", "--end 4.5 s must be after --start 5 s"),
    ("-o {d}/a.png --start 500", "--start 500 s is past the end of the motion (87.83 s)"),
    ("-o {d}/a.png --fps 15", "--fps would be ignored"),
])
def test_preview_ranges_mean_what_they_say_and_quote_the_users_values(data_dir, tmp_path, capsys, extra,
                                                                      expected):
    vmd = data_dir / "dances/galaxias/galaxias_miku_v2.vmd"    # its first key is past frame 0
    assert main(["-q", "preview", str(vmd), *extra.format(d=tmp_path).split()]) == 2
    assert expected in _one_line_error(capsys.readouterr().err)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("extra, option", [(["--seed", "3"], "--seed"), (["--style", "{style}"], "--style")])
def test_evaluate_refuses_the_system_options_for_a_given_dance(data_dir, song, capsys, extra, option):
    from gpchoreo.learn.style import default_style_path

    vmd = data_dir / "dances/dance_loops/02_dance_loop.vmd"
    extra = [e.format(style=default_style_path()) for e in extra]
    assert main(["-q", "evaluate", str(vmd), "--audio", str(song), "--bpm", "120", *extra]) == 2
    line = _one_line_error(capsys.readouterr().err)
    assert f"{option} would be ignored" in line and "02_dance_loop.vmd wins" in line


def test_the_song_offset_hint_is_a_value_the_option_takes(data_dir):
    """At offset 0 the dance's pauses fit 4 frames earlier: the hint names 9 (a beat later), not -4."""
    from gpchoreo.body.motion import load_motion
    from gpchoreo.commands._checks import check_audio_start_frame
    from gpchoreo.learn.corpus import CorpusEntry
    from gpchoreo.learn.training import check_song_offset
    from gpchoreo.music.beatgrid import read_grid

    motion = load_motion(data_dir / "dances/wavefile/wavefile_v2.vmd")
    beats = data_dir / "reference_beats/songs__wavefile_short.beats"
    for offset in (0, 1, 2):
        note = check_song_offset(CorpusEntry(motion=beats, audio_start_frame=offset, beats=beats), motion,
                                 read_grid(beats).offset(offset / 30))
        fit = int(note.split("audio_start_frame = ")[2].split()[0])
        assert "before" in note and check_audio_start_frame(fit) == fit and abs(fit - 9) <= 1, note


# ------------------------------------------------------------------ a checkout without ../shared/data
def test_without_the_real_data_collection_says_so(tmp_path):
    repo = tmp_path / "checkout"
    shutil.copytree(Path(__file__).parent, repo / "tests", ignore=shutil.ignore_patterns("__pycache__"))
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "--collect-only", "-p", "no:cacheprovider",
                        "tests/test_keyreduce.py", "tests/test_sampling.py", "tests/test_vmd.py"],
                       cwd=repo, capture_output=True, text=True, timeout=120)
    out = r.stdout + r.stderr
    assert r.returncode != 0 and "IndexError" not in out
    assert out.count("real data not found at") >= 3, out


# ------------------------------------------------------------------ a silent lead-in
LEAD_IN = 27000

@pytest.fixture(scope="module")
def lead_in_dance(song):
    """The same dance with no lead-in and with 15 minutes of it (27000 frames before the song; the keys of
    the hold do not depend on its length, an hour's 108000 frames only take longer to test)."""
    import gpchoreo
    from gpchoreo.make.options import DanceOptions
    from gpchoreo.music.beatgrid import BeatGrid

    grid = BeatGrid.from_bpm(120, 0.0, 4, 6.0)
    return {asf: gpchoreo.dance(str(song), grid=grid, options=DanceOptions(audio_start_frame=asf))
            for asf in (0, LEAD_IN)}


@pytest.mark.parametrize("keys", ["full", "reduced"])
def test_a_silent_lead_in_costs_no_keys(lead_in_dance, keys):
    from gpchoreo.body.export import dance_to_vmd
    from gpchoreo.body.motion import sample_vmd
    from gpchoreo.io.vmd import read_vmd_bytes, vmd_to_bytes

    plain, led = lead_in_dance[0], lead_in_dance[LEAD_IN]
    small, big = (dance_to_vmd(m, "gpchoreo", keys) for m in (plain, led))
    # the hold, then a half-second ramp into the first move: a few hundred keys more, not 27000 x 16
    assert len(big.bone_keys) < len(small.bone_keys) + 30 * plain.n_bones
    assert len(vmd_to_bytes(big)) < 1.2 * len(vmd_to_bytes(small)) + 10_000
    # what MMD plays is the dense motion, the hold included: exactly with full keys (up to float32),
    # within the reduction's tolerance with reduced ones
    back = sample_vmd(read_vmd_bytes(vmd_to_bytes(big)), bones=led.bone_names, n_frames=led.n_frames)
    pos_tol, rot_tol = (1e-4, 0.01) if keys == "full" else (0.011, 0.51)
    assert np.abs(back.positions - led.positions).max() < pos_tol
    dots = np.abs(np.sum(back.quaternions * led.quaternions, axis=-1))
    assert np.degrees(2 * np.arccos(np.clip(dots, -1, 1))).max() < rot_tol


def test_a_dance_that_moves_every_frame_keeps_a_key_per_frame(lead_in_dance):
    """No held pose in a normal dance: full keys are still one per frame and bone (its bytes unchanged)."""
    from gpchoreo.body.export import dance_to_vmd, held_frames

    plain = lead_in_dance[0]
    assert not held_frames(plain).any()
    assert len(dance_to_vmd(plain, "gpchoreo", "full").bone_keys) == plain.n_frames * plain.n_bones
