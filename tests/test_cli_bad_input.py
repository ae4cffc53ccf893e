"""User mistakes on every command: one line on stderr naming the option or file, exit 2, no file left.

Each case fails before any decoding or synthesis, so the whole file runs in a few seconds.
"""

import os
from pathlib import Path

import numpy as np
import pytest
import soundfile as sf

from gpchoreo.io.atomic import check_output_path
from gpchoreo.cli import main
from gpchoreo.errors import ParameterError


@pytest.fixture
def files(tmp_path, data_dir):
    """Inputs in ``tmp_path/in`` and an empty ``tmp_path/out`` that must stay empty."""
    src = tmp_path / "in"
    src.mkdir()
    sf.write(src / "song.wav", np.random.default_rng(0).normal(0, 0.1, 22050 * 3), 22050)
    (src / "text.npz").write_text("hello world\n")
    (src / "text.pmx").write_text("hello world\n")
    (src / "text.beats").write_text("hello world\n")
    beat_lines = lambda times, numbers: "".join(f"{t:.4f}\t{b}\n" for t, b in zip(times, numbers))  # noqa: E731
    (src / "dense.beats").write_text(beat_lines(np.arange(90000) * 0.001, np.arange(90000) % 4 + 1))
    (src / "fast.beats").write_text(beat_lines(np.arange(64) * 0.1, np.arange(64) % 4 + 1))      # 600 BPM
    (src / "slow.beats").write_text(beat_lines(np.arange(16) * 6.0, np.arange(16) % 4 + 1))      # 10 BPM
    (src / "17.beats").write_text(beat_lines(np.arange(40) * 0.5, np.arange(40) % 17 + 1))       # 17/4
    (src / "huge.beats").write_text("0.5\t1\n1.0\t99999999999999999999\n")
    (src / "one.beats").write_text("0.5\t1\n")
    (src / "ones.beats").write_text(beat_lines(np.arange(16) * 0.5, np.ones(16, int)))
    loop = (data_dir / "dances/dance_loops/02_dance_loop.vmd").as_posix()
    loop2 = (data_dir / "dances/dance_loops/03_dance_loop.vmd").as_posix()
    (src / "neg.toml").write_text(f'[[dance]]\nmotions = ["{loop}"]\nbpm = 120\naudio_start_frame = -5\n')
    (src / "dup_id.toml").write_text(f'[[dance]]\nid = "a"\nmotions = ["{loop}"]\nbpm = 120\n'
                                     f'[[dance]]\nid = "a"\nmotions = ["{loop2}"]\nbpm = 120\n')
    (src / "dup_vmd.toml").write_text(f'[[dance]]\nid = "a"\nmotions = ["{loop}"]\nbpm = 120\n'
                                      f'[[dance]]\nid = "b"\nmotions = ["{loop}"]\nbpm = 120\n')
    (src / "cut.vmd").write_bytes((data_dir / "dances/galaxias/galaxias_miku_v2.vmd").read_bytes()[:50])
    out = tmp_path / "out"
    out.mkdir()
    return {"song": src / "song.wav", "style": src / "text.npz", "pmx": src / "text.pmx",
            "beatsfile": src / "text.beats", "out": out, "dir": src,
            "vmd": data_dir / "dances/galaxias/galaxias_miku_v2.vmd", "cutvmd": src / "cut.vmd",
            "corpus": data_dir / "corpus.toml"}


# (argv with {placeholders}, a piece of the expected message)
CASES = {
    # dance
    "dance seed -1": ("dance {song} -o {out}/a.vmd --seed -1", "--seed"),
    "dance variety nan": ("dance {song} -o {out}/a.vmd --variety nan", "--variety"),
    "dance variety -1": ("dance {song} -o {out}/a.vmd --variety -1", "--variety"),
    "dance max-repeat 0": ("dance {song} -o {out}/a.vmd --max-repeat 0", "--max-repeat"),
    "dance energy 0": ("dance {song} -o {out}/a.vmd --energy 0", "--energy"),
    "dance energy nan": ("dance {song} -o {out}/a.vmd --energy nan", "--energy"),
    "dance energy 10": ("dance {song} -o {out}/a.vmd --energy 10", "--energy"),
    "dance pin twice": ("dance {song} -o {out}/a.vmd --pin 1=1,1=2", "pinned twice"),
    "dance meter 1": ("dance {song} -o {out}/a.vmd --meter 1", "--meter"),
    "dance meter 13": ("dance {song} -o {out}/a.vmd --meter 13", "--meter"),
    "dance bpm 100000": ("dance {song} -o {out}/a.vmd --bpm 100000", "--bpm"),
    "dance offset nan": ("dance {song} -o {out}/a.vmd --bpm 120 --offset nan", "--offset"),
    "dance -o not .vmd": ("dance {song} -o {out}/a.mp4", ".vmd"),
    "dance preview .xyz": ("dance {song} -o {out}/a.vmd --preview {out}/a.xyz", "a.xyz"),
    "dance preview model bad": ("dance {song} -o {out}/a.vmd --preview {out}/a.png --preview-model {pmx}",
                                "text.pmx"),
    "dance preview model alone": ("dance {song} -o {out}/a.vmd --preview-model {pmx}", "--preview"),
    "dance style not zip": ("dance {song} -o {out}/a.vmd --style {style}", "not a zip archive"),
    "dance into /proc": ("dance {song} -o /proc/gpchoreo-qa.vmd", "cannot write in output folder /proc"),
    "dance offset 1e308": ("dance {song} -o {out}/a.vmd --bpm 120 --offset 1e308", "--offset"),
    "dance downbeat-shift huge": ("dance {song} -o {out}/a.vmd --downbeat-shift 99999999999999999999",
                                  "--downbeat-shift"),
    "dance downbeat-shift no time": ("dance {song} -o {out}/a.vmd --downbeat-shift 1@", "--downbeat-shift 1@"),
    "dance downbeat-shift nan time": ("dance {song} -o {out}/a.vmd --downbeat-shift -1@nan", "SECONDS"),
    "dance downbeat-shift half beat": ("dance {song} -o {out}/a.vmd --downbeat-shift 0.5@10", "K or K@SECONDS"),
    "beats downbeat-shift before 0": ("beats {song} -o {out}/a.beats --downbeat-shift 1@-3", "SECONDS"),
    "beats downbeat-shift huge K": ("beats {song} -o {out}/a.beats --downbeat-shift=-99999@3", "within"),
    "beats model without view": ("beats {song} --model {pmx}", "--model is an option of --view"),
    "beats view of a dance": ("beats {vmd} --view", "gpchoreo view"),
    "beats view bad model": ("beats {song} --view --model {pmx} --export {out}/site", "text.pmx"),
    "dance audio-start-frame huge": ("dance {song} -o {out}/a.vmd --audio-start-frame 100000000",
                                     "--audio-start-frame"),
    "dance model-name too long": ("dance {song} -o {out}/a.vmd --model-name abcdefghijklmnopqrstuvwxyz",
                                  "--model-name"),
    "face model-name too long": ("face {song} -o {out}/a.vmd --model-name abcdefghijklmnopqrstuvwxyz",
                                 "is 26 bytes in Shift-JIS"),
    "dance structure contradicted": ("dance {song} -o {out}/a.vmd --structure exact --no-structure",
                                     "--no-structure and --structure exact"),
    "dance pin bar 0": ("dance {song} -o {out}/a.vmd --pin 0=1", "bars count from 1"),
    "dance beats 1 ms apart": ("dance {song} -o {out}/a.vmd --beats {dir}/dense.beats", "dense.beats: line 2"),
    "dance beats 600 BPM": ("dance {song} -o {out}/a.vmd --beats {dir}/fast.beats", "600 BPM"),
    "dance beats 10 BPM": ("dance {song} -o {out}/a.vmd --beats {dir}/slow.beats", "10 BPM"),
    "dance beats 17/4": ("dance {song} -o {out}/a.vmd --beats {dir}/17.beats", "17.beats: line 13"),
    "dance beats huge number": ("dance {song} -o {out}/a.vmd --beats {dir}/huge.beats", "huge.beats: line 2"),
    "dance beats one beat": ("dance {song} -o {out}/a.vmd --beats {dir}/one.beats", "one.beats"),
    "dance beats all downbeats": ("dance {song} -o {out}/a.vmd --beats {dir}/ones.beats", "every beat is a downbeat"),
    # beats of a motion: the same grid options as for a song
    "beats vmd meter 0": ("beats {vmd} -o {out}/a.beats --meter 0", "--meter"),
    "beats vmd offset alone": ("beats {vmd} -o {out}/a.beats --offset 1", "--offset needs --bpm"),
    "beats vmd beats+bpm": ("beats {vmd} -o {out}/a.beats --beats {beatsfile} --bpm 120", "not both"),
    # evaluate
    "evaluate seed -1": ("evaluate --system paper --audio {song} --seed -1", "--seed"),
    "evaluate leave-out typo": ("evaluate --system random-bars --audio {song} --corpus {corpus} "
                                "--leave-out nosuch", "nosuch"),
    "evaluate leave-out alone": ("evaluate {vmd} --audio {song} --leave-out wavefile", "--corpus"),
    "evaluate -o not .vmd": ("evaluate --system paper --audio {song} -o {out}/a.txt", ".vmd"),
    "evaluate audio-start-frame huge": ("evaluate {vmd} --audio {song} --audio-start-frame 100000000",
                                        "--audio-start-frame"),
    "train audio-start-frame alone": ("train {vmd} -o {out}/s.npz --audio-start-frame 5", "--audio-start-frame"),
    "preview start -5": ("preview {vmd} -o {out}/a.png --start=-5", "--start"),
    "preview start inf": ("preview {vmd} -o {out}/a.png --start inf", "--start"),
    "train manifest start -5": ("train {dir}/neg.toml -o {out}/s.npz", "audio_start_frame"),
    "train manifest same id": ("train {dir}/dup_id.toml -o {out}/s.npz", "also dance #1"),
    "train manifest same vmd": ("train {dir}/dup_vmd.toml -o {out}/s.npz", "listed twice"),
    # info
    "info plot of a vmd": ("info {vmd} --plot {out}/a.png", "--plot"),
    "info vmd cut after its header": ("info {cutvmd}", "ends after its header"),
    # train
    "train bpm -5": ("train {vmd} -o {out}/s.npz --bpm -5", "--bpm"),
    "train meter 13": ("train {vmd} -o {out}/s.npz --meter 13", "--meter"),
    "train max-clusters 0": ("train {vmd} -o {out}/s.npz --max-clusters 0", "--max-clusters"),
    "train seed -1": ("train {vmd} -o {out}/s.npz --seed -1", "--seed"),
    "train -o not .npz": ("train {vmd} -o {out}/s.vmd", ".npz"),
    "train jobs 0": ("train {vmd} -o {out}/s.npz --jobs 0", "--jobs"),
    "train dask and jobs": ("train {vmd} -o {out}/s.npz --dask tcp://127.0.0.1:1 --jobs 2", "--dask"),
    "train dask nowhere": ("train {vmd} -o {out}/s.npz --dask tcp://127.0.0.1:1", "no Dask scheduler"),
    "train audio-start-frame -3": ("train {vmd} -o {out}/s.npz --audio {song} --audio-start-frame -3",
                                   "--audio-start-frame"),
    # preview without a song: the fixed grid's options are still checked
    "preview meter 0": ("preview {vmd} -o {out}/a.png --bpm 120 --meter 0", "--meter"),
    "preview frames 100000": ("preview {vmd} -o {out}/a.png --frames 100000", "--frames"),
    "preview offset alone": ("preview {vmd} -o {out}/a.png --offset 1", "--offset needs --bpm"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_is_one_line_exit_2_and_no_output(capsys, files, case):
    template, expected = CASES[case]
    if "/proc" in template and not os.path.isdir("/proc"):
        pytest.skip("no /proc here")
    argv = [a.format(**files) for a in template.split()]
    before = {p: p.stat().st_mtime_ns for p in files["dir"].iterdir()}
    rc = main(["-q", *argv])
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("gpchoreo: error: "), err
    assert expected in lines[0], lines[0]
    assert list(files["out"].iterdir()) == [], "a file was left behind"
    assert {p: p.stat().st_mtime_ns for p in files["dir"].iterdir()} == before, "an input was touched"


def test_an_unwritable_folder_is_found_before_any_work(tmp_path):
    # os.access says yes to root and /proc refuses new files anyway: the check really tries.
    if not os.path.isdir("/proc"):
        pytest.skip("no /proc here")
    with pytest.raises(ParameterError, match="cannot write"):
        check_output_path("/proc/gpchoreo-qa.vmd")
    assert check_output_path(tmp_path / "ok.vmd") == Path(tmp_path / "ok.vmd")
    assert list(tmp_path.iterdir()) == []  # the probe file is gone


def _npz_with_metadata(path, header_shape, n_bytes):
    """An .npz with every style array present and a 'metadata' member of ``n_bytes`` under a forged header."""
    import io
    import zipfile

    from gpchoreo.learn.style import ARRAYS

    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False, "shape": header_shape})
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for name in ARRAYS:
            b = io.BytesIO()
            np.save(b, np.zeros(2))
            z.writestr(name + ".npy", b.getvalue())
        with z.open("metadata.npy", "w", force_zip64=True) as f:
            f.write(header.getvalue())
            chunk = bytes(1 << 22)
            for _ in range(n_bytes // len(chunk)):
                f.write(chunk)
            f.write(bytes(n_bytes % len(chunk)))


@pytest.mark.parametrize("kind", ["zip bomb", "forged header"])
def test_a_hostile_style_is_refused_before_it_is_inflated(capsys, tmp_path, kind):
    bad = tmp_path / "bad.npz"
    if kind == "zip bomb":    # ~100 kB that would inflate to 80 MB
        _npz_with_metadata(bad, (10_000_000,), 80_000_000)
        expected = "inflates to"
    else:                     # 16 bytes of data under a header that asks for 8 GB
        _npz_with_metadata(bad, (1_000_000_000,), 16)
        expected = "declares"
    rc = main(["-q", "info", str(bad)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and expected in err[0], err


def test_quiet_is_taken_after_the_command_too(tmp_path, capsys, data_dir):
    """`gpchoreo beats SONG -o X -q` (the README says every command takes -q) works like `-q beats ...`."""
    song = data_dir / "beats/gtzan/country.00000.wav"
    for argv in (["beats", str(song), "-o", str(tmp_path / "a.beats"), "-q"],
                 ["-q", "beats", str(song), "-o", str(tmp_path / "b.beats")]):
        assert main(argv) == 0
        assert capsys.readouterr().err == ""   # no status lines, no progress bar
    assert (tmp_path / "a.beats").read_text() == (tmp_path / "b.beats").read_text()
    main(["beats", str(song), "-o", str(tmp_path / "c.beats")])
    assert "audio" in capsys.readouterr().err  # without -q the status line is there


def test_a_grid_covering_little_of_the_song_dances_with_a_warning(files, capsys):
    """A two-bar beat file for a 3-s song is fine; for the same file under a longer song, say so."""
    (files["dir"] / "bar.beats").write_text("0.1\t1\n0.6\t2\n1.1\t3\n1.6\t4\n2.1\t1\n")
    sf.write(files["dir"] / "long.wav", np.random.default_rng(1).normal(0, 0.1, 22050 * 10), 22050)
    out = files["out"] / "a.vmd"
    assert main(["-q", "dance", str(files["dir"] / "long.wav"), "--beats", str(files["dir"] / "bar.beats"),
                 "--no-structure", "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert "warning: the beat grid" in err and "bar.beats" in err and "20 %" in err and out.is_file()
    out.unlink()
    assert main(["-q", "dance", str(files["song"]), "--beats", str(files["dir"] / "bar.beats"),
                 "--no-structure", "-o", str(out)]) == 0
    assert "warning" not in capsys.readouterr().err


def test_a_wav_shorter_than_its_header_says_is_read_with_a_warning(tmp_path, capsys):
    from gpchoreo.io.audio import load_audio

    full = tmp_path / "full.wav"
    sf.write(full, np.random.default_rng(2).normal(0, 0.1, 22050 * 4).astype(np.float32), 22050, subtype="PCM_16")
    cut = tmp_path / "cut.wav"
    cut.write_bytes(full.read_bytes()[: 44 + 2 * 22050])    # the header still promises 4 s
    y, sr = load_audio(cut)
    assert abs(y.shape[0] / sr - 1.0) < 0.01
    err = capsys.readouterr().err
    assert "cut.wav: truncated?" in err and "4.0 s" in err and "1.0 s" in err
    load_audio(full)
    assert capsys.readouterr().err == ""


def test_only_the_command_run_is_imported():
    """A command registers alone (its module's imports cost a re-training 0.2 s); help and typos list them all."""
    import subprocess
    import sys

    from gpchoreo.cli import _command_modules

    everything = _command_modules([])
    assert "train" in everything and "dance" in everything
    assert _command_modules(["-q", "train", "c.toml", "-o", "s.npz"]) == ["train"]
    assert _command_modules(["trian"]) == everything and _command_modules(["--help", "train"]) == everything
    code = ("import sys; from gpchoreo.cli import build_parser; build_parser(['train', 'x', '-o', 'y.npz']); "
            "print(sorted(m for m in sys.modules if m.startswith('gpchoreo.commands.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "gpchoreo.commands.train" in out and "gpchoreo.commands.dance" not in out
