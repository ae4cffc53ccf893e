"""Training checks a dance's song offset against the dance's own pauses, and never corrects it."""

from __future__ import annotations

import pytest

from gpchoreo.body.motion import load_motion
from gpchoreo.music.beatgrid import read_grid
from gpchoreo.learn.corpus import CorpusEntry
from gpchoreo.learn.training import check_song_offset, grid_for_entry, train_style
from gpchoreo.music.motion_beats import grid_lag


@pytest.fixture(scope="module")
def wavefile(data_dir):
    motion = load_motion(data_dir / "dances" / "wavefile" / "wavefile_v2.vmd")
    beats = data_dir / "reference_beats" / "songs__wavefile_short.beats"
    return motion, beats


@pytest.mark.parametrize("offset", [150, 159, 160])  # within half a beat (6.7 frames) of 155
def test_wrong_offset_names_the_one_that_fits(wavefile, offset):
    motion, beats = wavefile
    entry = CorpusEntry(motion=beats, audio_start_frame=offset, beats=beats)
    note = check_song_offset(entry, motion, read_grid(beats).offset(offset / 30))
    assert note is not None and f"audio_start_frame = {offset}" in note
    fit = int(note.split("audio_start_frame = ")[2].split()[0])
    assert abs(fit - 155) <= 1, note


def test_right_offset_is_quiet(wavefile):
    motion, beats = wavefile
    grid = read_grid(beats).offset(155 / 30)
    assert abs(grid_lag(motion, grid)[0]) <= 1
    assert check_song_offset(CorpusEntry(motion=beats, audio_start_frame=155, beats=beats), motion, grid) is None


def test_training_summary_warns_and_keeps_the_users_offset(data_dir, wavefile):
    _, beats = wavefile
    vmd = data_dir / "dances" / "wavefile" / "wavefile_v2.vmd"
    style, report = train_style([CorpusEntry(motion=vmd, dance_id="wavefile", audio_start_frame=160, beats=beats)])
    text = report.summary()
    assert len(report.warnings) == 1 and "warning" in text and "audio_start_frame = 160" in text
    fit = int(report.warnings[0][1].split("audio_start_frame = ")[2].split()[0])
    assert abs(fit - 155) <= 1
    # the offset was used as given: the grid the bars were cut on is the song's shifted by 160 frames
    entry = CorpusEntry(motion=vmd, audio_start_frame=160, beats=beats)
    grid, src = grid_for_entry(entry, load_motion(vmd))
    assert src == "beats file"
    assert grid.times[0] == pytest.approx(read_grid(beats).times[0] + 160 / 30)


def test_cli_train_warns_even_when_quiet(data_dir, wavefile, tmp_path, capsys):
    from gpchoreo.cli import main
    _, beats = wavefile
    vmd = data_dir / "dances" / "wavefile" / "wavefile_v2.vmd"
    out = tmp_path / "s.npz"
    rc = main(["-q", "train", str(vmd), "--beats", str(beats), "--audio-start-frame", "160", "-o", str(out)])
    err = capsys.readouterr().err
    assert rc == 0 and out.is_file()
    assert err.count("\n") == 1 and "warning" in err and "audio_start_frame = 160" in err
