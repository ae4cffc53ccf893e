"""Fuzzing every subcommand's option values and output paths: plain names, links to files and to
/proc/self/fd/1, ``-``, /dev/null, /dev/full, a FIFO with a reader, new names in /dev, folders, names over 255 bytes, legal
251-byte names, control characters and bytes that are not UTF-8. Whatever is drawn: exit code 0 or 2, never
a traceback, one line when refused, links stay links, devices stay devices, no temporary file left."""

import contextlib
import os
import shutil
import stat
import threading

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from gpchoreo.cli import main

_TEXT = st.text(alphabet=st.characters(codec="utf-8", exclude_categories=["Cs"]), max_size=12) | \
    st.sampled_from(["a\nb", "\x01", "\x1b[2J", "\t", "é", "-", "", " "])
_NUMBER = (st.integers(-10 ** 12, 10 ** 12) | st.floats(allow_nan=True, allow_infinity=True)
           | st.sampled_from([0, 1, 4, 120, -1, 1e-9, 1e308]))
_PATH_KINDS = ["plain", "link to a file", "dangling link", "link to stdout", "-", "/dev/null", "/dev/full", "fifo",
               "new in /dev", "folder", "too long", "251 bytes", "control characters", "not utf-8"]

#: argv of each subcommand ({song}, {loop}, {galaxias}, {model}, {style} filled in), its outputs (option,
#: suffix) and the options whose values are drawn.
COMMANDS = {
    "beats": ("beats {song} --bpm 120", [("-o", ".beats"), ("--plot", ".png")],
              {"--meter": _NUMBER, "--offset": _NUMBER, "--downbeat-shift": _NUMBER, "--bpm-hint": _NUMBER}),
    "dance": ("dance {song} --bpm 128 --no-structure", [("-o", ".vmd")],
              {"--seed": _NUMBER, "--variety": _NUMBER, "--model-name": _TEXT, "--zip": _NUMBER,
               "--audio-start-frame": _NUMBER, "--keys": st.sampled_from(["full", "reduced", "x"])}),
    "face": ("face {song} --bpm 120", [("-o", ".vmd")],
             {"--seed": _NUMBER, "--model-name": _TEXT, "--audio-start-frame": _NUMBER,
              "--face": st.sampled_from(["eyes", "full", "x"])}),
    "info": ("info {style}", [("--plot", ".png")], {}),
    "train": ("train {galaxias} --max-clusters 2", [("-o", ".npz")],
              {"--seed": _NUMBER, "--meter": _NUMBER, "--offset": _NUMBER, "--audio-start-frame": _NUMBER}),
    "preview": ("preview {loop} --frames 2 --size 160x90", [("-o", ".png")],
                {"--fps": _NUMBER, "--start": _NUMBER, "--end": _NUMBER, "--title": _TEXT,
                 "--audio-start-frame": _NUMBER}),
    "view": ("view {loop} --model {model} --no-open", [("--export", "")],
             {"--audio-start-frame": _NUMBER, "--bpm": _NUMBER}),
    "evaluate": ("evaluate --system paper --audio {song} --bpm 120", [("-o", ".vmd")],
                 {"--seed": _NUMBER, "--audio-start-frame": _NUMBER, "--json": st.just(None)}),
}


@pytest.fixture(scope="module")
def inputs(click_song, data_dir, tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz_inputs")
    shutil.copy(data_dir / "dances/dance_loops/02_dance_loop.vmd", d / "loop.vmd")
    return {"song": click_song, "loop": d / "loop.vmd", "model": data_dir / "models/miku_v2/miku_v2.pmd",
            "galaxias": data_dir / "dances/galaxias/galaxias_miku_v2.vmd",
            "style": __import__("gpchoreo.learn.style", fromlist=["x"]).default_style_path()}


def _fifo_with_reader(path) -> None:
    """A FIFO at ``path`` and a thread that reads it to the end (once a writer opens it)."""
    os.mkfifo(path)

    def drain():
        with open(path, "rb") as f:
            f.read()

    threading.Thread(target=drain, daemon=True).start()


def _release(path) -> None:
    """Let the reader of a FIFO nobody wrote to finish: open and close its writing end."""
    with contextlib.suppress(OSError):   # ENXIO: the reader is gone already
        os.close(os.open(path, os.O_WRONLY | os.O_NONBLOCK))


def _output(kind: str, folder, suffix: str) -> str:
    """An output path of ``kind`` in ``folder`` (links and FIFOs made there)."""
    if kind in ("-", "/dev/null", "/dev/full"):
        return kind
    if kind == "fifo":
        path = folder / f"pipe{suffix}"
        _fifo_with_reader(path)
        return str(path)
    if kind == "new in /dev":
        return f"/dev/gpchoreo-fuzz{suffix}"
    names = {"plain": "out", "too long": "x" * 256, "251 bytes": "y" * (251 - len(suffix)),
             "control characters": "a\nb\x01", "not utf-8": os.fsdecode(b"caf\xff"), "folder": "dir"}
    if kind in names:
        path = folder / (names[kind] + ("" if kind == "folder" else suffix))
        if kind == "folder":
            path.mkdir()
        return str(path)
    link = folder / f"link{suffix}"
    target = {"link to a file": "real" + suffix, "dangling link": "missing" + suffix,
              "link to stdout": "/proc/self/fd/1"}[kind]
    if kind == "link to a file":
        (folder / target).write_bytes(b"earlier")
    link.symlink_to(target)
    return str(link)


def _value(v) -> str:
    return repr(v) if isinstance(v, float) else str(v)


@pytest.mark.parametrize("command", list(COMMANDS))
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_any_option_values_and_output_paths(inputs, tmp_path_factory, capsys, command, data):
    template, outputs, options = COMMANDS[command]
    folder = tmp_path_factory.mktemp("out")
    argv = template.format(**inputs).split()
    links = {}
    for i, (option, suffix) in enumerate(outputs):
        if i and not data.draw(st.booleans(), label=f"with {option}"):
            continue
        kind = data.draw(st.sampled_from(_PATH_KINDS), label=f"{option} kind")
        sub = folder / str(i)
        sub.mkdir()
        path = _output(kind, sub, suffix)
        argv += [option, path]
        if os.path.islink(path):
            links[path] = os.readlink(path)
    chosen = data.draw(st.lists(st.sampled_from(sorted(options)), max_size=3, unique=True), label="options") \
        if options else []
    for name in chosen:
        value = data.draw(options[name], label=name)
        argv += [name] if value is None else [f"{name}={_value(value)}"]
    cwd = os.getcwd()
    os.chdir(folder)                # where a wrongly taken `-` would land
    try:
        rc = main(["-q", *argv])
    except SystemExit as exc:       # argparse: a value of the wrong type
        rc = exc.code
    finally:
        os.chdir(cwd)
    err = capsys.readouterr().err
    event(f"exit {rc}")             # --hypothesis-show-statistics: how many runs did the work
    assert rc in (0, 2), (argv, err)
    assert "Traceback" not in err, err
    if rc == 2:
        assert err.strip().count("\n") == 0 and "error" in err, (argv, err)
    for link, target in links.items():
        assert os.readlink(link) == target, f"{link} was replaced"
    for dev in ("/dev/null", "/dev/full"):
        assert stat.S_ISCHR(os.stat(dev).st_mode)
    for fifo in folder.rglob("pipe*"):
        assert stat.S_ISFIFO(os.lstat(fifo).st_mode), f"{fifo} was replaced"
        _release(fifo)
    assert not [n for n in os.listdir("/dev") if n.startswith("gpchoreo-fuzz")], "a file was made in /dev"
    assert not os.path.lexists(folder / "-"), "`-` was taken for a file name"
    left = [p for p in folder.rglob(".*")]
    assert not left, f"temporary files left: {left}"
