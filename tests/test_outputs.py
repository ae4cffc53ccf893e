"""No input is ever overwritten (by path, symlink or hard link), special files are streamed into, modes kept."""

import os
import shutil
import stat
import threading
from pathlib import Path

import numpy as np
import pytest
import soundfile as sf

from gpchoreo.cli import main


@pytest.fixture
def work(tmp_path, data_dir):
    """Copies of real inputs in tmp_path (so a wrongly written output would really destroy them)."""
    sr = 22050
    t = np.arange(sr * 12) / sr
    clicks = (np.sin(2 * np.pi * 880 * t) * (np.mod(t, 0.5) < 0.03)).astype(np.float32)  # 120 BPM
    sf.write(tmp_path / "song.wav", clicks, sr)
    shutil.copy(data_dir / "dances/dance_loops/02_dance_loop.vmd", tmp_path / "loop.vmd")
    shutil.copy(data_dir / "models/miku_v2/miku_v2.pmd", tmp_path / "model.pmd")
    shutil.copy(data_dir / "models/miku_v2/miku_v2.pmd", tmp_path / "model.png")  # read by signature
    beats = "".join(f"{0.5 * i:.3f}\t{i % 4 + 1}\n" for i in range(24))
    for name in ("b.vmd", "b.npz", "b.beats"):
        (tmp_path / name).write_text(beats)
    (tmp_path / "corpus.toml").write_text('[[dance]]\nid = "loop"\nmotions = ["loop.vmd"]\nbpm = 120\n')
    os.chdir(tmp_path)
    return tmp_path


# (argv, the input that is named as the output)
CASES = {
    "dance: --beats as -o": ("dance song.wav --beats b.vmd -o b.vmd", "b.vmd"),
    "dance: --preview-model as -o": ("dance song.wav --bpm 120 -o model.pmd.vmd --preview p.png "
                                     "--preview-model {link_to_out}", None),
    "dance: --style as -o": ("dance song.wav --bpm 120 --style b.vmd -o b.vmd", "b.vmd"),
    "train: --beats as -o": ("train loop.vmd --beats b.npz -o b.npz", "b.npz"),
    "train: a motion as -o (hard link)": ("train corpus.toml -o {hard_link_to_loop}", None),
    "evaluate: a corpus motion as -o": ("evaluate --system random-bars --corpus corpus.toml --audio song.wav "
                                        "--bpm 120 -o loop.vmd", "loop.vmd"),
    "evaluate: a corpus motion as -o (symlink)": ("evaluate --system random-bars --corpus corpus.toml "
                                                  "--audio song.wav --bpm 120 -o {symlink_to_loop}", None),
    "beats: --beats as -o": ("beats song.wav --beats b.beats -o b.beats", "b.beats"),
    "beats: the song as --plot": ("beats song.wav --plot song.wav", "song.wav"),
    "preview: the model as -o": ("preview loop.vmd --model model.png -o model.png", "model.png"),
    "info: the style as --plot": ("info b.npz --plot b.npz", "b.npz"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_an_input_named_as_the_output_is_refused(work, capsys, case):
    template, _ = CASES[case]
    (work / "lnk.vmd").symlink_to(work / "loop.vmd")
    os.link(work / "loop.vmd", work / "hard.npz")
    (work / "pm.vmd").symlink_to(work / "model.pmd.vmd")
    argv = template.format(link_to_out="pm.vmd", hard_link_to_loop="hard.npz", symlink_to_loop="lnk.vmd").split()
    if "model.pmd.vmd" in template:   # the preview model is (a link to) the dance's own output
        (work / "model.pmd.vmd").write_bytes((work / "loop.vmd").read_bytes())
    before = {p.name: p.read_bytes() for p in work.iterdir() if p.is_file()}
    rc = main(["-q", *argv])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.count("\n") == 0 and "refusing to overwrite an input" in err, err
    after = {p.name: p.read_bytes() for p in work.iterdir() if p.is_file()}
    assert after == before, "an input changed, or a file was added"


def _read_fifo(path: Path, into: list):
    with open(path, "rb") as f:
        into.append(f.read())


def test_a_fifo_output_is_streamed_into_and_stays_a_fifo(work):
    os.mkfifo(work / "pipe.vmd")
    got = []
    reader = threading.Thread(target=_read_fifo, args=(work / "pipe.vmd", got))
    reader.start()
    assert main(["-q", "dance", "song.wav", "--bpm", "120", "--no-structure", "-o", "pipe.vmd"]) == 0
    reader.join(timeout=30)
    assert stat.S_ISFIFO(os.stat(work / "pipe.vmd").st_mode)
    assert main(["-q", "dance", "song.wav", "--bpm", "120", "--no-structure", "-o", "file.vmd"]) == 0
    assert got and got[0] == (work / "file.vmd").read_bytes()
    assert not [p for p in work.iterdir() if p.name.startswith(".")], "a temporary file was left"


def test_a_device_output_is_written_to_not_replaced(work):
    if not os.path.exists("/dev/null"):
        pytest.skip("no /dev/null")
    assert main(["-q", "beats", "song.wav", "-o", "/dev/null"]) == 0
    assert main(["-q", "dance", "song.wav", "--bpm", "120", "--no-structure", "-o", "/dev/null"]) == 0
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_replacing_an_output_keeps_its_mode(work):
    out = work / "g.beats"
    out.write_text("old\n")
    out.chmod(0o640)
    assert main(["-q", "beats", "song.wav", "--bpm", "120", "-o", str(out)]) == 0
    assert stat.S_IMODE(out.stat().st_mode) == 0o640 and out.read_text() != "old\n"
