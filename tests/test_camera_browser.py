"""The camera motion in the viewer page: three.js's MMDLoader reads our camera .vmd, its camera tracks and MMD
Bezier interpolant drive the page's camera, and the camera it draws must be ours (body/camera.py).

Needs Chromium and playwright (see test_viewer_browser.py: skipped on a developer's machine without them,
failed under CI).
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import PMX
from gpchoreo.body.camera import camera_at, project
from gpchoreo.body.motion import load_motion
from gpchoreo.io.vmd import camera_vmd, make_camera_keys, write_vmd
from gpchoreo.make.camera import CameraOptions, film
from gpchoreo.music.beatgrid import BeatGrid
from gpchoreo.show.browser import open_page
from gpchoreo.show.viewer import ViewerPage, start_server
from test_viewer_browser import browser, dance, session  # noqa: F401  (fixtures)

# Six different curves (x1, x2, y1, y2). None has a vertical tangent (x1 = 0 with y1 > 0, or x2 = 1 with y2 < 1):
# there three.js's solver (15 bisection steps, stopped once x is within 1e-5) is off by up to 1 % of the change.
EASE = [64, 127, 0, 127] * 3 + [30, 90, 10, 120, 100, 20, 40, 127, 10, 64, 120, 64]


def page_time(t: float) -> float:
    """The time the page poses and films at for renderAt(t) (viewer.js poseAt: a hair late, so that float32
    key times never show the frame before)."""
    return t + max(1e-4, 4e-7 * t)


def _hand_camera():
    """Orbits with yaw, pitch and roll at once, the target far off the axes, curves that differ per channel,
    a cut (frames 90, 91), a push and a zoom."""
    frames = [0, 45, 90, 91, 150, 200]
    dist = [-45.0, -30.0, -20.0, -60.0, -25.0, -12.0]
    target = [(0, 10, 0), (6, 12, -8), (-9, 8, 14), (3, 14, 2), (12, 6, -5), (-4, 16, 9)]
    rot = np.radians([(0, 0, 0), (-20, 60, 5), (15, 150, -10), (-35, -40, 0), (10, 20, 30), (-5, 200, -5)])
    fov = [30, 45, 20, 60, 12, 83]
    curves = np.tile(np.array(EASE, dtype=np.uint8), (len(frames), 1))
    return make_camera_keys(frames, dist, target, rot, fov, curves)


def _compare(tmp_path, session, dance_path, keys, times):  # noqa: F811
    cam_path = tmp_path / "camera.vmd"
    write_vmd(camera_vmd(keys), cam_path)
    server, url = start_server(ViewerPage(motion=dance_path, model=PMX, camera=cam_path))
    worst = {"position": 0.0, "fov": 0.0, "forward": 0.0, "ndc": 0.0}
    names = ["頭", "上半身", "左手首", "右足首"]
    try:
        with open_page(url, t=times[0], physics=False, size=(480, 270), session=session) as page:
            assert page.evaluate("window.gpchoreo.cameraState().motion")
            ours = camera_at(keys, [page_time(t) for t in times])
            for i, t in enumerate(times):
                page.evaluate("t => window.gpchoreo.renderAt(t)", float(t))
                st = page.evaluate("window.gpchoreo.cameraState()")
                err = float(np.linalg.norm(np.array(st["position"]) - ours.eye[i]))
                worst["position"] = max(worst["position"], err)
                worst["fov"] = max(worst["fov"], abs(st["fov"] - ours.fov[i]))
                cosang = float(np.clip(np.dot(st["forward"], ours.matrices[i][:, 2]), -1, 1))
                worst["forward"] = max(worst["forward"], float(np.degrees(np.arccos(cosang))))
                # the page's bones through our camera and through the page's: the same image coordinates
                world = page.evaluate("n => window.gpchoreo.boneWorldPositions(n)", names)
                xy, depth = project(camera_at(keys, [page_time(t)]), np.array([[world[n] for n in names]]),
                                    aspect=480 / 270)
                theirs = page.evaluate("n => window.gpchoreo.projectBones(n)", names)
                for k, n in enumerate(names):
                    assert theirs[n][2] == bool(depth[0, k] > 0)
                    if depth[0, k] > 1 and np.all(np.abs(xy[0, k]) < 1.5):
                        worst["ndc"] = max(worst["ndc"], float(np.abs(np.array(theirs[n][:2]) - xy[0, k]).max()))
            page.keyboard.press("c")  # the free orbit view (the page's default camera), and back
            free = page.evaluate("window.gpchoreo.cameraState()")
            assert not free["motion"] and free["fov"] == pytest.approx(35)
            page.keyboard.press("c")
            assert page.evaluate("window.gpchoreo.cameraState().motion")
    finally:
        server.shutdown()
        server.server_close()
    return worst


def test_hand_camera_matches_three_js(tmp_path, session, dance):  # noqa: F811
    # a dozen times: at keys, between them (every curve in play), either side of the cut, after the last key
    times = [0.0, 0.7, 1.5, 2.2, 2.99, 3.0, 3.0333333, 3.8, 4.6, 5.0, 6.2, 6.9]
    worst = _compare(tmp_path, session, dance, _hand_camera(), times)
    assert worst["position"] < 0.01 and worst["fov"] < 0.1, worst
    assert worst["forward"] < 0.05 and worst["ndc"] < 0.01, worst


def test_three_js_own_camera_animation_puts_the_eye_elsewhere(tmp_path, session, dance):  # noqa: F811
    """Why the page composes the camera itself: at a key with yaw, pitch and roll and the target off the axes,
    buildCameraAnimation's eye is q (target + (0, 0, -d)) with q in XYZ order, not MMD's target + R (0, 0, d)."""
    from scipy.spatial.transform import Rotation

    keys = _hand_camera()
    cam_path = tmp_path / "camera.vmd"
    write_vmd(camera_vmd(keys), cam_path)
    server, url = start_server(ViewerPage(motion=dance, model=PMX, camera=cam_path))
    try:
        with open_page(url, t=0.0, physics=False, size=(320, 180), session=session) as page:
            got = page.evaluate("t => window.gpchoreo.cameraAt(t)", 1.5)   # the key at frame 45
    finally:
        server.shutdown()
        server.server_close()
    k = keys[1]
    c = k["position"].astype(float) * [1, 1, -1]            # three.js's right-handed space: z flipped
    rx, ry, rz = k["rotation"].astype(float)
    q = Rotation.from_euler("XYZ", [rx, ry, -rz])          # three.js: Euler(-rot') with rot' = (-rx, -ry, rz)
    theirs = q.apply(c + [0, 0, -float(k["distance"])]) * [1, 1, -1]
    np.testing.assert_allclose(got["threeEye"], theirs, atol=1e-3)
    ours = camera_at(keys, [1.5]).eye[0]
    assert np.linalg.norm(theirs - ours) > 5.0              # 16.7 units here: the target turned with the camera


def test_planned_camera_matches_three_js(tmp_path, session, dance, tsumi):  # noqa: F811
    motion = load_motion(dance)
    grid = BeatGrid.from_bpm(134.6, 0.23, 4, 12.0)
    cam = film(motion, grid, CameraOptions(seed=1), skeleton=tsumi)
    cuts = [s.start / 30 for s in cam.shots[1:4]]
    times = sorted({0.1, 1.3, 2.45, 3.7, 5.05, 6.6, 8.15, 9.9, 11.4, *cuts, cuts[0] - 1 / 30})
    worst = _compare(tmp_path, session, dance, cam.keys, times)
    assert worst["position"] < 0.01 and worst["fov"] < 0.1, worst
    assert worst["ndc"] < 0.01, worst
