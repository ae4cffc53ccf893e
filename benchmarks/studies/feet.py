"""Foot skating, split by foot point: which part of a planted foot slides, with each foot lock.

Generates dances with the leave-WAVEFILE-out style of ``benchmarks/quality.py`` (cached in ``out/``)
for tuning songs that are not in the quality table (``songs_more``: one per ballroom genre), applies
each variant of :func:`gpchoreo.make.footlock.lock_feet` to the same unlocked motion, and prints
per variant the means over songs and seeds of :func:`gpchoreo.measure.evaluate.evaluate_motion`'s
foot metrics (planted-foot slide, PFC, feet below the floor), energy and join smoothness, and
the slide of the ankle (足首) and the toe (つま先) separately. ``--real`` prints the same split
for real dances (the tuning set: galaxias, magic_of_xyz, kimiiro, kiss_me_aishiteru).

Variants: ``off`` (no lock), ``ankle`` (the lock before issue 11, round 4: the 足ＩＫ target held
while the ankle is planted), ``toe`` (the toe held too, flat feet kept from turning), ``toe+limits``
(the default: and a foot is held at most ``MAX_OFFSET`` from where the move puts it, and handed
back in the air no faster than ``HANDBACK_SPEED``). ``offset_p99`` is how far the lock moved the
foot targets (units, 99th percentile) and ``added_speed`` the largest speed it added to them from one
frame to the next (units/s): a lock that throws a foot back in one frame shows there; ``unreached``
the share of frames where a held foot is out of the leg's reach (the ankle misses its IK target).

Run: python benchmarks/studies/feet.py [--songs ballroom_C_1,...] [--seeds 0,1] [--real]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[1]))  # benchmarks/
import quality as Q  # noqa: E402  (the cached style and the data paths)

TUNING_SONGS = ["ballroom_C_1", "ballroom_R_1", "ballroom_T_2", "ballroom_W_11"]
TUNING_DANCES = ["galaxias", "magic_of_xyz", "kimiiro", "kiss_me_aishiteru"]
VARIANTS = {
    "off": None,
    "ankle": dict(toe=False, handback_speed=None, max_offset=None),
    "toe": dict(toe=True, handback_speed=None, max_offset=None),
    "toe+limits": {},
}
KEYS = ["foot_slide_mean", "pfc", "foot_below_floor", "foot_planted", "energy", "accel_ratio_p99",
        "beat_align"]


def point_slides(motion) -> dict:
    """Mean horizontal speed (units/s) of planted ankles and of planted toes, both feet pooled,
    with the evaluator's contact test on the world joints (standard skeleton)."""
    from gpchoreo.measure.evaluate import FEET, world_positions

    pos, names, sk = world_positions(motion)
    out = {}
    for k, part in enumerate(("ankle", "toe")):
        speeds = []
        for foot in FEET:
            j = names.index(foot[k])
            rel = pos[:, j, 1] - sk.rest_positions[sk.index(foot[k]), 1]
            vel = np.gradient(pos[:, j], axis=0) * motion.fps
            planted = (np.abs(rel) < 0.5) & (np.abs(vel[:, 1]) < 2.0)
            speeds.append(np.linalg.norm(vel[planted][:, [0, 2]], axis=1))
        s = np.concatenate(speeds)
        out[f"{part}_slide"] = float(s.mean()) if s.size else 0.0
    return out


def lock_effect(raw, locked) -> dict:
    """How far the lock moved the foot IK targets (``offset_p99``, units, horizontal), the
    largest speed it added to them from one frame to the next (``added_speed``, units/s), and
    the share of (frame, foot) samples where the leg does not reach its target: the ankle more
    than 0.2 units from it after IK (``unreached``; standard skeleton)."""
    from gpchoreo.body.kinematics import forward_kinematics
    from gpchoreo.body.skeleton import standard_skeleton

    ik = [raw.bone_index(n) for n in ("左足ＩＫ", "右足ＩＫ")]
    off = np.linalg.norm(locked.positions[:, ik][..., [0, 2]] - raw.positions[:, ik][..., [0, 2]], axis=-1)
    step = [np.linalg.norm(np.diff(m.positions[:, ik], axis=0), axis=2) for m in (raw, locked)]
    sk = standard_skeleton()
    world, _ = forward_kinematics(locked, sk, ik=True)
    miss = [np.linalg.norm(world[:, sk.index(f"{s}足首")] - world[:, sk.index(f"{s}足ＩＫ")], axis=1) for s in "左右"]
    return {"offset_p99": float(np.percentile(off, 99)), "added_speed": float((step[1] - step[0]).max() * raw.fps),
            "unreached": float(np.mean(np.concatenate(miss) > 0.2))}


def generated(song_names, seeds):
    from gpchoreo.io.audio import load_audio
    from gpchoreo.make.footlock import lock_feet
    from gpchoreo.make.options import DanceOptions
    from gpchoreo.make.synth import synthesize
    from gpchoreo.measure.evaluate import evaluate_motion
    from gpchoreo.music.tracking import track_beats

    style = Q.cached_style()
    rows = {v: [] for v in VARIANTS}
    for name in song_names:
        path = Q.DATA / "songs_more" / f"{name}.mp3"
        samples, sr = load_audio(path)
        duration = len(samples) / sr
        grid = track_beats(samples, sr, name=str(path))
        for seed in seeds:
            raw, _ = synthesize(style, grid, duration, DanceOptions(seed=seed, foot_lock=False))
            for variant, kw in VARIANTS.items():
                m = raw.copy() if kw is None else lock_feet(raw.copy(), **kw)
                r = evaluate_motion(m, grid, 0, duration=duration)
                r.update(point_slides(m))
                r.update(lock_effect(raw, m))
                rows[variant].append(r)
    return rows


def real(dances):
    from gpchoreo.learn.corpus import load_manifest
    from gpchoreo.measure.baselines import real_dance
    from gpchoreo.measure.evaluate import _feet, world_positions
    from gpchoreo.measure import motion_metrics

    entries = {e.dance_id: e for e in load_manifest(Q.DATA / "corpus.toml")}
    for d in dances:
        m = real_dance(entries[d].motion)
        pos, names, sk = world_positions(m)
        groups, heights, hip = _feet(names, sk)
        fc = motion_metrics.foot_contact(pos, m.fps, groups, foot_heights=heights, hip_index=hip)
        ps = point_slides(m)
        print(f"real {d:<18} slide {fc['slide_speed_mean']:.2f}  ankle {ps['ankle_slide']:.2f}  "
              f"toe {ps['toe_slide']:.2f}  PFC {fc['pfc']:.2f}  planted {fc['planted_share']:.2f}  "
              f"below {fc['below_floor_share']:.3f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--songs", default=",".join(TUNING_SONGS), help="songs_more names")
    ap.add_argument("--seeds", default="0,1")
    ap.add_argument("--real", action="store_true", help="also the real tuning dances")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    if args.real:
        real(TUNING_DANCES)
    songs = [s for s in args.songs.split(",") if s]
    seeds = [int(s) for s in args.seeds.split(",")]
    rows = generated(songs, seeds)
    cols = KEYS + ["ankle_slide", "toe_slide", "offset_p99", "added_speed", "unreached"]
    print(f"generated: {len(songs)} songs x seeds {seeds}, means")
    print(f"{'variant':<10}" + "".join(f"{c[:14]:>16}" for c in cols))
    for variant, rs in rows.items():
        print(f"{variant:<10}" + "".join(f"{np.mean([r[c] for r in rs]):>16.3f}" for c in cols))
    worst = {v: max(r["foot_slide_mean"] for r in rs) for v, rs in rows.items()}
    print("worst dance's slide: " + ", ".join(f"{v} {w:.2f}" for v, w in worst.items()))
    print(f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
