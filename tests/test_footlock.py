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


# --------------------------------------------------------------------------- toes (issue 11, round 4)

OLD = dict(toe=False, handback_speed=None, max_offset=None)   # the lock before issue 11, round 4


def _joint(m, name):
    """World positions (n, 3) of one joint by forward kinematics with leg IK (the evaluator's)."""
    from gpchoreo.measure.evaluate import world_positions
    pos, names, _ = world_positions(m)
    return pos[:, names.index(name)]


def _turning_foot(heel_height, pitch, degrees, n=80):
    """Left foot planted for frames 0-39 while it turns by ``degrees`` about the vertical on its
    target, then lifted (40-59) and down again (60-79); the right foot stands still."""
    from gpchoreo.body import quat
    m = Motion.rest(["左足ＩＫ", "右足ＩＫ", "センター"], n)
    f = np.arange(n)
    yaw = np.radians(degrees) * np.clip(f / 39.0, 0, 1)
    m.quaternions[:, 0] = quat.multiply(quat.from_axis_angle([0, 1, 0], yaw),
                                        quat.from_axis_angle([1, 0, 0], np.full(n, pitch)))
    m.positions[:, 0, 1] = heel_height
    air = (f >= 40) & (f < 60)
    m.positions[air, 0, 1] += 2.0 * np.sin(np.pi * (f[air] - 39) / 21)
    return m


def test_a_toe_turning_on_the_floor_is_held_and_the_old_lock_let_it_slide():
    # heel raised 0.8 units, the foot pitched so that the toe touches the floor: a turn on the ball of the foot
    before = _turning_foot(0.8, -0.3706, 60.0)
    toe0 = _joint(before, "左つま先")
    assert np.abs(toe0[:40, 1]).max() < 0.05                       # the toe is on the floor ...
    assert np.linalg.norm(toe0[39, [0, 2]] - toe0[0, [0, 2]]) > 1.5  # ... and swings around the ankle
    old = lock_feet(before.copy(), **OLD)                           # the ankle is in the air: the old lock did nothing
    assert np.array_equal(old.positions, before.positions)
    new = lock_feet(before.copy())
    toe = _joint(new, "左つま先")
    assert np.linalg.norm(toe[2:38, [0, 2]] - toe[2, [0, 2]], axis=1).max() < 0.05   # held (away from the edges)
    ankle = _joint(new, "左足首")
    assert np.linalg.norm(ankle[38, [0, 2]] - ankle[2, [0, 2]]) > 1.5               # the heel pivots around it
    assert np.array_equal(new.quaternions, before.quaternions)       # not flat: the turn itself is kept
    assert np.array_equal(new.positions[:, :, 1], before.positions[:, :, 1])        # heights never change


def test_a_flat_foot_does_not_twist_and_the_turn_is_handed_back_in_the_air():
    from gpchoreo.body import quat
    before = _turning_foot(0.0, 0.0, 40.0)
    new = lock_feet(before.copy())
    for joint in ("左足首", "左つま先"):
        p = _joint(new, joint)
        assert np.linalg.norm(p[2:38, [0, 2]] - p[2, [0, 2]], axis=1).max() < 0.05, joint
    q_new, q_old = new.quaternions[:, 0], before.quaternions[:, 0]
    turn = np.degrees(quat.angle_between(q_new, q_old))
    assert turn[38] > 35                                             # almost all of the 40-degree twist held back
    down = contact_runs(before.positions[:, 0, 1], 30.0)[-1][0]
    assert turn[down] < 1e-6 and np.allclose(new.positions[down:, 0], before.positions[down:, 0])  # lands as the move wants
    assert np.diff(turn[39:down + 1]).max() < 5                      # handed back over the air, no snap
    assert np.abs(np.linalg.norm(q_new, axis=1) - 1).max() < 1e-9
    assert np.array_equal(new.positions[:, 1], before.positions[:, 1])  # the other foot is untouched


def test_a_short_lift_hands_back_at_a_foot_speed_and_no_correction_outgrows_a_foot():
    n = 120
    m = Motion.rest(["左足ＩＫ", "右足ＩＫ", "センター"], n)
    f = np.arange(n)
    m.positions[:, 0, 0] = 6.0 * f / 30                              # skating at 6 units/s all along
    m.positions[f == 40, 0, 1] = 1.0                                 # one frame in the air (frames 39-41 leave the floor)
    before = m.positions.copy()
    old = lock_feet(m.copy(), **OLD)
    new = lock_feet(m.copy())
    v_old = np.abs(np.diff(old.positions[:, 0, 0])) * 30
    v_new = np.abs(np.diff(new.positions[:, 0, 0])) * 30
    assert v_old.max() > 60                                           # the old lock threw the foot 7.6 units back in 4 frames
    assert v_new.max() < 6.0 + 8.0 + 1e-6                            # now: the move's speed plus the hand-back's peak
    shift = np.abs(new.positions[:, 0, 0] - before[:, 0, 0])
    assert shift.max() <= 2.8 + 1e-9 and np.abs(old.positions[:, 0, 0] - before[:, 0, 0]).max() > 6
    held = np.abs(np.diff(new.positions[:10, 0, 0])) * 30
    assert held[1:].max() < 1e-9                                     # still held while the correction is small


def test_generated_dance_feet_slide_less_than_with_the_old_lock_and_stay_above_the_floor():
    from gpchoreo.learn.style import load_default_style
    from gpchoreo.make.options import DanceOptions
    from gpchoreo.make.synth import synthesize
    from gpchoreo.measure.evaluate import evaluate_motion
    from gpchoreo.music.beatgrid import BeatGrid

    grid = BeatGrid.from_bpm(140, offset=0.5, meter=4, duration=40.0)
    raw, _ = synthesize(load_default_style(), grid, 40.0, DanceOptions(seed=2, foot_lock=False))
    old = evaluate_motion(lock_feet(raw.copy(), **OLD), grid, duration=40.0)
    locked = lock_feet(raw.copy())
    new = evaluate_motion(locked, grid, duration=40.0)
    # the built-in style at the time of writing: 3.1 units/s unlocked, 1.9 with the old lock, 0.9 now
    # (real dances: 0.8 - 2.6, benchmarks/studies/feet.py --real)
    assert new["foot_slide_mean"] < 0.6 * old["foot_slide_mean"]
    assert new["foot_slide_mean"] < 1.2
    assert new["pfc"] < old["pfc"]
    assert new["foot_below_floor"] == 0.0
    assert np.array_equal(locked.positions[:, :, 1], raw.positions[:, :, 1])
