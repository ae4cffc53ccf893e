"""The web viewer's file table, server and export, and the CLI around them (no browser needed here;
tests/test_viewer_browser.py runs the page in Chromium)."""

from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from conftest import PMX, REPO
from gpchoreo.cli import main
from gpchoreo.io.model import read_texture_paths
from gpchoreo.music.beatgrid import BeatGrid, read_grid
from gpchoreo.show.viewer import (ViewerPage, beats_for_page, export, model_textures, page_files,
                                  start_server)
from test_pmx import _text, build_pmx

SONG = PMX.parents[2] / "songs" / "wavefile_short.mp3"
REAL_DANCE = PMX.parents[2] / "dances" / "wavefile" / "wavefile_lat.vmd"


def _get(url, headers=None):
    req = urllib.request.Request(url, headers=headers or {})
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status, r.read(), dict(r.headers)
    except urllib.error.HTTPError as e:
        return e.code, b"", {}


def test_texture_paths_of_the_real_model():
    names = read_texture_paths(PMX)
    assert len(names) == 12 and "体.png" in names and "s1.bmp" in names
    found, missing = model_textures(PMX)
    assert missing == []
    assert set(found) == set(names)
    assert all(p.parent == PMX.resolve().parent for p in found.values())


def _hostile_model(tmp_path) -> Path:
    """A PMX whose texture table tries to climb out of its folder."""
    folder = tmp_path / "model"
    (folder / "sub").mkdir(parents=True)
    (folder / "sub" / "tex.png").write_bytes(b"png")
    (tmp_path / "secret.png").write_bytes(b"secret")
    os.symlink(tmp_path / "secret.png", folder / "link.png")
    names = ["../secret.png", "/etc/passwd", "C:\\secret.png", "sub\\Tex.PNG", "link.png", "gone.png",
             "sub/../../secret.png"]
    table = struct.pack("<i", len(names)) + b"".join(_text(n) for n in names)
    data = build_pmx().replace(struct.pack("<i", 1) + _text("tex.png"), table)
    model = folder / "m.pmx"
    model.write_bytes(data)
    return model


def test_texture_paths_cannot_leave_the_model_folder(tmp_path):
    model = _hostile_model(tmp_path)
    found, missing = model_textures(model)
    # Only the case-insensitive match inside the folder is served.
    assert found == {"sub/Tex.PNG": (model.parent / "sub" / "tex.png").resolve()}
    assert set(missing) == {"../secret.png", "/etc/passwd", "C:\\secret.png", "link.png", "gone.png",
                            "sub/../../secret.png"}
    vmd = tmp_path / "d.vmd"
    vmd.write_bytes(REAL_DANCE.read_bytes())
    table = page_files(ViewerPage(motion=vmd, model=model))
    folder = model.parent.resolve()
    for rel, path in table.items():
        if rel.startswith("files/model/"):
            assert path.is_relative_to(folder), rel
    assert not any(p.name == "secret.png" for p in table.values())


def test_server_serves_only_its_table(tmp_path):
    page = ViewerPage(motion=REAL_DANCE, model=PMX, audio=SONG, audio_start_frame=160,
                      beats=beats_for_page(BeatGrid.from_bpm(120, 0.5, 4, 10.0), 160))
    server, url = start_server(page)
    try:
        base = url.rsplit("/", 1)[0] + "/"
        status, body, _ = _get(url)
        assert status == 200 and b"importmap" in body
        status, body, _ = _get(base + "config.json")
        cfg = json.loads(body)
        assert cfg["model"] == "files/model/tsumi_miku_v4.pmx" and cfg["audioStartFrame"] == 160
        assert cfg["motion"] == "files/wavefile_lat.vmd" and cfg["audio"] == "files/wavefile_short.mp3"
        status, body, _ = _get(base + urllib.request.quote("files/model/体.png"))
        assert status == 200 and body == (PMX.parent / "体.png").read_bytes()
        status, body, headers = _get(base + "vendor/three/examples/jsm/libs/ammo.wasm.wasm")
        assert status == 200 and headers["Content-Type"] == "application/wasm"
        # Files beside the model that the model does not name, other folders, other tokens: nothing.
        for bad in ("files/model/README.txt", "files/model/../../corpus.toml",
                    "files/model/%2e%2e/%2e%2e/corpus.toml", "../index.html", "files/../../viewer.py"):
            assert _get(base + bad)[0] == 404, bad
        wrong = url.replace(url.split("/")[3], "x" * 24)
        assert _get(wrong)[0] == 404
        # The song in byte ranges (the browser seeks with them).
        song = SONG.read_bytes()
        status, body, headers = _get(base + "files/wavefile_short.mp3", {"Range": "bytes=100-199"})
        assert status == 206 and body == song[100:200]
        assert headers["Content-Range"] == f"bytes 100-199/{len(song)}"
        status, body, _ = _get(base + "files/wavefile_short.mp3", {"Range": "bytes=-10"})
        assert status == 206 and body == song[-10:]
    finally:
        server.shutdown()
        server.server_close()


def test_beats_for_page_counts_bars_on_the_motion_timeline():
    grid = BeatGrid.from_bpm(120, 0.5, 3, 4.0)  # a waltz, beats every 0.5 s, first downbeat at 0.5 s
    rows = beats_for_page(grid, audio_start_frame=30)  # the song starts 1 s into the motion
    t = np.array([r[0] for r in rows])
    np.testing.assert_allclose(t[:5], [1.0, 1.5, 2.0, 2.5, 3.0])
    # The pickup beat at audio time 0 is beat 3 before bar 1.
    assert [r[1:] for r in rows[:5]] == [(0, 3, 3), (1, 1, 3), (1, 2, 3), (1, 3, 3), (2, 1, 3)]
    assert beats_for_page(None) == []


def test_export_copies_the_table_and_refuses_to_clobber(tmp_path):
    page = ViewerPage(motion=REAL_DANCE, model=PMX, audio=SONG)
    out = export(page, tmp_path / "exp")
    assert (out / "index.html").is_file() and (out / "viewer.js").is_file()
    assert (out / "vendor" / "three" / "build" / "three.core.min.js").is_file()
    assert (out / "vendor" / "NOTICE").is_file() and (out / "vendor" / "three" / "LICENSE").is_file()
    assert (out / "files" / "model" / "髪.png").read_bytes() == (PMX.parent / "髪.png").read_bytes()
    assert (out / "files" / "wavefile_lat.vmd").read_bytes() == REAL_DANCE.read_bytes()
    assert not (out / "files" / "model" / "README.txt").exists()
    cfg = json.loads((out / "config.json").read_text(encoding="utf-8"))
    assert (out / urllib.request.url2pathname(cfg["model"])).is_file()
    # Nothing beside the export but the export (no staging folder left behind).
    assert sorted(p.name for p in tmp_path.iterdir()) == ["exp"]
    from gpchoreo.errors import ParameterError

    with pytest.raises(ParameterError, match="not empty"):
        export(page, out)
    with pytest.raises(ParameterError, match="is a file"):
        export(page, REAL_DANCE)
    (tmp_path / "empty").mkdir()
    assert export(page, tmp_path / "empty") == (tmp_path / "empty").resolve()


def test_cli_view_bad_input(tmp_path, capsys):
    vmd = tmp_path / "d.vmd"
    vmd.write_bytes(REAL_DANCE.read_bytes())
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("x")
    cases = [
        (["view", str(vmd), "--model", str(tmp_path / "none.pmx")], "model not found"),
        (["view", str(vmd), "--model", str(vmd)], "not a PMX or PMD model"),
        (["view", str(tmp_path / "none.vmd"), "--model", str(PMX)], "motion not found"),
        (["view", str(vmd), "--model", str(PMX), "--export", str(tmp_path / "full")], "not empty"),
        (["view", str(vmd), "--model", str(PMX), "--export", str(vmd)], "is a file"),
        (["view", str(vmd), "--model", str(PMX), "--audio-start-frame", "-1"], "--audio-start-frame"),
        (["view", str(PMX), "--model", str(PMX), "--export", str(tmp_path / "e")], str(PMX)),
    ]
    for argv, message in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and message in err, (argv, err)
    assert not (tmp_path / "e").exists()
    assert sorted(p.name for p in (tmp_path / "full").iterdir()) == ["x"]


def test_cli_view_export(tmp_path, capsys):
    vmd = tmp_path / "d.vmd"
    vmd.write_bytes(REAL_DANCE.read_bytes())
    assert main(["view", str(vmd), "--model", str(PMX), "--bpm", "120", "--export", str(tmp_path / "e")]) == 0
    cfg = json.loads((tmp_path / "e" / "config.json").read_text(encoding="utf-8"))
    assert cfg["audio"] is None and len(cfg["beats"]) > 100  # a 120 BPM grid over the dance
    assert cfg["beats"][0][1:] == [1, 1, 4]


def test_cli_preview_look_model_bad_input(tmp_path, capsys):
    vmd = tmp_path / "d.vmd"
    vmd.write_bytes(REAL_DANCE.read_bytes())
    cases = [
        (["preview", str(vmd), "--look", "model", "-o", str(tmp_path / "a.mp4")], "needs --model"),
        (["preview", str(vmd), "--look", "model", "--model", str(PMX), "-o", str(tmp_path / "a.gif")],
         "writes .mp4 or .png"),
        (["preview", str(vmd), "--look", "model", "--model", str(PMX), "--browser", str(tmp_path / "nobrowser"),
          "-o", str(tmp_path / "a.mp4")], "--browser"),
        (["preview", str(vmd), "--browser", "chromium", "-o", str(tmp_path / "a.mp4")], "--look model"),
    ]
    for argv, message in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and message in err, (argv, err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.vmd"]


def test_preview_look_model_falls_back_to_the_stick_figure(tmp_path):
    """No browser on PATH: one warning line, and the stick-figure output."""
    vmd = tmp_path / "d.vmd"
    vmd.write_bytes(REAL_DANCE.read_bytes())
    env = dict(os.environ, PATH=str(tmp_path / "empty-path"))
    out = tmp_path / "sheet.png"
    res = subprocess.run([sys.executable, "-m", "gpchoreo", "preview", str(vmd), "--look", "model", "--model",
                          str(PMX), "--frames", "2", "--start", "10", "--end", "12", "-o", str(out)],
                         env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    warnings = [ln for ln in res.stderr.splitlines() if "warning" in ln]
    assert len(warnings) == 1 and "stick figure" in warnings[0]
    assert out.stat().st_size > 1000


def test_vendored_files_match_their_hashes():
    res = subprocess.run([sys.executable, str(REPO / "scripts" / "vendor_three.py"), "--check"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert "14 vendored files match" in res.stdout
    # Every script the page names through its import map or a tag exists.
    web = REPO / "src" / "gpchoreo" / "show" / "web"
    html = (web / "index.html").read_text(encoding="utf-8")
    imap = json.loads(html.split('<script type="importmap">')[1].split("</script>")[0])
    assert (web / imap["imports"]["three"]).is_file()
    for spec in ("loaders/MMDLoader.js", "animation/MMDAnimationHelper.js", "controls/OrbitControls.js",
                 "effects/OutlineEffect.js"):
        assert (web / (imap["imports"]["three/addons/"] + spec)).is_file()


def test_texture_paths_of_a_pmd_and_of_truncated_files(tmp_path):
    from conftest import PMD
    from gpchoreo.errors import InvalidFileError

    assert read_texture_paths(PMD) == ["eyeM2.bmp"]
    assert model_textures(PMD) == ({}, ["eyeM2.bmp"])  # the shared copy ships without it
    data = build_pmx()
    end = data.index(_text("tex.png")) + len(_text("tex.png"))
    p = tmp_path / "t.pmx"
    for n in range(1, len(data)):
        p.write_bytes(data[:n])
        if n < end:
            with pytest.raises(InvalidFileError):
                read_texture_paths(p)
        else:
            assert read_texture_paths(p) == ["tex.png"]


def test_dance_view_checks_the_model_before_dancing(tmp_path, capsys):
    out = tmp_path / "d.vmd"
    assert main(["dance", str(SONG), "-o", str(out), "--view", str(tmp_path / "none.pmx")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "none.pmx" in err
    assert not out.exists()


@pytest.mark.parametrize("command", ["view", "beats --view"])
def test_cli_view_serves_until_ctrl_c(tmp_path, command):
    import signal

    vmd = tmp_path / "d.vmd"
    vmd.write_bytes(REAL_DANCE.read_bytes())
    argv = (["view", str(vmd), "--model", str(PMX)] if command == "view" else
            ["-q", "beats", str(SONG), "--bpm", "120", "--view"])
    proc = subprocess.Popen([sys.executable, "-u", "-m", "gpchoreo", *argv, "--no-open"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        while command != "view" and line and not line.startswith("viewer at"):
            line = proc.stdout.readline()   # beats prints the grid first
        assert line.startswith("viewer at http://127.0.0.1:"), line
        url = line.split()[2]
        status, body, _ = _get(url)
        assert status == 200 and b"viewer.js" in body
        cfg = json.loads(_get(url.rsplit("/", 1)[0] + "/config.json")[1])
        if command == "view":
            assert cfg["motion"] == "files/d.vmd" and cfg["audio"] is None and cfg["beats"] == []
        else:
            assert cfg["motion"] is None and cfg["audio"] == "files/wavefile_short.mp3"
            assert len(cfg["grid"]) == len(cfg["beats"]) > 150 and cfg["grid"][1] == [0.5, 2]
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert "viewer stopped" in out and "Traceback" not in err
    with pytest.raises(urllib.error.URLError):  # the port is closed
        urllib.request.urlopen(url, timeout=5)


def test_cli_beats_view_export_has_the_song_its_grid_and_its_onsets(tmp_path):
    """`beats SONG --view --export`: no dance, no model; the grid as --beats gives it, K@SECONDS on top."""
    ref = PMX.parents[2] / "reference_beats" / "songs__wavefile_short.beats"
    assert main(["-q", "beats", str(SONG), "--beats", str(ref), "--downbeat-shift", "-1@40.2", "--view",
                 "--export", str(tmp_path / "site")]) == 0
    site = tmp_path / "site"
    cfg = json.loads((site / "config.json").read_text(encoding="utf-8"))
    assert cfg["model"] is None and cfg["motion"] is None and cfg["songName"] == "wavefile_short.mp3"
    want = read_grid(ref).shift_downbeat(-1, 40.2)
    got = np.array(cfg["grid"])
    np.testing.assert_array_equal(got[:, 0], want.times)  # full precision: the page writes write_grid's text
    np.testing.assert_array_equal(got[:, 1], want.beat_numbers)
    assert cfg["duration"] == pytest.approx(90.04, abs=0.05)
    onset = np.array(cfg["onset"]["values"])
    assert onset.size == pytest.approx(cfg["duration"] * cfg["onset"]["fps"], abs=2)
    assert 0 <= onset.min() and onset.max() <= 1 and onset.std() > 0.05
    assert sorted(p.name for p in (site / "files").iterdir()) == ["wavefile_short.mp3"]


def test_cli_view_takes_a_beat_file_and_bar_line_shifts(tmp_path):
    ref = PMX.parents[2] / "reference_beats" / "songs__wavefile_short.beats"
    vmd = tmp_path / "d.vmd"
    vmd.write_bytes(REAL_DANCE.read_bytes())
    assert main(["view", str(vmd), "--model", str(PMX), "--audio", str(SONG), "--beats", str(ref),
                 "--downbeat-shift", "1@60", "--downbeat-shift", "-1@70", "--export", str(tmp_path / "e")]) == 0
    cfg = json.loads((tmp_path / "e" / "config.json").read_text(encoding="utf-8"))
    want = read_grid(ref).shift_downbeat(1, 60).shift_downbeat(-1, 70)
    assert [tuple(r) for r in cfg["grid"]] == [(float(t), int(n)) for t, n in zip(want.times, want.beat_numbers)]


def test_the_server_is_read_only(tmp_path):
    page = ViewerPage(motion=None, model=None, audio=SONG, grid=[(0.5, 1), (1.0, 2)], duration=90.0)
    server, url = start_server(page)
    try:
        base = url.rsplit("/", 1)[0] + "/"
        for method in ("PUT", "POST", "DELETE"):
            req = urllib.request.Request(base + "files/wavefile_short.beats", data=b"0.5\t1\n", method=method)
            with pytest.raises(urllib.error.HTTPError) as err:
                urllib.request.urlopen(req, timeout=10)
            assert err.value.code == 501, method
        assert _get(base + "files/wavefile_short.mp3")[0] == 200
    finally:
        server.shutdown()
        server.server_close()
    assert not (SONG.parent / "wavefile_short.beats").exists()
