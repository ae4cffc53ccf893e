"""Every kind of output path: links, standard output, devices, FIFOs, sockets, terminals, full and read-only
disks, names at and over the filesystem's limit. Nothing is renamed over a link or into /dev; a failed write
is one line, exit 2, the earlier file intact and no temporary file left."""

import errno
import os
import pty
import shutil
import socket
import stat
import subprocess
import sys
import threading

import pytest

from gpchoreo.cli import main
from gpchoreo import errors
from gpchoreo.io.atomic import atomic_write


@pytest.fixture(scope="module")
def song(click_song):
    return click_song


@pytest.fixture(scope="module")
def grid_text(song, tmp_path_factory):
    """The beats of ``song --bpm 120`` as written to a plain file."""
    out = tmp_path_factory.mktemp("ref") / "ref.beats"
    assert main(["-q", "beats", str(song), "--bpm", "120", "-o", str(out)]) == 0
    return out.read_text()


@pytest.fixture(scope="module")
def dance_bytes(song, tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "ref.vmd"
    assert main(["-q", "dance", str(song), "--bpm", "120", "--no-structure", "-o", str(out)]) == 0
    return out.read_bytes()


def gpchoreo(*argv, **kw) -> subprocess.CompletedProcess:
    """The console command in a child process (its own standard output and error)."""
    kw.setdefault("stderr", subprocess.PIPE)
    return subprocess.run([sys.executable, "-m", "gpchoreo", *map(str, argv)], timeout=300, **kw)


def _one_line_error(err: bytes | str) -> str:
    text = err.decode() if isinstance(err, bytes) else err
    lines = text.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("gpchoreo: error: ") and "Traceback" not in text, text
    return lines[0]


def _no_temporaries(folder) -> None:
    left = [p.name for p in folder.iterdir() if p.name.startswith(".")]
    assert not left, f"temporary files left: {left}"


# ------------------------------------------------------------------ links and our own descriptors
def test_a_link_to_proc_self_fd_1_writes_into_the_redirected_file(song, grid_text, tmp_path):
    """`ln -s /proc/self/fd/1 out; gpchoreo beats ... -o out > saved.txt`: the file gets the beats."""
    (tmp_path / "out").symlink_to("/proc/self/fd/1")
    with open(tmp_path / "saved.txt", "wb") as saved:
        r = gpchoreo("-q", "beats", song, "--bpm", 120, "-o", tmp_path / "out", stdout=saved)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "out").is_symlink() and os.readlink(tmp_path / "out") == "/proc/self/fd/1"
    assert (tmp_path / "saved.txt").read_text() == grid_text   # the beats, and the summary went to stderr
    assert b"tempo 120.0 BPM" in r.stderr


@pytest.mark.parametrize("device, fd", [("/dev/stdout", 1), ("/dev/stderr", 2)])
def test_dev_stdout_and_stderr_stay_links_and_the_redirected_file_gets_the_data(song, grid_text, tmp_path,
                                                                                 device, fd):
    if not os.path.islink(device):
        pytest.skip(f"{device} is not a link here")
    before = os.readlink(device)
    with open(tmp_path / "saved.txt", "wb") as saved:
        streams = {"stdout": saved} if fd == 1 else {"stderr": saved, "stdout": subprocess.DEVNULL}
        r = gpchoreo("-q", "beats", song, "--bpm", 120, "-o", device, **streams)
    assert r.returncode == 0
    assert os.path.islink(device) and os.readlink(device) == before
    assert (tmp_path / "saved.txt").read_text().startswith(grid_text)


def test_proc_self_fd_n_appends_at_the_descriptors_offset(song, grid_text, tmp_path):
    """A descriptor opened for appending: the beats follow what the file held; the file is not truncated or replaced."""
    target = tmp_path / "log.txt"
    target.write_text("earlier line\n")
    inode = target.stat().st_ino
    fd = os.open(target, os.O_WRONLY | os.O_APPEND)
    try:
        r = gpchoreo("-q", "beats", song, "--bpm", 120, "-o", f"/proc/self/fd/{fd}", pass_fds=(fd,),
                     stdout=subprocess.DEVNULL)
    finally:
        os.close(fd)
    assert r.returncode == 0, r.stderr
    assert target.read_text() == "earlier line\n" + grid_text and target.stat().st_ino == inode


def test_a_link_to_a_file_writes_the_file_atomically_and_stays_a_link(song, grid_text, tmp_path):
    real = tmp_path / "real.beats"
    real.write_text("stale\n")
    real.chmod(0o640)
    inode = real.stat().st_ino
    (tmp_path / "via.beats").symlink_to("real.beats")
    (tmp_path / "via2.beats").symlink_to(tmp_path / "via.beats")          # a chain of two links
    assert main(["-q", "beats", str(song), "--bpm", "120", "-o", str(tmp_path / "via2.beats")]) == 0
    assert (tmp_path / "via.beats").is_symlink() and (tmp_path / "via2.beats").is_symlink()
    assert real.read_text() == grid_text
    assert real.stat().st_ino != inode            # renamed onto the target: readers never see half a file
    assert stat.S_IMODE(real.stat().st_mode) == 0o640
    _no_temporaries(tmp_path)


def test_a_dangling_link_creates_its_target(song, grid_text, tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "new.beats").symlink_to("sub/made.beats")
    assert main(["-q", "beats", str(song), "--bpm", "120", "-o", str(tmp_path / "new.beats")]) == 0
    assert (tmp_path / "new.beats").is_symlink() and (tmp_path / "sub/made.beats").read_text() == grid_text


def test_nothing_new_is_created_in_dev(song, tmp_path, capsys):
    (tmp_path / "l.vmd").symlink_to("/dev/gpchoreo-test-nothing-here.vmd")
    for out in ("/dev/gpchoreo-test-nothing-here.vmd", str(tmp_path / "l.vmd")):
        assert main(["-q", "dance", str(song), "--bpm", "120", "-o", out]) == 2
        assert "cannot write in output folder /dev" in _one_line_error(capsys.readouterr().err)
    assert not os.path.lexists("/dev/gpchoreo-test-nothing-here.vmd")


# ------------------------------------------------------------------ standard output: -o -
def test_dash_is_standard_output_for_beats_and_dance(song, grid_text, dance_bytes, tmp_path, capfdbinary,
                                                     monkeypatch):
    """Standard output is a file here (pytest's capture): `-o -` writes there, the summary to stderr."""
    monkeypatch.chdir(tmp_path)
    assert main(["beats", str(song), "--bpm", "120", "-o", "-"]) == 0
    out, err = capfdbinary.readouterr()
    assert out.decode() == grid_text and b"tempo 120.0 BPM" in err and not (tmp_path / "-").exists()
    assert main(["-q", "dance", str(song), "--bpm", "120", "--no-structure", "-o", "-"]) == 0
    assert capfdbinary.readouterr().out == dance_bytes


def test_dash_for_evaluate_puts_the_dance_on_stdout_and_the_table_on_stderr(song, capfdbinary):
    assert main(["-q", "evaluate", "--system", "paper", "--audio", str(song), "--bpm", "120", "-o", "-",
                 "--json"]) == 0
    out, err = capfdbinary.readouterr()
    assert out[:25] == b"Vocaloid Motion Data 0002" and b'"metrics"' in err


def test_binary_output_to_a_terminal_is_refused_text_is_written(song, grid_text, capsys):
    leader, follower = pty.openpty()
    try:
        name = os.ttyname(follower)
        assert main(["-q", "dance", str(song), "--bpm", "120", "-o", name]) == 2
        assert "binary data to a terminal" in _one_line_error(capsys.readouterr().err)
        r = gpchoreo("-q", "dance", song, "--bpm", 120, "-o", "-", stdout=follower)   # stdout is the terminal
        assert r.returncode == 2 and "binary data to a terminal" in _one_line_error(r.stderr)
        assert main(["-q", "beats", str(song), "--bpm", "120", "-o", name]) == 0
        got = os.read(leader, 1 << 16).decode().replace("\r\n", "\n")
        assert got == grid_text and stat.S_ISCHR(os.stat(name).st_mode)
    finally:
        os.close(leader)
        os.close(follower)


def test_a_unix_socket_is_written_through(song, grid_text, tmp_path):
    path = tmp_path / "s.sock"
    server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    server.bind(str(path))
    server.listen(1)
    got = []

    def serve():
        conn, _ = server.accept()
        with conn:
            chunks = iter(lambda: conn.recv(1 << 16), b"")
            got.append(b"".join(chunks))

    reader = threading.Thread(target=serve, daemon=True)
    reader.start()
    try:
        assert main(["-q", "beats", str(song), "--bpm", "120", "-o", str(path)]) == 0
        reader.join(timeout=30)
    finally:
        server.close()
    assert got and got[0].decode() == grid_text and stat.S_ISSOCK(os.lstat(path).st_mode)


# ------------------------------------------------------------------ failed writes
def test_dev_full_is_one_line_exit_2(song, capsys):
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    for argv in (["beats", str(song), "--bpm", "120", "-o", "/dev/full"],
                 ["dance", str(song), "--bpm", "120", "-o", "/dev/full"]):
        assert main(["-q", *argv]) == 2
        assert "/dev/full: cannot write it: No space left on device" in _one_line_error(capsys.readouterr().err)
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


def _in_own_mount(tmp_path, script: str) -> subprocess.CompletedProcess:
    """Run ``script`` (sh) in a private mount namespace (the mounts vanish with it); skip without rights."""
    if shutil.which("unshare") is None:
        pytest.skip("no unshare")
    probe = subprocess.run(["unshare", "-m", "true"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip("cannot make a mount namespace here (not root)")
    return subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True, timeout=300,
                          env={**os.environ, "PY": sys.executable}, cwd=tmp_path)


@pytest.mark.parametrize("case", ["disk full", "read-only"])
def test_a_full_or_read_only_filesystem_keeps_the_earlier_file(song, tmp_path, case):
    """A real 64 kB filesystem, filled up (or read-only): one line, exit 2, the earlier grid as it was, no
    temporary file; `ls -a` of the folder is printed at the end."""
    then = "mount -o remount,ro disk" if case == "read-only" else \
        "cat /dev/zero > disk/filler 2>/dev/null; true"   # every block taken: the 220-byte grid does not fit
    script = (f"mkdir -p disk && mount -t tmpfs -o size=64k tmpfs disk && printf earlier > disk/g.beats && "
              f"{then} && \"$PY\" -m gpchoreo -q beats '{song}' --bpm 120 -o disk/g.beats; echo \"rc=$?\"; "
              f"cat disk/g.beats; echo; ls -a disk")
    r = _in_own_mount(tmp_path, script)
    out = r.stdout.decode().splitlines()
    assert out[0] == "rc=2", (out, r.stderr)
    why = "No space left on device" if case == "disk full" else "Read-only file system"
    assert why in _one_line_error(r.stderr) and "g.beats" in r.stderr.decode()
    assert out[1] == "earlier"
    assert sorted(out[2:]) == [".", "..", "filler", "g.beats"] if case == "disk full" else [".", "..", "g.beats"]


def test_a_folder_without_write_permission_is_one_line(song, tmp_path):
    folder = tmp_path / "locked"
    folder.mkdir()
    folder.chmod(0o555)
    args = [sys.executable, "-m", "gpchoreo", "-q", "beats", str(song), "--bpm", "120", "-o",
            str(folder / "a.beats")]
    if os.geteuid() == 0:   # root writes anywhere: drop the capability that lets it
        if shutil.which("setpriv") is None:
            pytest.skip("no setpriv")
        caps = "-dac_override,-dac_read_search"
        args = ["setpriv", f"--bounding-set={caps}", f"--inh-caps={caps}", *args]
    r = subprocess.run(args, capture_output=True, timeout=120)
    assert r.returncode == 2 and "is not writable (Permission denied)" in _one_line_error(r.stderr)
    assert list(folder.iterdir()) == []


@pytest.mark.parametrize("code", [errno.EDQUOT, errno.ENOSPC, errno.EROFS, errno.EIO])
def test_a_write_that_fails_names_the_output_and_leaves_the_earlier_file(tmp_path, code):
    out = tmp_path / "d.vmd"
    out.write_bytes(b"earlier")
    with pytest.raises(errors.OutputError, match=f"d.vmd: cannot write it: {os.strerror(code)}"):
        with atomic_write(out) as f:
            f.write(b"half")
            raise OSError(code, os.strerror(code))   # what the kernel says when the quota is reached
    assert out.read_bytes() == b"earlier" and [p.name for p in tmp_path.iterdir()] == ["d.vmd"]


# ------------------------------------------------------------------ names at the filesystem's limit
LONG = "x" * 300


LONG_NAME_CASES = {
    "dance song": "dance {d}/{L}.wav -o {d}/a.vmd",
    "dance -o": "dance {song} -o {d}/{L}.vmd",
    "dance --style": "dance {song} --style {d}/{L}.npz -o {d}/a.vmd",
    "dance --preview": "dance {song} -o {d}/a.vmd --preview {d}/{L}.png",
    "face song": "face {d}/{L}.wav -o {d}/f.vmd",
    "face -o": "face {song} -o {d}/{L}.vmd",
    "beats input": "beats {d}/{L}.wav",
    "beats -o": "beats {song} --bpm 120 -o {d}/{L}.beats",
    "beats --plot": "beats {song} --bpm 120 --plot {d}/{L}.png",
    "beats --beats": "beats {song} --beats {d}/{L}.beats",
    "info": "info {d}/{L}.vmd",
    "info --plot": "info {d}/s.npz --plot {d}/{L}.png",
    "train input": "train {d}/{L}.vmd -o {d}/s.npz",
    "train -o": "train {vmd} -o {d}/{L}.npz",
    "train --audio": "train {vmd} --audio {d}/{L}.wav -o {d}/s.npz",
    "preview input": "preview {d}/{L}.vmd -o {d}/a.png",
    "preview -o": "preview {vmd} -o {d}/{L}.png",
    "preview --model": "preview {vmd} --model {d}/{L}.pmx -o {d}/a.png",
    "view input": "view {d}/{L}.vmd --model {pmd} --no-open",
    "view --export": "view {vmd} --model {pmd} --export {d}/{L}",
    "evaluate dance": "evaluate {d}/{L}.vmd --audio {song}",
    "evaluate --audio": "evaluate {vmd} --audio {d}/{L}.wav",
    "evaluate -o": "evaluate --system paper --audio {song} -o {d}/{L}.vmd",
    "evaluate --corpus": "evaluate {vmd} --audio {song} --corpus {d}/{L}.toml --reference",
    "evaluate --ref": "evaluate {vmd} --audio {song} --ref {d}/{L}.vmd",
}


@pytest.mark.parametrize("case", list(LONG_NAME_CASES))
def test_a_name_over_255_bytes_is_one_line_for_every_input_and_output(song, data_dir, tmp_path, capsys, case):
    argv = LONG_NAME_CASES[case].format(d=tmp_path, L=LONG, song=song, pmd=data_dir / "models/miku_v2/miku_v2.pmd",
                                        vmd=data_dir / "dances/dance_loops/02_dance_loop.vmd").split()
    assert main(["-q", *argv]) == 2
    assert "file name too long" in _one_line_error(capsys.readouterr().err)
    assert list(tmp_path.iterdir()) == []


def test_a_legal_251_byte_name_can_be_written(song, tmp_path):
    """The temporary and probe names stay short whatever the output's name."""
    stem = "y" * 247
    assert main(["-q", "beats", str(song), "--bpm", "120", "-o", str(tmp_path / f"{stem}.txt"),
                 "--plot", str(tmp_path / f"{stem}.png")]) == 0
    assert main(["-q", "beats", str(song), "--bpm", "120", "-o", str(tmp_path / ("z" * 249 + ".beats"))]) == 0
    assert main(["-q", "beats", str(song), "--bpm", "120", "-o", str(tmp_path / ("é" * 124 + "z.beats"))]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    # 124 two-byte characters + z.beats is 255 bytes too
    assert sorted(len(os.fsencode(n)) for n in names) == [251, 251, 255, 255], names


# ------------------------------------------------------------------ two outputs, one path
@pytest.mark.parametrize("argv", ["beats {song} --bpm 120 -o {d}/p.png --plot {d}/p.png",
                                  "beats {song} --bpm 120 -o {d}/l.png --plot {d}/p.png",
                                  "dance {song} --bpm 120 -o {d}/p.vmd --preview {d}/l.vmd"])
def test_two_outputs_of_one_command_never_share_a_path(song, tmp_path, capsys, argv):
    (tmp_path / "l.png").symlink_to("p.png")
    (tmp_path / "l.vmd").symlink_to("p.vmd")
    assert main(["-q", *argv.format(song=song, d=tmp_path).split()]) == 2
    assert "name the same file" in _one_line_error(capsys.readouterr().err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["l.png", "l.vmd"]


def test_every_file_argument_has_its_name_checked():
    """A new text option must be named a file (cli.PATH_ARGUMENTS: its length is checked before any work)
    or listed here as text."""
    import argparse

    from gpchoreo.cli import PATH_ARGUMENTS, build_parser

    text_options = {"leave_out", "model_name", "pin", "size", "title", "views", "stage", "dask",   # an address
                    "downbeat_shift"}   # K@SECONDS
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    dests = {a.dest for p in sub.choices.values() for a in p._actions
             if isinstance(a, (argparse._StoreAction, argparse._AppendAction)) and a.type in (None, str)
             and not a.choices}
    assert dests - text_options <= set(PATH_ARGUMENTS), sorted(dests - text_options - set(PATH_ARGUMENTS))
