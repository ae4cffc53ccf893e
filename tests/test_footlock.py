import numpy as np

from gpchoreo.make.footlock import contact_runs, lock_feet
from gpchoreo.body.motion import Motion


def _motion(n=90):
    m = Motion.rest(["左足ＩＫ", "右足ＩＫ", "センター"], n)
    t = np.arange(n) / 30
    # left foot: planted (y = 0) for frames 0-29 while sliding 3 units/s in X, lifted 30-59, planted again 60-89
    y = np.where((np.arange(n) >= 30) & (np.arange(n) < 60), 2.0 * np.sin(np.pi * (np.arange(n) - 30) / 30), 0.0)
    m.positions[:, 0, 0] = 3.0 * t
    m.positions[:, 0, 1] = y
    # right foot: always in the air
    m.positions[:, 1, 1] = 3.0
    m.positions[:, 1, 2] = np.sin(t)
    return m


def test_contact_runs_find_the_planted_frames():
    m = _motion()
    runs = contact_runs(m.positions[:, 0, 1], 30.0)
    assert runs[0][0] == 0 and 28 <= runs[0][1] <= 31
    assert runs[-1][1] == 90 and 59 <= runs[-1][0] <= 62
    assert contact_runs(m.positions[:, 1, 1], 30.0) == []


def test_planted_feet_stop_sliding_and_swinging_feet_keep_their_path():
    m = _motion()
    before = m.positions.copy()
    lock_feet(m)
    x = m.positions[:, 0, 0]
    a, b = contact_runs(before[:, 0, 1], 30.0)[0]
    v = np.diff(x) * 30
    assert np.all(np.abs(v[a + 1:b - 2]) < 1e-9)         # held while planted (away from the soft edges)
    assert np.abs(v[a:b - 1]).max() < 3.0                # and never faster than the original slide
    c, d = contact_runs(before[:, 0, 1], 30.0)[1]
    assert np.isclose(x[c], before[c, 0, 0])             # lands where the move puts the next step
    # landing decelerates over the soft edge instead of stopping dead (3.25 units/s to 0 in one frame)
    assert np.abs(np.diff(v)).max() < 3.0
    m2 = _motion()
    lock_feet(m2, edge_frames=4)
    v2 = np.diff(m2.positions[:, 0, 0]) * 30
    assert np.abs(np.diff(v2)).max() < np.abs(np.diff(v)).max()   # wider edges, gentler landing
    assert np.array_equal(m.positions[:, 1], before[:, 1])  # a foot in the air is untouched
    assert np.array_equal(m.positions[:, :, 1], before[:, :, 1])  # heights never change
