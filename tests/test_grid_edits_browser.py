"""The grid edits and the metronome of the viewer page, in headless Chromium (issue 22).

Every edit goes through ``window.gpchoreo.grid``; what the page would save (``beatsText()``) is read back with
``read_grid``, the reader ``--beats`` uses, and compared with the grid the edit should make (for the bar-line
shift: with ``BeatGrid.shift_downbeat``, the command line's own implementation).
"""

from __future__ import annotations

import base64
import functools
import http.server
import subprocess
import sys
import threading

import numpy as np
import pytest

from conftest import DATA, PMX
from gpchoreo.music.beatgrid import BeatGrid, read_grid, write_grid
from gpchoreo.show.browser import open_page
from gpchoreo.show.viewer import ViewerPage, beats_for_page, grid_for_page, start_server
from test_viewer_browser import browser, session  # noqa: F401  (fixtures: one Chromium per module)

SONG = DATA / "songs" / "wavefile_short.mp3"
REFERENCE = DATA / "reference_beats" / "songs__wavefile_short.beats"
GRID = BeatGrid.from_bpm(120, 0.5, 4, 30.0)   # beats every 0.5 s, bar lines at 0.5, 2.5, 4.5, ...


def _page_for(grid, duration=30.0, **extra):
    return ViewerPage(motion=None, model=None, audio=SONG, grid=grid_for_page(grid), beats=beats_for_page(grid),
                      duration=duration, **extra)


@pytest.fixture(scope="module")
def editor_page(session):  # noqa: F811
    server, url = start_server(_page_for(GRID))
    try:
        with open_page(url, t=0.0, physics=False, size=(640, 360), session=session) as page:
            yield page
    finally:
        server.shutdown()
        server.server_close()


@pytest.fixture
def page(editor_page):
    """The page with every edit of the test before undone."""
    editor_page.evaluate("() => { while (window.gpchoreo.grid.undo()) {} }")
    yield editor_page


def _saved(page, tmp_path, name="edited.beats") -> BeatGrid:
    path = tmp_path / name
    path.write_text(page.evaluate("window.gpchoreo.grid.beatsText()"), encoding="utf-8")
    return read_grid(path)


def _call(page, js, *args):
    return page.evaluate(f"args => window.gpchoreo.grid.{js}(...args)", list(args))


def test_unedited_text_is_what_write_grid_writes(session, tmp_path):  # noqa: F811
    # Times whose sixth decimal is a tie (1/128 s steps) are rounded as Python rounds them (half to even).
    times = np.concatenate([[0.0078125, 0.5078125, 1.0234375], 1.5 + 0.5 * np.arange(12) + 1e-7 * np.pi])
    grid = BeatGrid(times, (np.arange(times.size) + 3) % 4 + 1)
    write_grid(grid, tmp_path / "python.beats")
    server, url = start_server(_page_for(grid))
    try:
        with open_page(url, physics=False, size=(320, 180), session=session) as page:
            text = page.evaluate("window.gpchoreo.grid.beatsText()")
            assert page.evaluate("window.gpchoreo.grid.edited()") is False
    finally:
        server.shutdown()
        server.server_close()
    assert text.encode("utf-8") == (tmp_path / "python.beats").read_bytes()
    assert text.startswith("0.007812\t4\n0.507812\t1\n1.023438\t2\n")


def test_bar_line_shift_from_a_time_is_the_command_lines(page, tmp_path):
    _call(page, "shiftBarLine", -1, 10.2)   # the bar lines from 10.2 s on, one beat earlier
    got = _saved(page, tmp_path)
    assert got == GRID.shift_downbeat(-1, 10.2)
    # the bar lines before 10.2 s stay, those after it come one beat (0.5 s) earlier: 10.5 s to 10.0 s
    # (and the one past the end, at 30.5 s, to the last beat)
    d = np.append(GRID.downbeats, 30.5)
    np.testing.assert_allclose(got.downbeats, np.where(d >= 10.2, d - 0.5, d))
    _call(page, "shiftBarLine", 2, 20.0)     # and on top, two beats later from 20 s
    assert _saved(page, tmp_path) == GRID.shift_downbeat(-1, 10.2).shift_downbeat(2, 20.0)
    _call(page, "shiftBarLine", 1)           # the whole song
    assert _saved(page, tmp_path) == GRID.shift_downbeat(-1, 10.2).shift_downbeat(2, 20.0).shift_downbeat(1)


def test_nudge_all_and_from_a_time(page, tmp_path):
    _call(page, "nudge", 0.01, 12.0)
    got = _saved(page, tmp_path)
    late = GRID.times >= 12.0
    np.testing.assert_allclose(got.times, GRID.times + 0.01 * late, atol=1e-6)
    np.testing.assert_array_equal(got.beat_numbers, GRID.beat_numbers)
    _call(page, "nudge", -0.01)   # the whole song: the beat at 0 s would move before the song and is dropped
    np.testing.assert_allclose(_saved(page, tmp_path).times, (GRID.times + 0.01 * late - 0.01)[1:], atol=1e-6)


@pytest.mark.parametrize("factor", [2, 0.5])
def test_tempo_from_a_time(page, tmp_path, factor):
    _call(page, "scaleTempo", factor, 10.0)
    got = _saved(page, tmp_path)
    early = got.times < 10.0 - 1e-6
    np.testing.assert_allclose(got.times[early], GRID.times[GRID.times < 10.0 - 1e-6])
    np.testing.assert_allclose(np.diff(got.times[~early]), 0.5 / factor, atol=1e-6)
    # x2 starts on the beat at 10 s; x1/2 keeps every other beat counted from the bar line at 10.5 s
    assert got.times[~early][0] == pytest.approx(10.0 if factor == 2 else 10.5)
    # Bars keep four beats, so they last half (x2) or twice (x1/2) as long from 10 s on; the bar line at
    # 10.5 s (the first at or after 10 s) stays where it was.
    downs = got.downbeats[got.downbeats > 10.0]
    assert downs[0] == pytest.approx(10.5)
    np.testing.assert_allclose(np.diff(downs), 2.0 / factor, atol=1e-6)
    np.testing.assert_allclose(got.downbeats[got.downbeats < 10.0], GRID.downbeats[GRID.downbeats < 10.0])
    assert got.meter == 4
    assert 60 / np.median(np.diff(got.times[~early])) == pytest.approx(120 * factor)


def test_downbeat_at_a_time(page, tmp_path):
    _call(page, "downbeatAt", 11.46)   # nearest beat: 11.5 s, beat 3 of the bar from 10.5 s
    got = _saved(page, tmp_path)
    # The bar lines at 10.5 s and 12.5 s are as near; the later one moves to 11.5 s, the bars after it
    # follow, and the ones before it stay.
    np.testing.assert_allclose(got.downbeats[got.downbeats < 10.6], GRID.downbeats[GRID.downbeats < 10.6])
    after = got.downbeats[got.downbeats > 10.6]
    assert after[0] == pytest.approx(11.5)
    np.testing.assert_allclose(np.diff(after), 2.0)   # the bars after it follow, four beats each
    assert got == GRID.shift_downbeat(-2, 12.5)


def test_meter_from_a_time(page, tmp_path):
    _call(page, "setMeter", 3, 9.0)
    got = _saved(page, tmp_path)
    np.testing.assert_allclose(got.downbeats[got.downbeats < 9.0], GRID.downbeats[GRID.downbeats < 9.0])
    after = got.downbeats[got.downbeats > 9.0]
    assert after[0] == pytest.approx(10.5)  # from the first bar line at or after 9 s, bars of three beats
    np.testing.assert_allclose(np.diff(after), 1.5)
    assert got.meter == 3 and set(got.beat_numbers[got.times > 10.4]) == {1, 2, 3}


def test_undo_steps_back_through_every_edit(page, tmp_path):
    loaded = page.evaluate("window.gpchoreo.grid.beatsText()")
    texts = [loaded]
    for js, args in [("shiftBarLine", (1, 5.0)), ("nudge", (-0.01,)), ("scaleTempo", (2, 8.0)), ("setMeter", (3,)),
                     ("downbeatAt", None)]:
        if args is None:   # a beat that is not beat 1 now
            args = (next(t for t, n in page.evaluate("window.gpchoreo.grid.beats()") if t > 20 and n == 2),)
        _call(page, js, *args)
        texts.append(page.evaluate("window.gpchoreo.grid.beatsText()"))
    assert len(set(texts)) == len(texts)  # each edit changed the grid
    for expected in reversed(texts[:-1]):
        assert _call(page, "undo") is True
        assert page.evaluate("window.gpchoreo.grid.beatsText()") == expected
    assert _call(page, "undo") is False and page.evaluate("window.gpchoreo.grid.edited()") is False


def test_bad_edits_are_refused_with_a_reason(page):
    for js, args, message in [("scaleTempo", (3,), "2 or 0.5"), ("setMeter", (13,), "2..12"),
                              ("nudge", (-0.47, 10.0), "ms apart"),
                              ("shiftBarLine", (9, 10.0), "bars of 2..12 beats"),
                              ("shiftBarLine", (0.5,), "whole number"), ("nudge", (0.01, "x"), "a time in seconds"),
                              ("downbeatAt", (None,), "a time in seconds"), ("tap", (None,), "a time in seconds")]:
        with pytest.raises(Exception, match=message):
            _call(page, js, *args)
    assert page.evaluate("window.gpchoreo.grid.edited()") is False


@pytest.mark.parametrize("jitter", [0.0, 0.008])
def test_eight_taps_half_a_second_apart_give_120_bpm_in_phase(page, tmp_path, jitter):
    rng = np.random.default_rng(22)
    taps = 3.1 + 0.5 * np.arange(8) + rng.uniform(-jitter, jitter, 8)
    counts = [_call(page, "tap", float(t)) for t in taps]
    assert counts == list(range(1, 9))
    got = _saved(page, tmp_path)
    assert got.tempo == pytest.approx(120, abs=0.5)
    # every tap within 10 ms of a beat, the first on a bar line; the grid covers the song (30 s)
    nearest = np.abs(got.times[:, None] - taps[None, :]).min(axis=0)
    assert nearest.max() < 0.010
    assert np.abs(got.downbeats - taps[0]).min() < 0.010
    assert got.times[0] < 0.5 and got.times[-1] > 29.5
    assert _call(page, "undo") is True and page.evaluate("window.gpchoreo.grid.edited()") is False


@pytest.mark.parametrize("start", [15.0, 15.2], ids=["from a time", "from the first tap (the t key)"])
def test_taps_from_a_time_keep_the_beats_before_it(page, tmp_path, start):
    taps = 15.2 + 0.4 * np.arange(9)   # 150 BPM from 15 s on
    for t in taps:
        _call(page, "tap", float(t), start)
    got = _saved(page, tmp_path)
    cut = start - 0.1   # the old beats before the start stay (a quarter beat of slack)
    np.testing.assert_allclose(got.times[got.times < cut], GRID.times[GRID.times < cut])
    late = got.times[got.times >= cut]
    assert late[0] == pytest.approx(15.2, abs=0.002)
    np.testing.assert_allclose(np.diff(late), 0.4, atol=1e-6)
    assert np.abs(late[:, None] - taps[None, :]).min(axis=0).max() < 0.010


def _onsets(x: np.ndarray, sr: int) -> np.ndarray:
    """Sample indices where sound starts after at least 50 ms of silence."""
    loud = np.flatnonzero(np.abs(x) > 0.02)
    if loud.size == 0:
        return loud
    starts = loud[np.concatenate([[True], np.diff(loud) > 0.05 * sr])]
    return starts


def _frequency(x: np.ndarray, sr: int) -> float:
    spectrum = np.abs(np.fft.rfft(x * np.hanning(x.size), n=1 << 16))
    return float(np.argmax(spectrum) * sr / (1 << 16))


def test_clicks_are_where_the_grid_is(page):
    _call(page, "shiftBarLine", 1, 4.0)   # the clicks follow an edit at once
    _call(page, "nudge", 0.013, 6.0)
    beats = np.array(page.evaluate("window.gpchoreo.grid.beats()"))
    sr = 44100
    b64 = page.evaluate("""async () => {
        const x = await window.gpchoreo.metronome.render(1.0, 9.0, 44100);
        const bytes = new Uint8Array(x.buffer); let s = '';
        for (let i = 0; i < bytes.length; i += 0x8000) s += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
        return btoa(s); }""")
    x = np.frombuffer(base64.b64decode(b64), dtype=np.float32)
    assert x.size == 8 * sr
    want = beats[(beats[:, 0] >= 1.0) & (beats[:, 0] < 9.0)]
    onsets = 1.0 + _onsets(x, sr) / sr
    assert onsets.size == len(want)
    assert np.abs(onsets - want[:, 0]).max() < 0.005
    # a higher click on beat 1
    for t, (beat_t, number) in zip(onsets, want):
        i = int(round((t - 1.0) * sr))
        hz = _frequency(x[i:i + int(0.025 * sr)], sr)
        assert hz == pytest.approx(1760 if number == 1 else 880, rel=0.05), (beat_t, number, hz)


def test_metronome_key_schedules_clicks_on_the_songs_clock(session):  # noqa: F811
    server, url = start_server(_page_for(GRID))
    try:
        with open_page(url, t=2.0, physics=False, ui=True, size=(640, 360), session=session,
                       paused=False) as page:
            page.wait_for_function("window.gpchoreo.audio() && window.gpchoreo.audio().playing", timeout=20000)
            page.keyboard.press("m")
            assert page.evaluate("window.gpchoreo.metronome.on") is True
            page.wait_for_function("window.gpchoreo.metronome.pending.length >= 2", timeout=20000)
            # Where the next click will sound, against the song: both clocks read together.
            lag = page.evaluate("""() => {
                const m = window.gpchoreo.metronome, a = document.querySelector('audio') || null;
                const song = window.gpchoreo.audio().time, now = m.ctx.currentTime;
                const next = m.pending.filter(p => p[2] > now).sort((p, q) => p[2] - q[2])[0];
                return (next[2] - now) - (next[0] - song); }""")
            assert abs(lag) < 0.03
            assert page.evaluate("window.gpchoreo.metronome.pending.every(p => p[0] * 2 % 1 === 0)")
            page.keyboard.press("m")
            assert page.evaluate("window.gpchoreo.metronome.on") is False
    finally:
        server.shutdown()
        server.server_close()


def _f_downbeats(grid: BeatGrid) -> float:
    import mir_eval

    return float(mir_eval.beat.f_measure(read_grid(REFERENCE).downbeats, grid.downbeats))


def _serve_dir(folder):
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(folder))
    handler.log_message = lambda *a, **k: None
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server, f"http://127.0.0.1:{server.server_address[1]}/index.html"


@pytest.fixture(scope="module")
def broken_wavefile(tmp_path_factory):
    """`gpchoreo beats` on WAVEFILE's song with the reference grid broken on purpose: from 60 s on, the bar
    lines one beat late. Exported as a page, and the broken grid as a file."""
    tmp = tmp_path_factory.mktemp("wavefile")
    cmd = [sys.executable, "-m", "gpchoreo", "-q", "beats", str(SONG), "--beats", str(REFERENCE),
           "--downbeat-shift", "1@60", "-o", str(tmp / "broken.beats"), "--view", "--export", str(tmp / "site")]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    return tmp


@pytest.mark.parametrize("edit", ["shiftBarLine", "downbeatAt"])
def test_one_edit_restores_wavefiles_bar_lines(session, broken_wavefile, tmp_path, edit):  # noqa: F811
    """The user hears the slip a few seconds after 60 s: the bar lines one beat earlier from the playhead at
    62 s, or "beat 1 is here" 30 ms after the bar line they hear at about 64 s."""
    ref = read_grid(REFERENCE).downbeats
    args = (-1, 62.0) if edit == "shiftBarLine" else (float(ref[np.argmin(np.abs(ref - 64.0))]) + 0.03,)
    broken = read_grid(broken_wavefile / "broken.beats")
    assert _f_downbeats(broken) < 0.7
    server, url = _serve_dir(broken_wavefile / "site")
    try:
        with open_page(url, t=60.0, physics=False, size=(640, 360), session=session) as page:
            assert page.evaluate("window.gpchoreo.grid.beatsText()") == (broken_wavefile / "broken.beats").read_text()
            _call(page, edit, *args)
            fixed = _saved(page, tmp_path)
    finally:
        server.shutdown()
        server.server_close()
    assert _f_downbeats(fixed) >= 0.95
    np.testing.assert_allclose(fixed.times, broken.times)


def test_save_beats_downloads_the_file_and_shows_the_command(session, broken_wavefile, tmp_path):  # noqa: F811
    server, url = _serve_dir(broken_wavefile / "site")
    try:
        with open_page(url, t=61.0, physics=False, ui=True, size=(1280, 720), session=session) as page:
            page.keyboard.press("BracketLeft")   # bar lines one beat earlier from the playhead (61 s) on
            assert "1 edit" in page.inner_text("#gridinfo")
            page.evaluate("window.gpchoreo.grid.nudge(0.01, 80)")   # a script's edit shows in the bar too
            assert "2 edits" in page.inner_text("#gridinfo")
            page.keyboard.press("z")
            assert "1 edit" in page.inner_text("#gridinfo")
            with page.expect_download() as info:
                page.click("#save")
            download = info.value
            assert download.suggested_filename == "wavefile_short.beats"
            download.save_as(tmp_path / "wavefile_short.beats")
            text = page.evaluate("window.gpchoreo.grid.beatsText()")
            shown = page.inner_text("#command")
            page.screenshot(path=str(tmp_path / "page.png"))
    finally:
        server.shutdown()
        server.server_close()
    assert (tmp_path / "wavefile_short.beats").read_text(encoding="utf-8") == text
    assert "gpchoreo dance wavefile_short.mp3 --beats wavefile_short.beats" in shown
    assert _f_downbeats(read_grid(tmp_path / "wavefile_short.beats")) >= 0.95
    assert sorted(p.name for p in (broken_wavefile / "site").iterdir()) == sorted(
        ["config.json", "editor.js", "files", "grid.js", "index.html", "metronome.js", "vendor", "viewer.css",
         "viewer.js"])  # nothing was written beside the page


def test_the_model_page_edits_and_clicks_too(session, tmp_path):  # noqa: F811
    from gpchoreo.learn.style import load_default_style
    from gpchoreo.make.options import DanceOptions
    from gpchoreo.make.synth import synthesize

    grid = BeatGrid.from_bpm(134.6, 0.23, 4, 8.0)
    motion, _ = synthesize(load_default_style(), grid, 8.0, DanceOptions(seed=3))
    motion.to_vmd(tmp_path / "d.vmd")
    page_def = ViewerPage(motion=tmp_path / "d.vmd", model=PMX, audio=SONG, audio_start_frame=15,
                          beats=beats_for_page(grid, 15), grid=grid_for_page(grid))
    server, url = start_server(page_def)
    try:
        with open_page(url, t=3.0, physics=False, ui=True, size=(640, 360), session=session) as page:
            # the counter numbers the page's grid (in song time) as beats_for_page numbers the motion's
            for t, bar, beat, n in beats_for_page(grid, 15)[3:17:3]:   # (the dance ends at 8 s)
                page.evaluate("t => window.gpchoreo.seek(t)", t)
                assert page.inner_text("#beat") == f"bar {bar} · beat {beat}/{n}"
            page.evaluate("t => window.gpchoreo.seek(t)", 3.0)
            # the playhead is motion time; the edit takes the song time under it (0.5 s earlier)
            page.keyboard.press("b")
            got = np.array(page.evaluate("window.gpchoreo.grid.beats()"))
            song_t = 3.0 - 15 / 30
            i = int(np.argmin(np.abs(grid.times - song_t)))
            assert got[i, 1] == 1
            assert page.inner_text("#hud-beat").startswith("bar")
    finally:
        server.shutdown()
        server.server_close()


def test_dance_on_a_saved_file_is_the_dance_on_the_same_grid_given_any_other_way(session, broken_wavefile,  # noqa: F811
                                                                                 tmp_path):
    import gpchoreo

    server, url = _serve_dir(broken_wavefile / "site")
    try:
        with open_page(url, t=62.0, physics=False, size=(320, 180), session=session) as page:
            _call(page, "shiftBarLine", -1, 62.0)
            (tmp_path / "saved.beats").write_text(page.evaluate("window.gpchoreo.grid.beatsText()"), encoding="utf-8")
            in_page = np.array(page.evaluate("window.gpchoreo.grid.beats()"))
    finally:
        server.shutdown()
        server.server_close()

    def dance(name, *grid_args):
        out = tmp_path / f"{name}.vmd"
        res = subprocess.run([sys.executable, "-m", "gpchoreo", "-q", "dance", str(SONG), "-o", str(out), *grid_args],
                             capture_output=True, text=True, timeout=600)
        assert res.returncode == 0, res.stderr
        return out.read_bytes()

    saved = dance("saved", "--beats", str(tmp_path / "saved.beats"))
    assert saved == dance("options", "--beats", str(REFERENCE), "--downbeat-shift", "1@60",
                          "--downbeat-shift", "-1@62")
    assert saved == dance("on_top", "--beats", str(broken_wavefile / "broken.beats"), "--downbeat-shift", "-1@62")
    gpchoreo.dance(SONG, grid=BeatGrid(in_page[:, 0], in_page[:, 1].astype(int))).to_vmd(tmp_path / "api.vmd")
    assert saved == (tmp_path / "api.vmd").read_bytes()
    assert saved != dance("broken", "--beats", str(broken_wavefile / "broken.beats"))  # the edit mattered


def test_bar_line_shifts_agree_with_the_command_line_on_irregular_grids(page):
    """grid.js against BeatGrid.shift_downbeat on random grids with pickups and bars of 3 to 5 beats."""
    rng = np.random.default_rng(7)
    cases, want = [], []
    for _ in range(60):
        lengths = rng.integers(3, 6, size=rng.integers(3, 9))
        pickup = np.arange(rng.integers(2, 6), 5)   # none, or beats (2) 3 4 before the first bar line
        numbers = np.concatenate([pickup] + [np.arange(1, n + 1) for n in lengths])
        times = 0.3 + np.cumsum(rng.uniform(0.35, 0.6, numbers.size))
        grid = BeatGrid(times, numbers)
        k = int(rng.choice([-3, -2, -1, 1, 2, 3]))
        t = float(rng.uniform(times[0] - 0.5, times[-1] + 0.2))
        expected = grid.shift_downbeat(k, t).beat_numbers.tolist()
        cases.append([times.tolist(), numbers.tolist(), k, t])
        want.append(expected)
    got = page.evaluate("""async (cases) => {
        const g = await import('./grid.js');
        return cases.map(([times, numbers, k, t]) => {
            try { return g.shiftBarLine({times, numbers}, k, t).numbers; } catch (e) { return 'error: ' + e.message; }
        }); }""", cases)
    for case, a, b in zip(cases, got, want):
        assert a == b, case


def test_tempo_x2_in_the_last_bar_goes_on_with_its_bars(page, tmp_path):
    _call(page, "scaleTempo", 2, 29.2)   # after the last bar line (28.5 s)
    got = _saved(page, tmp_path)
    np.testing.assert_allclose(got.times[got.times > 29.2], [29.5, 29.75, 30.0])
    # the bar from 28.5 s keeps four beats (28.5, 29, 29.5, 29.75), and the next one starts on 30 s
    np.testing.assert_allclose(got.downbeats[-2:], [28.5, 30.0])
