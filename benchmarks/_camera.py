"""What a camera costs on top of a 4-minute dance, and how `gpchoreo camera` films real dances.

    python benchmarks/outputs.py --part camera            # the cost: seconds of film_dance for a 240-s dance (<= 2 s)
    python benchmarks/outputs.py --part camera --table    # the README's table: real dances filmed by `gpchoreo camera`

(A helper of ``benchmarks/outputs.py``, which runs it; benchmarks/ keeps one top-level script per README group.)

The cost: the WAVEFILE song (90 s) looped to 240 s is danced once with the built-in style (``dance_song``, not
timed), then :func:`gpchoreo.make.camera.film_dance` (forward kinematics with leg IK, the shot plan, the framing
of every shot through MMD's camera curves) is timed, best of 3.

The table: each real dance is filmed by the command itself (``gpchoreo camera DANCE.vmd -o CAMERA.vmd``; WAVEFILE
with ``--audio`` and ``--audio-start-frame 155``, the others on the grid estimated from the motion, as
``gpchoreo beats DANCE.vmd`` finds it), then the camera's statistics (``measure/camera.py``) are taken against
that grid and in_frame over the dance posed on the standard skeleton. None of these dances was used to tune the
planner (it was tuned on three songs_more songs danced by gpchoreo: ballroom_C_1, ballroom_R_6, ballroom_W_4).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import DATA, WAVEFILE_SONG, WAVEFILE_START  # noqa: E402

DANCES = [
    ("wavefile", "dances/wavefile/wavefile_lat.vmd", ["--audio", str(WAVEFILE_SONG),
                                                      "--audio-start-frame", str(WAVEFILE_START)]),
    ("galaxias", "dances/galaxias/galaxias_miku_v2.vmd", []),
    ("magic_of_xyz", "dances/magic_of_xyz/magic_of_xyz.vmd", []),
    ("suki_yuki_maji_magic", "dances/suki_yuki_maji_magic/suki_yuki_maji_magic.vmd", []),
    ("rough", "dances/rough/GFRIEND_Rough.vmd", []),
    ("roly_poly", "dances/roly_poly/Roly poly.vmd", []),
    ("tokino_kakera", "dances/tokino_kakera/tokino_kakera.vmd", []),
    ("glass_bead", "dances/glass_bead/Glass Bead - Motion [LadieAlien].vmd", []),
    ("kimiiro", "dances/kimiiro/motion_large.vmd", []),
    ("tricolor", "dances/tricolor/tricolor-motion-yyb-miku-default.vmd", []),
]


def cost(repeats: int = 3) -> None:
    from gpchoreo.io.audio import load_audio
    from gpchoreo.learn.style import load_default_style
    from gpchoreo.make.camera import CameraOptions, film_dance
    from gpchoreo.make.options import DanceOptions
    from gpchoreo.make.pipeline import dance_song
    from gpchoreo.music.grid_options import grid_for_song

    y, sr = load_audio(WAVEFILE_SONG)
    y = np.tile(y, int(np.ceil(240 * sr / len(y))))[: 240 * sr]
    grid = grid_for_song("wavefile x 2.7", None, samples=y, sr=sr)
    t0 = time.perf_counter()
    dance = dance_song(y, sr, load_default_style(), grid, DanceOptions(seed=0))
    t_dance = time.perf_counter() - t0
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        cam = film_dance(dance, y, sr, CameraOptions(seed=0))
        best = min(best, time.perf_counter() - t0)
    print(f"240-s dance: {dance.motion.n_frames} frames, made in {t_dance:.1f} s")
    print(f"camera on top: {best:.2f} s (best of {repeats}; target <= 2 s), {len(cam.keys)} keys, "
          f"{len(cam.shots)} shots")


def table() -> None:
    from gpchoreo.body.motion import load_motion
    from gpchoreo.body.kinematics import forward_kinematics
    from gpchoreo.body.skeleton import standard_skeleton
    from gpchoreo.cli import build_parser
    from gpchoreo.commands.camera import camera_grid
    from gpchoreo.io.audio import load_audio
    from gpchoreo.io.vmd import read_vmd
    from gpchoreo.measure.camera import IN_FRAME_BONES, camera_statistics

    from gpchoreo.io import progress

    progress.QUIET = True
    sk = standard_skeleton()
    names = [n for n in IN_FRAME_BONES if n in sk]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, rel, extra in DANCES:
            path = DATA / rel
            out = Path(tmp) / f"{name}_camera.vmd"
            args = build_parser().parse_args(["-q", "camera", str(path), "-o", str(out), *extra])
            assert args.func(args) == 0
            motion = load_motion(path)
            samples, sr = load_audio(args.audio) if args.audio else (None, None)
            grid = camera_grid(args, motion, samples, sr)
            world, _ = forward_kinematics(motion, sk)
            st = camera_statistics(read_vmd(out).camera_keys, grid, args.audio_start_frame,
                                   world[:, [sk.index(n) for n in names]], names)
            rows.append((name, motion.duration, grid.tempo, st))
    print("| dance | s | BPM | keys | cuts | median shot s (bars) | p10-p90 s | on beat (chance) | "
          "on downbeat (chance) | fov | in_frame | head |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, dur, bpm, s in rows:
        print(f"| {name} | {dur:.0f} | {bpm:.0f} | {s['keys']} | {s['cuts']} | {s['shot_median_s']:.2f} "
              f"({s['shot_median_bars']:.2f}) | {s['shot_p10_s']:.2f}-{s['shot_p90_s']:.2f} | "
              f"{100 * s['cuts_on_beat']:.0f} % ({100 * s['cuts_on_beat_chance']:.0f} %) | "
              f"{100 * s['cuts_on_downbeat']:.0f} % ({100 * s['cuts_on_downbeat_chance']:.0f} %) | "
              f"{s['fov_min']}-{s['fov_max']} | {s['in_frame']:.3f} | {s['head_in_frame']:.3f} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--table", action="store_true", help="the real-dance statistics instead of the cost")
    a = ap.parse_args(argv)
    table() if a.table else cost()
    return 0


if __name__ == "__main__":
    sys.exit(main())
