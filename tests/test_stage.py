"""A dancer who uses the stage (issue 28): the stage figures, travel along a bounded path, turns and levels as the
style's dancers do, no moonwalk, --in-place, and styles without travel."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import DATA
from gpchoreo.body.stage import KEYS, hips_yaw, motion_stage_measures, stage_measures
from gpchoreo.errors import ParameterError
from gpchoreo.io.audio import load_audio
from gpchoreo.learn.style import load_default_style, load_style, save_style
from gpchoreo.make.options import DanceOptions
from gpchoreo.make.pipeline import dance_song
from gpchoreo.make.stage import StageLimits, parse_stage, stage_path, style_dance_figures, style_stage
from gpchoreo.music.beatgrid import read_grid

SONG = DATA / "songs_more" / "ballroom_C_1.mp3"      # not tuned on (docs/stage.md)
BEATS = DATA / "reference_beats" / "songs_more__ballroom_C_1.beats"


@pytest.fixture(scope="module")
def song():
    y, sr = load_audio(SONG)
    return y, sr, read_grid(BEATS)


@pytest.fixture(scope="module")
def old_style(tmp_path_factory):
    """The built-in style as a file from before travel: without member_travel."""
    import zipfile

    tmp = tmp_path_factory.mktemp("old_style")
    src = tmp / "new.npz"
    save_style(load_default_style(), src)
    old = tmp / "old.npz"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(old, "w") as zout:
        for item in zin.infolist():
            if item.filename != "member_travel.npy":
                zout.writestr(item, zin.read(item.filename))
    return load_style(old)


@pytest.fixture(scope="module")
def travelling(song):
    y, sr, grid = song
    return dance_song(y, sr, load_default_style(), grid, DanceOptions(seed=0))


def test_the_stage_figures_of_a_made_up_walk():
    fps, n = 30.0, 600
    names = ["センター", "下半身", "頭"]
    t = np.arange(n) / fps
    pos = np.zeros((n, 3, 3))
    pos[:, 1, 0] = np.where(t < 5, 0.0, 4.0 * np.sin(t))         # hips sway ±4 across after the lead-in
    pos[:, 1, 2] = np.where(t < 5, 0.0, t - 5.0)                  # and walk 15 units back
    pos[:, 2, 1] = 15.0 - (np.arange(n) % 20 == 0) * 3.0           # the head dips to 12 on every 20th frame
    yaw = np.where(t >= 15.0, 90.0, 0.0)                          # turned sideways for the last 5 s
    rot = np.zeros((n, 3, 4))
    rot[..., 3] = 1.0
    rot[:, 1] = Rotation.from_euler("y", yaw[:, None], degrees=True).as_quat()   # scipy: (x, y, z, w) like VMD
    fig = stage_measures(pos, rot, names, fps)
    hips = pos[150:, 1]
    assert fig["span_x"] == pytest.approx(np.ptp(hips[:, 0]))
    assert fig["span_z"] == pytest.approx(15.0 - 1 / fps, abs=1e-9)
    assert fig["turned_away"] == pytest.approx(150 / 450)
    assert fig["head_p5"] == pytest.approx(np.percentile(pos[150:, 2, 1], 5))
    assert fig["path"] == pytest.approx(np.sum(np.hypot(np.diff(hips[:, 0]), np.diff(hips[:, 2]))))


def test_hips_yaw_agrees_with_scipy_on_random_rotations():
    q = Rotation.random(500, random_state=3)
    fwd = q.apply([0.0, 0.0, -1.0])
    want = np.degrees(np.arctan2(fwd[:, 0], -fwd[:, 2]))
    np.testing.assert_allclose(hips_yaw(q.as_quat()), want, atol=1e-9)


def test_the_dance_travels_across_the_stage_and_stays_on_it(travelling):
    fig = motion_stage_measures(travelling.motion)
    assert fig["span_x"] >= 10.0 and fig["span_z"] >= 7.0, fig
    w, d = style_stage(load_default_style())
    assert fig["span_x"] <= w and fig["span_z"] <= d, (fig, w, d)
    # no sudden jumps across the stage: the hips move at most a unit a frame (30 units/s)
    from gpchoreo.body.kinematics import forward_kinematics
    from gpchoreo.body.skeleton import standard_skeleton

    sk = standard_skeleton()
    pos, _ = forward_kinematics(travelling.motion, sk, ik=False)
    hips = pos[:, sk.index("下半身")]
    assert np.max(np.linalg.norm(np.diff(hips[:, [0, 2]], axis=0), axis=1)) < 1.0


def test_the_path_is_the_members_own_travel_continuous_at_every_downbeat():
    style = load_default_style()
    members = np.array([5, 17, 40, 41, 200, 201, 202])
    travel, offsets = stage_path(style, members)
    cols = list(style.encoder().columns_)
    cx = cols.index(("センター", "pos", "x"))
    np.testing.assert_allclose(travel, style.member_travel[members])
    # each bar ends where the next starts: mean + half its travel = next mean - half the next travel
    np.testing.assert_allclose(offsets[:-1, cx] + 0.5 * travel[:-1, cx], offsets[1:, cx] - 0.5 * travel[1:, cx],
                               atol=1e-12)
    assert offsets[0, cx] - 0.5 * travel[0, cx] == pytest.approx(0.0)


def test_travel_does_not_slide_the_planted_feet(song, travelling, old_style):
    """Planted feet slide no faster than on the spot (the same moves without their travel): no moonwalk."""
    from gpchoreo.measure.evaluate import evaluate_motion

    y, sr, grid = song
    still = dance_song(y, sr, old_style, grid, DanceOptions(seed=0))
    moving = evaluate_motion(travelling.motion, travelling.grid, duration=len(y) / sr)
    spot = evaluate_motion(still.motion, still.grid, duration=len(y) / sr)
    assert moving["foot_slide_mean"] <= 1.2, moving["foot_slide_mean"]
    assert moving["foot_slide_mean"] <= spot["foot_slide_mean"] + 0.15


def test_in_place_keeps_to_one_spot(song):
    y, sr, grid = song
    d = dance_song(y, sr, load_default_style(), grid, DanceOptions(seed=1, in_place=True))
    fig = motion_stage_measures(d.motion)
    assert fig["span_x"] < 3.0 and fig["span_z"] < 3.0, fig
    assert d.plan.travel is None


def test_a_style_without_travel_dances_on_the_spot(song, old_style):
    """A style file from before travel (no member_travel) still loads, and its dance does not travel."""
    assert not np.any(old_style.member_travel)
    y, sr, grid = song
    d = dance_song(y, sr, old_style, grid, DanceOptions(seed=0))
    assert d.plan.travel is None
    assert motion_stage_measures(d.motion)["span_x"] < 8.0


def test_a_style_trained_on_a_dancer_on_the_spot_stays_there(tmp_path):
    """tokino_kakera's dancer stays within 3 x 2 units: a style of it dances within 1.5x of that."""
    from gpchoreo.body.motion import load_motion
    from gpchoreo.learn.corpus import collect_entries
    from gpchoreo.learn.training import train_style

    vmd = next((DATA / "dances" / "tokino_kakera").glob("*.vmd"))
    style, _ = train_style(collect_entries([vmd]), seed=0)
    real = style_dance_figures(style)[0]
    real_fk = motion_stage_measures(load_motion(vmd))
    assert real["span_x"] == pytest.approx(real_fk["span_x"], abs=1e-3)
    y, sr = load_audio(SONG)
    d = dance_song(y, sr, style, read_grid(BEATS), DanceOptions(seed=0))
    fig = motion_stage_measures(d.motion)
    assert fig["span_x"] <= 1.5 * real["span_x"] and fig["span_z"] <= 1.5 * real["span_z"], (fig, real)


def test_turns_and_levels_follow_the_style(travelling):
    fig = motion_stage_measures(travelling.motion)
    dancers = style_dance_figures(load_default_style())
    assert 0.08 <= fig["turned_away"] <= 0.35, fig
    assert fig["head_p5"] <= max(d["head_p5"] for d in dancers)


def test_the_built_in_style_stores_its_dancers_stage_figures():
    dancers = style_dance_figures(load_default_style())
    assert len(dancers) >= 5 and all(set(KEYS) <= set(d) for d in dancers)


def test_stage_options_are_checked():
    assert parse_stage("24x16") == (24.0, 16.0) and parse_stage("10×8") == (10.0, 8.0)
    for bad in ("24", "x", "0x5", "-3x4", "nanx3", "1e9x4"):
        with pytest.raises(ParameterError, match="--stage"):
            parse_stage(bad)
    with pytest.raises(ParameterError, match="--in-place"):
        DanceOptions(stage=(10.0, 8.0), in_place=True)
    lim = StageLimits(20.0, 10.0)
    assert lim.cost(np.array([[0.0, 0.0], [5.9, 2.9]])).tolist() == [0.0, 0.0]
    assert lim.cost(np.array([[9.0, 0.0]]))[0] > lim.cost(np.array([[7.0, 0.0]]))[0] > 0


def test_stage_on_the_command_line(tmp_path):
    out = tmp_path / "d.vmd"
    r = subprocess.run([sys.executable, "-m", "gpchoreo", "-q", "dance", str(SONG), "-o", str(out),
                        "--stage", "12x", "--beats", str(BEATS)], capture_output=True, text=True)
    assert r.returncode == 2 and "--stage" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_evaluate_sets_the_dance_beside_its_style_and_a_real_dance(tmp_path, travelling):
    import json

    vmd = tmp_path / "d.vmd"
    travelling.motion.to_vmd(vmd)
    ref = DATA / "dances" / "wavefile" / "wavefile_v2.vmd"
    r = subprocess.run([sys.executable, "-m", "gpchoreo", "evaluate", str(vmd), "--audio", str(SONG),
                        "--beats", str(BEATS), "--ref", str(ref), "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    stage = json.loads(r.stdout)["stage"]
    assert set(stage) == {"dance", "style_dancers", "ref"}
    assert stage["ref"]["span_z"] == pytest.approx(14.80, abs=0.05)      # WAVEFILE's real dancer
    assert stage["dance"]["span_x"] == pytest.approx(motion_stage_measures(travelling.motion)["span_x"], rel=1e-6)


def test_a_training_dances_stage_figures_read_its_ik_kinematics_to_the_same_bits():
    """A training task computes one forward kinematics (with the leg IK, for its grid) and reads the stage
    figures from it: the hips and the head hang above the IK, so they are the figures without it."""
    from gpchoreo.body.kinematics import forward_kinematics
    from gpchoreo.body.motion import load_motion
    from gpchoreo.body.skeleton import standard_skeleton
    from gpchoreo.learn.motion_bars import dance_stage_figures

    for path in sorted((DATA / "dances").glob("*/*.vmd"))[:6]:
        motion = load_motion(path)
        assert dance_stage_figures(motion, forward_kinematics(motion, standard_skeleton())) == \
            dance_stage_figures(motion), path.name


def test_the_stage_figures_do_not_need_the_leg_ik():
    """motion_stage_measures skips the leg IK by default: on a real dance it changes none of the figures."""
    from gpchoreo.body.motion import load_motion

    m = load_motion(DATA / "dances" / "wavefile" / "wavefile_lat.vmd")
    assert motion_stage_measures(m) == motion_stage_measures(m, ik=True)
