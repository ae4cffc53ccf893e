"""The viewer page in a real browser: Playwright driving the system Chromium (headless, WebGL on the CPU).

three.js r171 (MMDLoader, MMDAnimationHelper with CCD IK, MMDPhysics) is an independent VMD player: bone
world positions read back from the page must match our own sampling + forward kinematics + leg IK.

Without Chromium these tests skip on a developer's machine and FAIL under CI (CI=true), where .ci/run
installs it.
"""

from __future__ import annotations

import functools
import http.server
import io
import os
import threading
from pathlib import Path

import numpy as np
import pytest

from conftest import PMX
from gpchoreo.body.motion import load_motion
from gpchoreo.body.kinematics import forward_kinematics
from gpchoreo.show.browser import browser_session, find_browser, open_page
from gpchoreo.show.viewer import ViewerPage, export, start_server

SONG = PMX.parents[2] / "songs" / "wavefile_short.mp3"
REAL_DANCE = PMX.parents[2] / "dances" / "wavefile" / "wavefile_lat.vmd"
# センター, both 足ＩＫ, both wrists; both ankles check three.js's CCD IK against ours.
BONES = ["センター", "左足ＩＫ", "右足ＩＫ", "左手首", "右手首", "左足首", "右足首"]
TOLERANCE = 0.05  # MMD units (about 4 mm)


@pytest.fixture(scope="module")
def browser():
    path = find_browser()
    if path is None:
        message = "no Chromium on PATH (chromium, chromium-browser, google-chrome)"
        if os.environ.get("CI"):
            pytest.fail(message + ": CI must install it (.ci/run: apt-get install chromium)")
        pytest.skip(message)
    try:
        import playwright  # noqa: F401
    except ImportError:
        if os.environ.get("CI"):
            pytest.fail("playwright is not installed: CI must install the test extras")
        pytest.skip("playwright is not installed")
    return path


@pytest.fixture(scope="module")
def dance(tmp_path_factory) -> Path:
    """A 12-s dance from the built-in style on a fixed 134.6 BPM grid, written as a .vmd."""
    from gpchoreo.learn.style import load_default_style
    from gpchoreo.make.options import DanceOptions
    from gpchoreo.make.synth import synthesize
    from gpchoreo.music.beatgrid import BeatGrid

    grid = BeatGrid.from_bpm(134.6, 0.23, 4, 12.0)
    motion, _ = synthesize(load_default_style(), grid, 12.0, DanceOptions(seed=3))
    path = tmp_path_factory.mktemp("dance") / "dance.vmd"
    motion.to_vmd(path)
    return path


@pytest.fixture(scope="module")
def served(dance):
    from gpchoreo.music.beatgrid import BeatGrid
    from gpchoreo.show.viewer import beats_for_page

    beats = beats_for_page(BeatGrid.from_bpm(134.6, 0.23, 4, 12.0))
    server, url = start_server(ViewerPage(motion=dance, model=PMX, audio=SONG, beats=beats))
    yield url
    server.shutdown()
    server.server_close()


@pytest.fixture(scope="module")
def session(browser):
    """One Chromium for this module."""
    with browser_session(browser) as ctx:
        yield ctx


@pytest.fixture(scope="module")
def viewer(session, served):
    """One page on the generated dance for the tests below (each sets the time and physics it needs).
    Opened at t=4.5, physics off: the first test checks that the URL's t is shown."""
    with open_page(served, t=4.5, physics=False, session=session) as page:
        yield page


def _compare(page, vmd: Path, times, skeleton):
    """Largest distance per bone between the page and our FK at ``times`` (whole frames: our Motion is
    sampled at 30 fps, the page interpolates between frames)."""
    motion = load_motion(vmd)
    worst = {}
    for t in times:
        f = int(round(t * 30))
        ours, _ = forward_kinematics(motion.frames(f, f + 1), skeleton)
        page.evaluate("t => window.gpchoreo.renderAt(t)", t)
        theirs = page.evaluate("n => window.gpchoreo.boneWorldPositions(n)", BONES)
        for name in BONES:
            err = float(np.linalg.norm(np.array(theirs[name]) - ours[0, skeleton.index(name)]))
            worst[name] = max(worst.get(name, 0.0), err)
    return worst


def _shot(page) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(page.screenshot(type="png"))).convert("RGB")).astype(np.int16)


def _changed(a: np.ndarray, b: np.ndarray) -> float:
    """Share of pixels that differ by more than a little (antialiasing noise aside)."""
    return float(np.mean(np.abs(a - b).max(axis=2) > 24))


def test_generated_dance_bones_match_our_kinematics(viewer, dance, tsumi):
    page = viewer
    # The URL's t shows exactly that frame before anything else is rendered.
    first = page.evaluate("n => window.gpchoreo.boneWorldPositions(n)", BONES)
    ours, _ = forward_kinematics(load_motion(dance).frames(135, 136), tsumi)
    for name in BONES:
        assert np.linalg.norm(np.array(first[name]) - ours[0, tsumi.index(name)]) < TOLERANCE, name
    assert page.evaluate("window.gpchoreo.state.missingTextures") == []
    # 7.9 s: frame 237, whose float32 key time lies just after 7.9 (the page must still show frame 237).
    worst = _compare(page, dance, [1.0, 4.5, 7.9, 11.0, 12.0], tsumi)
    assert max(worst.values()) < TOLERANCE, worst


LOOP = PMX.parents[2] / "dances" / "dance_loops" / "07_dance_loop.vmd"


@pytest.mark.parametrize("vmd, times, repaired", [
    # Sparse keys with Bezier curves, sampled by both players between keys.
    (REAL_DANCE, [20.0, 31.1, 45.5, 61.2], False),
    # Curves whose rotation x1 sits behind MMD's physics-switch bytes (the page must read the shifted copy).
    (LOOP, [0.4, 0.8, 1.6, 1.9], True),
], ids=["wavefile", "dance_loop_07"])
def test_real_dance_bones_match_our_kinematics(session, tsumi, vmd, times, repaired):
    server, url = start_server(ViewerPage(motion=vmd, model=PMX))
    try:
        with open_page(url, t=times[0], physics=False, size=(320, 180), session=session) as page:
            worst = _compare(page, vmd, times, tsumi)
            assert (page.evaluate("window.gpchoreo.state.repairedCurves") > 0) == repaired
    finally:
        server.shutdown()
        server.server_close()
    assert max(worst.values()) < TOLERANCE, worst


def test_screenshots_show_the_textured_model_dancing(viewer):
    page = viewer
    page.evaluate("window.gpchoreo.setPhysics(false)")
    page.evaluate("t => window.gpchoreo.renderAt(t)", 2.0)
    at2 = _shot(page)
    page.evaluate("window.gpchoreo.setModelVisible(false)")
    empty = _shot(page)
    page.evaluate("window.gpchoreo.setModelVisible(true)")
    page.evaluate("t => window.gpchoreo.renderAt(t)", 6.0)
    at6 = _shot(page)
    assert _changed(at2, empty) > 0.04  # the model covers several % of the frame
    assert _changed(at6, empty) > 0.04
    assert _changed(at2, at6) > 0.005  # and it moved
    # Textured: the model's pixels are not one flat colour.
    model_px = at2[np.abs(at2 - empty).max(axis=2) > 24]
    assert model_px.std(axis=0).mean() > 20


def test_physics_on_steps_without_errors(viewer):
    page = viewer
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    hair = page.evaluate("""() => window.gpchoreo.mesh.skeleton.bones
        .filter(b => window.gpchoreo.mesh.geometry.userData.MMD.bones[
            window.gpchoreo.mesh.skeleton.bones.indexOf(b)].rigidBodyType > 0).map(b => b.name)""")
    assert len(hair) > 10  # tsumi_miku's hair and skirt bones follow rigid bodies
    names = hair[:40]
    page.set_viewport_size({"width": 320, "height": 180})  # small frames: the simulation is what counts
    try:
        page.evaluate("window.gpchoreo.setPhysics(true)")
        for k in range(20):
            page.evaluate("t => window.gpchoreo.renderAt(t)", 3.0 + k / 30)
        on = page.evaluate("n => window.gpchoreo.boneWorldPositions(n)", names)
        page.evaluate("window.gpchoreo.setPhysics(false)")
        off = page.evaluate("n => window.gpchoreo.boneWorldPositions(n)", names)
        assert page.evaluate("window.gpchoreo.state.error") is None
    finally:
        page.set_viewport_size({"width": 960, "height": 540})
    assert not errors
    a = np.array([on[n] for n in names])
    b = np.array([off[n] for n in names])
    assert np.isfinite(a).all()
    assert np.abs(a - b).max() > 0.05  # the simulation moved the hair away from its keyed pose


def test_export_plays_from_a_static_server_and_survives_a_missing_texture(session, dance, tmp_path):
    out = export(ViewerPage(motion=dance, model=PMX), tmp_path / "site")
    (out / "files" / "model" / "服1.png").unlink()  # the clothes texture
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(out))
    handler.log_message = lambda *a, **k: None
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        url = f"http://127.0.0.1:{server.server_address[1]}/index.html"
        with open_page(url, t=2.0, physics=False, size=(480, 270), session=session) as page:
            assert page.evaluate("window.gpchoreo.state.missingTextures") == ["服1.png"]
            assert "服1.png" in page.inner_text("#message")
            shot = _shot(page)
            page.evaluate("window.gpchoreo.setModelVisible(false)")
            empty = _shot(page)
    finally:
        server.shutdown()
        server.server_close()
    assert _changed(shot, empty) > 0.04  # still a visible model, in the material's colour


def test_model_preview_mp4_has_video_and_audio(browser, session, dance, tmp_path):
    import av

    from gpchoreo.show.model_preview import render_model_preview
    from gpchoreo.show.viewer import ViewerPage

    out = tmp_path / "model.mp4"
    page = ViewerPage(motion=dance, model=PMX, audio=SONG)
    render_model_preview(page, out, browser, start=3.0, end=5.0, out_fps=5, size=(320, 180), quiet=True,
                         session=session)   # 10 frames: each is a SwiftShader render of the model
    with av.open(str(out)) as f:
        kinds = sorted(s.type for s in f.streams)
        video = f.streams.video[0]
        frames = [fr.to_ndarray(format="rgb24") for fr in f.decode(video)]
        assert (video.width, video.height) == (320, 180)
        duration = float(f.duration) / 1e6
    assert kinds == ["audio", "video"]
    assert len(frames) == 10 and abs(duration - 2.0) < 0.25
    assert np.abs(frames[0].astype(int) - frames[-1]).max(axis=2).mean() > 1  # the dance moved


def test_plays_with_the_song_and_obeys_the_keys(session, served):
    """No paused=1: it plays, the song with it; space pauses, arrows seek, the beat counter follows."""
    with open_page(served, t=1.0, physics=False, ui=True, size=(480, 270), session=session, paused=False) as page:
        page.wait_for_function("window.gpchoreo.state.t > 2.0", timeout=20000)
        assert page.evaluate("window.gpchoreo.state.playing")
        song = page.evaluate("window.gpchoreo.audio()")
        assert song["playing"] and song["time"] > 0.5  # the song plays along (it starts at motion time 0)
        # The song drives the clock: the last drawn time trails it by at most a frame or two, which take
        # 0.2-0.4 s each in SwiftShader (no GPU).
        t, song_t = page.evaluate("[window.gpchoreo.state.t, window.gpchoreo.audio().time]")
        assert -0.05 < song_t - t < 0.9
        page.keyboard.press("Space")
        paused_at = page.evaluate("window.gpchoreo.state.t")
        assert not page.evaluate("window.gpchoreo.state.playing")
        page.keyboard.press("ArrowRight")
        assert page.evaluate("window.gpchoreo.state.t") == pytest.approx(paused_at + 1.0, abs=1e-6)
        page.keyboard.press("Home")
        page.keyboard.press("Shift+ArrowRight")  # to the next downbeat: 0.23 + 4 beats of 134.6 BPM
        assert page.evaluate("window.gpchoreo.state.t") == pytest.approx(0.23, abs=1e-4)
        page.keyboard.press("Shift+ArrowRight")
        assert page.evaluate("window.gpchoreo.state.t") == pytest.approx(0.23 + 4 * 60 / 134.6, abs=1e-4)
        assert page.inner_text("#beat") == "bar 2 · beat 1/4"
        page.keyboard.press("Period")
        assert page.evaluate("window.gpchoreo.state.t") == pytest.approx(0.23 + 4 * 60 / 134.6 + 1 / 30, abs=1e-4)
        page.keyboard.press("p")
        assert page.evaluate("window.gpchoreo.state.physics") is True
