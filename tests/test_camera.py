"""The camera motion: keys in the .vmd, MMD's camera evaluated by hand, in_frame, the cut statistics, the
planner on a real dance, the commands and their bad input."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import DATA
from gpchoreo.body.camera import camera_at, project
from gpchoreo.body.motion import load_motion
from gpchoreo.body.kinematics import forward_kinematics
from gpchoreo.body.skeleton import standard_skeleton
from gpchoreo.cli import main
from gpchoreo.io.bezier import bezier_progress
from gpchoreo.io.vmd import camera_vmd, make_camera_keys, read_vmd, read_vmd_bytes, vmd_to_bytes, write_vmd
from gpchoreo.make.camera import CameraOptions, film
from gpchoreo.make.camera_shots import KINDS
from gpchoreo.measure.camera import IN_FRAME_BONES, camera_statistics, cut_frames, in_frame
from gpchoreo.music.beatgrid import BeatGrid

REAL = DATA / "dances" / "wavefile" / "wavefile_lat.vmd"
SONG = DATA / "songs" / "wavefile_short.mp3"
ORACLE = Path(__file__).parent / "oracle"
NODE = shutil.which("node")


def run(capsys, *argv):
    rc = main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


def keys(*rows, curves=None):
    """Camera keys from (frame, distance, target, rotation in degrees, fov) rows."""
    f, d, t, r, v = zip(*rows)
    return make_camera_keys(f, d, t, np.radians(r), v, curves)


@pytest.fixture(scope="module")
def real():
    """wavefile_lat (hino's WAVEFILE dance, not made by us) posed on the standard skeleton, and its grid."""
    m = load_motion(REAL)
    sk = standard_skeleton()
    world, _ = forward_kinematics(m, sk)
    names = [n for n in IN_FRAME_BONES if n in sk]
    # WAVEFILE's tempo from the frame its song starts (in motion time: the fixture's audio_start_frame is 0)
    grid = BeatGrid.from_bpm(134.6, 155 / 30, 4, m.duration)
    return m, grid, world[:, [sk.index(n) for n in names]], names


# ------------------------------------------------------------------------------------------------ the file
def test_camera_keys_round_trip_byte_exact_and_through_the_npm_parser(tmp_path):
    rng = np.random.default_rng(1)
    n = 40
    k = make_camera_keys(np.sort(rng.choice(3000, n, replace=False)), rng.uniform(-80, -5, n),
                         rng.uniform(-20, 20, (n, 3)), rng.uniform(-3, 3, (n, 3)), rng.integers(5, 90, n),
                         rng.integers(0, 128, (n, 24)).astype(np.uint8), rng.integers(0, 2, n))
    path = tmp_path / "cam.vmd"
    write_vmd(camera_vmd(k), path)
    data = path.read_bytes()
    again = read_vmd_bytes(data)
    assert vmd_to_bytes(again) == data
    np.testing.assert_array_equal(again.camera_keys, k)
    assert again.model_name == "カメラ・照明" and len(again.bone_keys) == 0
    if NODE is None or not (ORACLE / "node_modules" / "mmd-parser").is_dir():
        pytest.skip("node or tests/oracle/node_modules missing (cd tests/oracle && npm install)")
    ref = json.loads(subprocess.run([NODE, str(ORACLE / "vmd_json.js"), str(path)], capture_output=True,
                                    check=True, timeout=60).stdout)
    assert ref["cameraCount"] == n
    for which, rec in (("firstCamera", k[0]), ("lastCamera", k[-1])):
        r = ref[which]
        assert r["frame"] == rec["frame"] and r["fov"] == rec["view_angle"] and r["perspective"] == rec["perspective"]
        assert np.float32(r["distance"]) == rec["distance"]
        np.testing.assert_array_equal(np.float32(r["position"]), rec["position"])
        np.testing.assert_array_equal(np.float32(r["rotation"]), rec["rotation"])
        assert r["interpolation"] == rec["interpolation"].tolist()
    ours = float(k["frame"].sum() + k["distance"].astype(float).sum() + k["view_angle"].sum() + k["perspective"].sum()
                 + k["position"].astype(float).sum() + k["rotation"].astype(float).sum()
                 + k["interpolation"].astype(float).sum())
    assert ref["camSum"] == pytest.approx(ours, abs=1e-2)


# ------------------------------------------------------------------------------------------------ MMD's camera
def test_mmd_camera_by_hand():
    k = keys((0, -45.0, (0, 10, 0), (0, 0, 0), 30), (30, -45.0, (0, 10, 0), (0, 90, 0), 30),
             (60, -30.0, (2, 10, 4), (-30, 90, 0), 40))
    cam = camera_at(k, [0.0, 1.0, 2.0, 3.0, -1.0])
    np.testing.assert_allclose(cam.eye[0], [0, 10, -45], atol=1e-5)        # MMD's default camera: in front
    np.testing.assert_allclose(cam.matrices[0][:, 2], [0, 0, 1], atol=1e-9)  # looking along +Z at the model
    np.testing.assert_allclose(cam.eye[1], [45, 10, 0], atol=1e-4)         # yaw 90: from the +X side
    np.testing.assert_allclose(cam.matrices[1][:, 2], [-1, 0, 0], atol=1e-6)
    # rotation x -30 raises the camera (looking down), orbiting the target, not the origin
    c30 = np.cos(np.radians(30))
    np.testing.assert_allclose(cam.eye[2], [2 + 30 * c30, 10 + 15, 4], atol=1e-4)
    np.testing.assert_allclose(cam.eye[3], cam.eye[2])                      # after the last key: held
    np.testing.assert_allclose(cam.eye[4], cam.eye[0])                      # before the first: held
    assert cam.fov[2] == 40


def test_curves_and_cuts():
    ease = np.array([64, 127, 0, 127] * 3 + [10, 100, 60, 20] * 3, dtype=np.uint8)  # six curves differ
    k = keys((0, -40.0, (0, 0, 0), (0, 0, 0), 20), (30, -10.0, (3, 6, 9), (12, 24, 36), 50), curves=None)
    k["interpolation"][1] = ease
    cam = camera_at(k, [12 / 30])
    u = 12 / 30
    sx = bezier_progress(u, 64 / 127, 0, 1.0, 1.0)
    sr = bezier_progress(u, 10 / 127, 60 / 127, 100 / 127, 20 / 127)
    np.testing.assert_allclose(cam.target[0], np.array([3, 6, 9]) * sx, atol=1e-5)
    np.testing.assert_allclose(cam.rotation[0], np.radians([12, 24, 36]) * sr, atol=1e-6)
    np.testing.assert_allclose(cam.distance[0], -40 + 30 * sr, atol=1e-5)
    np.testing.assert_allclose(cam.fov[0], 20 + 30 * sr, atol=1e-5)
    # independent check of the curve itself: dense samples of the Bezier, x(s) -> y(s) by interpolation
    s = np.linspace(0, 1, 200001)
    bx = 3 * (64 / 127) * s * (1 - s) ** 2 + 3 * s * s * (1 - s) + s ** 3
    by = 3 * 1.0 * s * s * (1 - s) + s ** 3
    assert float(sx) == pytest.approx(float(np.interp(u, bx, by)), abs=1e-5)
    # a cut: keys on adjacent frames hold the first until the second's frame, then jump
    c = keys((10, -40.0, (0, 0, 0), (0, 0, 0), 30), (11, -20.0, (5, 5, 5), (0, 45, 0), 60))
    cam = camera_at(c, [10 / 30, 10.5 / 30, 10.99 / 30, 11 / 30])
    np.testing.assert_allclose(cam.distance, [-40, -40, -40, -20])
    assert list(cam.fov) == [30, 30, 30, 60]


def test_projection_by_hand():
    k = keys((0, -45.0, (0, 10, 0), (0, 0, 0), 30))
    cam = camera_at(k, [0.0])
    top = 45 * np.tan(np.radians(15))
    pts = np.array([[[0, 10, 0], [0, 10 + top, 0], [top * 16 / 9, 10, 0], [0, 10, -50]]])
    xy, depth = project(cam, pts)
    np.testing.assert_allclose(xy[0, :3], [[0, 0], [0, 1], [1, 0]], atol=1e-9)
    assert depth[0, 0] == pytest.approx(45) and depth[0, 3] < 0  # behind the camera


# ------------------------------------------------------------------------------------------------ the measures
def test_cut_statistics_on_a_hand_made_camera():
    f = [0, 30, 31, 60, 61, 62, 90]
    k = keys(*[(x, -45.0, (0, 10, 0), (0, 0, 0), 30 + i) for i, x in enumerate(f)])
    np.testing.assert_array_equal(cut_frames(k), [31, 61])   # the run 60-61-62 is one cut
    grid = BeatGrid.from_bpm(120.0, 0.0, 4, 4.0)             # a beat every 15 frames, bars of 60
    st = camera_statistics(k, grid)
    assert st["keys"] == 7 and st["cuts"] == 2
    assert st["shot_median_s"] == pytest.approx(1.0)         # shots of 31, 30 and 29 frames
    assert st["shot_median_bars"] == pytest.approx(0.5)
    assert st["cuts_on_beat"] == 1.0 and st["cuts_on_downbeat"] == 0.5
    assert st["cuts_on_beat_chance"] == pytest.approx(31 / 91)
    assert (st["fov_min"], st["fov_max"]) == (30, 36)
    # the same camera 3 frames later: off the beat
    k2 = k.copy()
    k2["frame"] += 3
    assert camera_statistics(k2, grid.offset(0.0))["cuts_on_beat"] == 0.0
    # a key at the last frame a .vmd can name: the statistics stay cheap
    k3 = np.concatenate([k, keys((2 ** 32 - 1, -45.0, (0, 10, 0), (0, 0, 0), 30))])
    far = camera_statistics(k3, grid)
    assert far["cuts"] == 2 and 0 <= far["cuts_on_beat_chance"] < 1e-6


def test_in_frame_tells_an_aimed_camera_from_one_aimed_aside(real):
    m, grid, world, names = real
    cam = film(m, grid, CameraOptions(seed=0))
    inside, head = in_frame(cam.keys, world, names)
    assert inside >= 0.99 and head >= 0.99
    aside = cam.keys.copy()
    aside["position"][:, 0] += 60.0
    assert in_frame(aside, world, names)[0] < 0.2   # 0.10: the wide low-angle shots still catch a wrist or a foot


# ------------------------------------------------------------------------------------------------ the planner
def test_film_a_real_dance_cuts_on_the_beats_and_keeps_the_dancer(real):
    m, grid, world, names = real
    cam = film(m, grid, CameraOptions(seed=4))
    st = camera_statistics(cam.keys, grid, 0, world, names)
    assert st["cuts"] >= 10 and 0.5 <= st["shot_median_bars"] <= 2.0
    assert st["cuts_on_beat"] >= 0.4 and st["cuts_on_downbeat"] >= 0.25
    assert st["in_frame"] >= 0.99
    assert len({s.kind for s in cam.shots}) >= 5 and len({s.move for s in cam.shots}) >= 3
    # the framed points of every shot stay inside the image (the head for every kind)
    sk = standard_skeleton()
    w, _ = forward_kinematics(m, sk)
    path = camera_at(cam.keys, np.arange(m.n_frames) / 30)
    head = w[:, [sk.index("頭")]] + np.array([0, 3.0, 0])
    xy, depth = project(path, head)
    assert np.all(depth > 0) and np.abs(xy).max() <= 1.0
    # cuts are adjacent key pairs at the shot starts
    np.testing.assert_array_equal(cut_frames(cam.keys), [s.start for s in cam.shots[1:]])
    assert all(KINDS[s.kind] for s in cam.shots)


def test_seeds_make_cameras_reproducible(real):
    m, grid, _, _ = real
    a = film(m, grid, CameraOptions(seed=7))
    b = film(m, grid, CameraOptions(seed=7))
    c = film(m, grid, CameraOptions(seed=8))
    assert vmd_to_bytes(camera_vmd(a.keys)) == vmd_to_bytes(camera_vmd(b.keys))
    assert vmd_to_bytes(camera_vmd(a.keys)) != vmd_to_bytes(camera_vmd(c.keys))


def test_repeated_music_is_filmed_like_its_first_time(real):
    from gpchoreo.make.camera import MusicCues

    m = real[0]
    grid = BeatGrid.from_bpm(150.0, 0.0, 4, m.duration)   # bars of exactly 48 frames
    repeats = {j: j - 8 for j in range(16, 24)}   # bars 16-23 repeat bars 8-15
    cam = film(m, grid, CameraOptions(seed=2), music=MusicCues(None, repeats))
    bar = 4 * 12  # frames per bar at 150 BPM
    firsts = [s for s in cam.shots if 8 * bar <= s.start < 16 * bar]
    again = [s for s in cam.shots if 16 * bar <= s.start < 24 * bar]
    assert [s.start - 8 * bar for s in again] == [s.start for s in firsts]
    assert [s.kind for s in again] == [s.kind for s in firsts]
    assert all(s.source is not None for s in again)


def test_a_dance_is_filmed_with_its_own_seed_and_audio_start_frame():
    """film_dance without options films the dance as made: a lead-in of 45 frames moves every cut by 45."""
    from gpchoreo.make.camera import film_dance
    from gpchoreo.make.options import DanceOptions
    from gpchoreo.make.pipeline import dance_song
    from gpchoreo.learn.style import load_default_style

    grid = BeatGrid.from_bpm(120.0, 0.5, 4, 40.0)
    dance = dance_song(np.zeros(22050 * 40, dtype=np.float32), 22050, load_default_style(), grid,
                       DanceOptions(seed=5, audio_start_frame=45))
    own = film_dance(dance)
    stated = film_dance(dance, options=CameraOptions(seed=5, audio_start_frame=45))
    ignored = film_dance(dance, options=CameraOptions(seed=5, audio_start_frame=0))
    assert vmd_to_bytes(camera_vmd(own.keys)) == vmd_to_bytes(camera_vmd(stated.keys))
    assert [s.start for s in own.shots] != [s.start for s in ignored.shots]


# ------------------------------------------------------------------------------------------------ commands
def test_camera_command_on_a_real_dance_then_evaluate(capsys, tmp_path):
    out = tmp_path / "cam.vmd"
    rc, _, err = run(capsys, "camera", REAL, "--bpm", 134.6, "--offset", 0.0, "--audio-start-frame", 155, "-o", out,
                     "--seed", 3)
    assert rc == 0, err
    assert "cuts" in err and "wrote" in err
    vmd = read_vmd(out)
    assert len(vmd.camera_keys) > 20 and len(vmd.bone_keys) == 0
    rc, text, err = run(capsys, "evaluate", REAL, "--audio", SONG, "--audio-start-frame", 155, "--bpm", 134.6,
                        "--camera", out, "--json")
    assert rc == 0, err
    doc = json.loads(text)["camera"]["metrics"]
    assert doc["in_frame"] >= 0.99 and doc["cuts"] >= 10


def test_dance_with_a_camera_is_reproducible(capsys, tmp_path):
    import soundfile as sf

    from gpchoreo.io.audio import load_audio

    y, sr = load_audio(SONG)
    song = tmp_path / "song15.wav"
    sf.write(song, y[: 15 * sr], sr)
    for name in ("a", "b"):
        rc, _, err = run(capsys, "dance", song, "-o", tmp_path / f"{name}.vmd", "--bpm", 134.6, "--offset", 0.2,
                         "--camera", tmp_path / f"{name}_cam.vmd", "--seed", 2)
        assert rc == 0, err
    assert (tmp_path / "a_cam.vmd").read_bytes() == (tmp_path / "b_cam.vmd").read_bytes()
    cam = read_vmd(tmp_path / "a_cam.vmd")
    assert len(cam.camera_keys) > 10 and cam.model_name == "カメラ・照明"
    assert len(read_vmd(tmp_path / "a.vmd").camera_keys) == 0   # the dance itself has no camera


@pytest.mark.parametrize("argv, message", [
    (["camera", "missing.vmd", "--bpm", 120, "-o", "{tmp}/c.vmd"], "not found"),
    (["camera", "{cam}", "--bpm", 120, "-o", "{tmp}/c.vmd"], "no bone keys"),
    (["camera", str(REAL), "--bpm", 120, "-o", "{tmp}/c.mp4"], "name it .vmd"),
    (["camera", str(REAL), "--bpm", 120, "-o", str(REAL)], "input"),
    (["camera", str(REAL), "--bpm", 120, "-o", "{tmp}/c.vmd", "--seed", -1], "--seed"),
    (["evaluate", str(REAL), "--audio", str(SONG), "--bpm", 150, "--camera", str(REAL)], "no camera keys"),
    (["evaluate", str(REAL), "--camera", "{cam}"], "--camera needs --audio"),
    (["dance", str(SONG), "-o", "{tmp}/d.vmd", "--camera", "{tmp}/d.vmd"], "same file"),
    (["preview", str(REAL), "-o", "{tmp}/p.png", "--camera", "{cam}"], "--look model"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, tmp_path, argv, message):
    cam = tmp_path / "only_camera.vmd"
    write_vmd(camera_vmd(keys((0, -45.0, (0, 10, 0), (0, 0, 0), 30))), cam)
    before = REAL.read_bytes()
    argv = [str(a).format(tmp=tmp_path, cam=cam) for a in argv]
    rc, _, err = run(capsys, *argv)
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], err
    assert REAL.read_bytes() == before
    assert not (tmp_path / "c.vmd").exists() and not (tmp_path / "d.vmd").exists()


def test_the_page_serves_the_camera_and_exports_it(tmp_path):
    from conftest import PMX
    from gpchoreo.show.viewer import ViewerPage, export, page_files

    cam = tmp_path / "カメラ.vmd"
    write_vmd(camera_vmd(keys((0, -45.0, (0, 10, 0), (0, 0, 0), 30))), cam)
    page = ViewerPage(motion=REAL, model=PMX, camera=cam)
    assert page.config()["camera"] == "files/camera/%E3%82%AB%E3%83%A1%E3%83%A9.vmd"
    assert page_files(page)["files/camera/カメラ.vmd"] == cam.resolve()
    assert ViewerPage(motion=REAL, model=PMX).config()["camera"] is None
    out = export(page, tmp_path / "site")
    assert (out / "files" / "camera" / "カメラ.vmd").read_bytes() == cam.read_bytes()
