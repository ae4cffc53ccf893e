"""The main job from the command line: train, dance, info, and bad input that must not leave files."""

import numpy as np
import pytest
import soundfile as sf

from gpchoreo.cli import main
from gpchoreo.io.vmd import read_vmd
from gpchoreo.body.motion import load_motion


def run(capsys, *argv):
    rc = main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


@pytest.fixture(scope="module")
def clip(tmp_path_factory, data_dir):
    """20 s of the GTZAN country clip (a real song with a steady beat)."""
    x, sr = sf.read(data_dir / "beats/gtzan/country.00000.wav")
    path = tmp_path_factory.mktemp("song") / "country20.wav"
    sf.write(path, x[: 20 * sr], sr)
    return path


def test_dance_on_the_default_style_is_reproducible(capsys, clip, tmp_path):
    a, b = tmp_path / "a.vmd", tmp_path / "b.vmd"
    rc, _, err = run(capsys, "dance", clip, "-o", a, "--seed", 5)
    assert rc == 0, err
    assert "BPM" in err and "bars" in err
    rc, _, _ = run(capsys, "-q", "dance", clip, "-o", b, "--seed", 5)
    assert rc == 0
    assert a.read_bytes() == b.read_bytes()
    m = load_motion(a)
    assert abs(m.duration - 20.0) < 0.1
    vmd = read_vmd(a)
    assert vmd.model_name == "gpchoreo"
    assert {"センター", "左足ＩＫ", "右足ＩＫ", "上半身", "頭", "左腕", "右手首"} <= set(vmd.bone_names)


def test_every_line_dance_writes_to_stderr_fits_120_characters(capsys, clip, tmp_path):
    """The summary, the repeats, the doubt warning (two lines) and the short-grid warning, on a doubtful grid."""
    beats = tmp_path / ("a-long-beat-file-name-" * 4 + ".beats")
    beats.write_text("0.5\t1\n1.0\t2\n1.5\t3\n2.0\t4\n2.5\t1\n")     # one bar: "covers 1 bar(s)"
    out = tmp_path / "d.vmd"
    rc, _, err = run(capsys, "dance", clip, "-o", out, "--beats", beats)
    assert rc == 0, err
    assert "covers 1 bar(s)" in err
    rc2, _, err2 = run(capsys, "dance", clip, "-o", out, "--meter", 3)     # a 4/4 song forced to 3: doubtful bars
    assert rc2 == 0, err2
    for line in (err + err2).splitlines():
        assert len(line) <= 120, line


def test_dance_with_a_fixed_grid_pins_and_reduced_keys(capsys, clip, tmp_path):
    out = tmp_path / "r.vmd"
    rc, _, err = run(capsys, "dance", clip, "-o", out, "--bpm", 96, "--offset", 0.5, "--pin", "2=1,3=1",
                     "--keys", "reduced", "--zip", 0.5, "--model-name", "ミク")
    assert rc == 0, err
    vmd = read_vmd(out)
    assert vmd.model_name == "ミク"
    n_dense = load_motion(out).n_frames * len(vmd.bone_names)
    assert len(vmd.bone_keys) < 0.5 * n_dense


def test_train_then_info_then_dance(capsys, data_dir, tmp_path, clip):
    style = tmp_path / "mine.npz"
    rc, _, err = run(capsys, "train", data_dir / "dances/galaxias/galaxias_miku_v2.vmd",
                     data_dir / "dances/magic_of_xyz/magic_of_xyz.vmd", data_dir / "non_dance/Realistic Standing.vmd",
                     "-o", style)
    assert rc == 0, err
    assert "dances used: 2, left out: 1" in err and "Realistic Standing" in err
    rc, out, _ = run(capsys, "info", style)
    assert rc == 0 and "clusters:" in out and "galaxias" in out
    rc, _, err = run(capsys, "dance", clip, "--style", style, "-o", tmp_path / "d.vmd")
    assert rc == 0, err


def test_train_mirror_then_dance_every_render(capsys, data_dir, tmp_path, clip):
    style = tmp_path / "mirrored.npz"
    rc, _, err = run(capsys, "-q", "train", data_dir / "dances/galaxias/galaxias_miku_v2.vmd", "-o", style, "--mirror")
    assert rc == 0, err
    rc, out, _ = run(capsys, "info", style)
    assert rc == 0 and "mirror images" in out
    for render in ("members", "sharp", "centroid"):
        rc, _, err = run(capsys, "-q", "dance", clip, "--style", style, "--render", render, "-o", tmp_path / f"{render}.vmd")
        assert rc == 0, err
    a = load_motion(tmp_path / "members.vmd").quaternions
    b = load_motion(tmp_path / "sharp.vmd").quaternions
    assert np.abs(a - b).max() > 0.05


@pytest.mark.parametrize("case", ["short", "silence", "bad_style", "pin_past_end", "no_folder", "overwrite"])
def test_bad_input_is_one_line_exit_2_and_no_output(capsys, tmp_path, clip, case):
    out = tmp_path / "out.vmd"
    song = clip
    extra = []
    if case == "short":
        song = tmp_path / "short.wav"
        sf.write(song, np.random.default_rng(0).normal(0, 0.1, 22050), 22050)
    elif case == "silence":
        song = tmp_path / "silence.wav"
        sf.write(song, np.zeros(22050 * 10), 22050)
    elif case == "bad_style":
        bad = tmp_path / "style.npz"
        bad.write_bytes(b"PK\x03\x04 not really a zip")
        extra = ["--style", bad]
    elif case == "pin_past_end":
        extra = ["--pin", "500=1"]
    elif case == "no_folder":
        out = tmp_path / "missing" / "out.vmd"
    elif case == "overwrite":
        out = clip
    before = clip.read_bytes()
    rc, _, err = run(capsys, "dance", song, "-o", out, *extra)
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and err.startswith("gpchoreo: error:")
    assert "Traceback" not in err
    if case != "overwrite":
        assert not out.exists()
    assert clip.read_bytes() == before
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_train_reports_a_corrupt_motion_and_trains_on_the_rest(capsys, data_dir, tmp_path):
    good = data_dir / "dances/galaxias/galaxias_miku_v2.vmd"
    corrupt = tmp_path / "corrupt.vmd"
    corrupt.write_bytes(good.read_bytes()[:5000])
    style = tmp_path / "s.npz"
    rc, _, err = run(capsys, "train", good, data_dir / "dances/magic_of_xyz/magic_of_xyz.vmd", corrupt, "-o", style)
    assert rc == 0, err
    assert "left out  " in err and "corrupt.vmd" in err and "dances used: 2" in err
    assert style.is_file()


def test_train_with_nothing_usable_fails_cleanly(capsys, data_dir, tmp_path):
    style = tmp_path / "s.npz"
    rc, _, err = run(capsys, "train", data_dir / "non_dance/Realistic Standing.vmd", "-o", style)
    assert rc == 2 and "no dance with a usable beat grid" in err and len(err.strip().splitlines()) == 1
    assert not style.exists()
    empty = tmp_path / "empty"
    empty.mkdir()
    rc, _, err = run(capsys, "train", empty, "-o", style)
    assert rc == 2 and "no .vmd" in err and not style.exists()
