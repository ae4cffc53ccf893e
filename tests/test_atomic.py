import os
import stat

import pytest

from gpchoreo.io.atomic import atomic_path, atomic_write, check_output_path
from gpchoreo.errors import ParameterError


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    out = tmp_path / "x.bin"
    with pytest.raises(RuntimeError):
        with atomic_write(out) as f:
            f.write(b"half")
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_atomic_write_has_normal_permissions(tmp_path):
    out = tmp_path / "x.bin"
    with atomic_write(out) as f:
        f.write(b"data")
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(out.stat().st_mode) == 0o666 & ~mask
    assert out.read_bytes() == b"data"
    with atomic_path(tmp_path / "y.png") as tmp:
        assert tmp.suffix == ".png"
        tmp.write_bytes(b"p")
    assert (tmp_path / "y.png").read_bytes() == b"p"


def test_refuses_inputs_directories_and_missing_folders(tmp_path):
    src = tmp_path / "song.mp3"
    src.write_bytes(b"x")
    with pytest.raises(ParameterError, match="overwrite an input"):
        check_output_path(src, [src])
    with pytest.raises(ParameterError, match="directory"):
        check_output_path(tmp_path, [])
    with pytest.raises(ParameterError, match="does not exist"):
        check_output_path(tmp_path / "nope" / "a.vmd", [])
    assert src.read_bytes() == b"x"


def test_an_error_that_is_not_the_outputs_keeps_its_own_message(tmp_path):
    """Only a failed write of the output becomes "cannot write OUTPUT": a program that will not start inside
    the block (an encoder writing the temporary file) is still that error, naming the program."""
    import errno
    import subprocess

    from gpchoreo.errors import OutputError

    missing = str(tmp_path / "no-such-ffmpeg")
    out = tmp_path / "d.mp4"
    out.write_bytes(b"earlier")
    for writer in (atomic_write, atomic_path):
        with pytest.raises(FileNotFoundError) as info:
            with writer(out):
                subprocess.run([missing, "-y", "x.mp4"])
        assert info.value.filename == missing
        assert out.read_bytes() == b"earlier" and [p.name for p in tmp_path.iterdir()] == ["d.mp4"]
    # ... while an error naming the temporary file (a library opening it) is the output's
    with pytest.raises(OutputError, match="d.mp4: cannot write it: Permission denied"):
        with atomic_path(out) as tmp:
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), os.fspath(tmp))
    assert out.read_bytes() == b"earlier" and [p.name for p in tmp_path.iterdir()] == ["d.mp4"]


def test_a_preview_whose_ffmpeg_will_not_start_says_so(tmp_path, monkeypatch, capsys, data_dir):
    from gpchoreo.cli import main

    missing = str(tmp_path / "no-such-ffmpeg")
    monkeypatch.setenv("IMAGEIO_FFMPEG_EXE", missing)   # imageio-ffmpeg takes it as given
    walk = str(data_dir / "non_dance" / "walk.vmd")
    assert main(["-q", "preview", walk, "-o", str(tmp_path / "walk.mp4"), "--end", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"gpchoreo: error: {missing}: No such file or directory"], err
    assert [p.name for p in tmp_path.iterdir()] == []
