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
