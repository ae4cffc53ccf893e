"""The Python API: the README's "From Python" example runs as written, and the calls agree with the CLI."""

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import gpchoreo
from gpchoreo.cli import main

README = Path(__file__).resolve().parents[1] / "README.md"


def _readme_example() -> str:
    text = README.read_text(encoding="utf-8")
    section = text.split("## From Python", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


@pytest.fixture
def workdir(tmp_path, data_dir, monkeypatch):
    """The files the example names: song.mp3 and a folder my_dances/ of two real dance loops (links)."""
    (tmp_path / "song.mp3").symlink_to(data_dir / "songs/wavefile_short.mp3")
    dances = tmp_path / "my_dances"
    dances.mkdir()
    for n in ("02", "05"):
        (dances / f"{n}.vmd").symlink_to(data_dir / f"dances/dance_loops/{n}_dance_loop.vmd")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_the_readme_example_runs(workdir, capsys):
    exec(compile(_readme_example(), "README.md (From Python)", "exec"), {})
    out = capsys.readouterr().out
    assert re.search(r"\d+ BPM, 4 beats a bar, \d+ bars", out), out
    assert "beat alignment" in out
    for name in ("dance.vmd", "mine.vmd", "mystyle.npz"):
        assert (workdir / name).stat().st_size > 1000
    motion = gpchoreo.load_motion(workdir / "dance.vmd")
    assert motion.duration > 80            # covers the whole 90-s song
    style = gpchoreo.load_style(workdir / "mystyle.npz")
    assert sorted(s["dance_id"] for s in style.metadata["sources"]) == ["02", "05"]
    assert all(s["tempo_bpm"] == 120 for s in style.metadata["sources"])


def test_api_dance_is_the_cli_dance(workdir, data_dir):
    """Same song, grid and seed: the API and `gpchoreo dance` write the same bytes."""
    beats = data_dir / "reference_beats/songs__wavefile_short.beats"
    assert main(["-q", "dance", "song.mp3", "--beats", str(beats), "--seed", "4", "--zip", "0.2",
                 "-o", "cli.vmd"]) == 0
    gpchoreo.dance("song.mp3", seed=4, grid=beats, options=gpchoreo.DanceOptions(zip=0.2)).to_vmd("api.vmd")
    assert (workdir / "api.vmd").read_bytes() == (workdir / "cli.vmd").read_bytes()


def test_songs_as_samples_and_bad_arguments(data_dir):
    from gpchoreo.io.audio import load_audio

    y, sr = load_audio(data_dir / "beats/gtzan/country.00000.wav")
    grid = gpchoreo.track_beats((y, sr))
    assert grid == gpchoreo.track_beats(data_dir / "beats/gtzan/country.00000.wav")
    fixed = gpchoreo.track_beats((y, sr), options=gpchoreo.GridOptions(bpm=100, meter=3))
    assert fixed.meter == 3 and fixed.tempo == pytest.approx(100)
    with pytest.raises(gpchoreo.ParameterError, match="mono"):
        gpchoreo.track_beats((np.zeros((100, 2)), sr))
    with pytest.raises(gpchoreo.ParameterError, match="sample rate"):
        gpchoreo.track_beats((y, -5))
    with pytest.raises(gpchoreo.ParameterError, match="--zip"):
        gpchoreo.DanceOptions(zip=2.0)
    with pytest.raises(gpchoreo.ParameterError, match="--pin 40=0: the song has"):
        gpchoreo.dance((y, sr), grid=grid, options=gpchoreo.DanceOptions(pins={40: 0}))


def test_python_dash_m_is_the_console_script():
    env = dict(os.environ)
    r = subprocess.run([sys.executable, "-m", "gpchoreo", "--version"], capture_output=True, text=True, env=env)
    assert r.returncode == 0 and r.stdout.strip() == f"gpchoreo {gpchoreo.__version__}"
    r = subprocess.run([sys.executable, "-m", "gpchoreo", "info", "/nonexistent.vmd"], capture_output=True,
                       text=True, env=env)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "nonexistent.vmd" in r.stderr
