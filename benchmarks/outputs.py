"""What a dance carries around the body: the stage figures (issue 28), per song, with the cases that miss; the
camera's cost and its statistics on real dances (issue 24, ``--part camera``, from ``benchmarks/_camera.py``).

Makes: README, "A dancer who uses the stage": the table of the hips' span, turned-away share, head p5, path and
planted-foot speed on the songs nobody tuned on (and on the tuning songs, apart), the cases outside each target,
``--in-place`` spans, and the cost of travel against a dance on the spot.

::

    python benchmarks/outputs.py --part stage                 # REPORT songs, seeds 0-2
    python benchmarks/outputs.py --part stage --set tune      # the songs the stage constants were tuned on
    python benchmarks/outputs.py --part stage --plot docs/stage_paths.png --seeds 0   # + README's path picture
    python benchmarks/outputs.py --part camera            # README "Filming a dance": a 4-minute camera's cost
    python benchmarks/outputs.py --part camera --table    # ... and the table of real dances filmed by it

Grids are madmom's reference grids (``../shared/data/reference_beats``), so the figures measure the dance, not the
beat tracker. Figures are measured as the issue defines them: forward kinematics on つみ式みくさんv4, the hips are
下半身, after the first 5 s.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import DATA  # noqa: E402

#: The songs the stage constants (STAGE_ROOM, SWAY, FREE_SHARE, the habit weight) were tuned on.
TUNE = ["songs/wavefile_short.mp3", "songs_more/ballroom_C_3.mp3", "songs_more/ballroom_T_2.mp3",
        "songs_more/ballroom_W_5.mp3", "songs_more/vibe_ace.ogg", "songs_more/choice_drum_bass.ogg",
        "songs_more/brahms_hungarian_dance_5.ogg"]
#: Never looked at while tuning.
REPORT = ["songs_more/ballroom_C_1.mp3", "songs_more/ballroom_R_1.mp3", "songs_more/ballroom_R_6.mp3",
          "songs_more/ballroom_R_7.mp3", "songs_more/ballroom_R_8.mp3", "songs_more/ballroom_W_4.mp3",
          "songs_more/ballroom_W_6.mp3", "songs_more/ballroom_W_11.mp3", "songs_more/ballroom_W_15.mp3",
          "songs_more/ballroom_W_17.mp3", "songs_more/ballroom_W_21.mp3"]
#: Issue 28's targets, checked on songs of at least a minute.
TARGETS = {"span_x": (12.0, None), "span_z": (9.0, None), "turned_away": (0.08, 0.35), "head_p5": (None, 14.0),
           "foot_slide": (None, 1.2)}


def reference_beats(song: str) -> Path:
    stem = song.replace("/", "__").rsplit(".", 1)[0]
    return DATA / "reference_beats" / f"{stem}.beats"


def stage_part(songs: list[str], seeds: list[int]) -> None:
    from gpchoreo.body.skeleton import load_skeleton
    from gpchoreo.body.stage import motion_stage_measures
    from gpchoreo.io.audio import load_audio
    from gpchoreo.learn.style import load_default_style
    from gpchoreo.make.options import DanceOptions
    from gpchoreo.make.pipeline import dance_song
    from gpchoreo.make.stage import style_dance_figures, style_stage
    from gpchoreo.measure.evaluate import evaluate_motion
    from gpchoreo.music.beatgrid import read_grid

    from dataclasses import replace

    sk = load_skeleton(DATA / "models" / "tsumi_miku_v4" / "tsumi_miku_v4.pmx")
    style = load_default_style()
    # the same moves without their travel: the dance as it was before issue 28 (for the feet's "before")
    before = replace(style, member_travel=np.zeros_like(style.member_travel))
    dancers = style_dance_figures(style)
    print(f"built-in style: stage {'x'.join(f'{v:.1f}' for v in style_stage(style))} units; its dancers (median): "
          + ", ".join(f"{k} {np.median([d[k] for d in dancers]):.2f}" for k in ("span_x", "span_z", "turned_away",
                                                                                   "head_p5")))
    print(f"{'song':24s} {'s':>4s} seed {'span_x':>7s} {'span_z':>7s} {'turned':>7s} {'head_p5':>8s} {'path':>7s} "
          f"{'slide':>6s} {'before':>6s} {'in-place x/z':>13s} {'t travel/still':>15s}")
    rows = []
    for song in songs:
        y, sr = load_audio(DATA / song)
        grid = read_grid(reference_beats(song))
        for seed in seeds:
            t0 = time.perf_counter()
            d = dance_song(y, sr, style, grid, DanceOptions(seed=seed))
            t1 = time.perf_counter()
            still = dance_song(y, sr, style, grid, DanceOptions(seed=seed, in_place=True))
            t2 = time.perf_counter()
            fig = motion_stage_measures(d.motion, sk)
            fig["foot_slide"] = evaluate_motion(d.motion, d.grid, skeleton=sk,
                                                duration=len(y) / sr)["foot_slide_mean"]
            spot = motion_stage_measures(still.motion, sk)
            old = dance_song(y, sr, before, grid, DanceOptions(seed=seed))
            fig["slide_before"] = evaluate_motion(old.motion, old.grid, skeleton=sk,
                                                  duration=len(y) / sr)["foot_slide_mean"]
            fig.update(seconds=len(y) / sr, spot_x=spot["span_x"], spot_z=spot["span_z"], cost=(t1 - t0) / (t2 - t1))
            rows.append((song, seed, fig))
            print(f"{Path(song).stem[:24]:24s} {fig['seconds']:4.0f} {seed:4d} {fig['span_x']:7.2f} {fig['span_z']:7.2f} "
                  f"{fig['turned_away']:7.2f} {fig['head_p5']:8.2f} {fig['path']:7.1f} {fig['foot_slide']:6.2f} "
                  f"{fig['slide_before']:6.2f} "
                  f"{spot['span_x']:6.2f}/{spot['span_z']:5.2f} {fig['cost']:15.2f}", flush=True)
    long = [r for r in rows if r[2]["seconds"] >= 60]
    print(f"\n{len(long)} dances of songs of at least a minute; outside each target:")
    for key, (lo, hi) in TARGETS.items():
        bad = [r for r in long if (lo is not None and r[2][key] < lo) or (hi is not None and r[2][key] > hi)]
        vals = np.array([r[2][key] for r in long])
        print(f"  {key:12s} target {'' if lo is None else f'>= {lo}'}{' and ' if lo is not None and hi is not None else ''}"
              f"{'' if hi is None else f'<= {hi}'}: {len(bad)} of {len(long)} miss (median {np.median(vals):.2f}, "
              f"range {vals.min():.2f}-{vals.max():.2f})")
    d_slide = np.array([r[2]["foot_slide"] - r[2]["slide_before"] for r in long])
    print(f"  planted-foot speed, travel minus the same moves on the spot: median {np.median(d_slide):+.2f}, "
          f"range {d_slide.min():+.2f} to {d_slide.max():+.2f} units/s; before, "
          f"{sum(r[2]['slide_before'] > 1.2 for r in long)} of {len(long)} were over 1.2")
    spots = np.array([[r[2]["spot_x"], r[2]["spot_z"]] for r in rows])
    print(f"  --in-place: hips' span at most {spots.max():.2f} units (target < 3); "
          f"travel costs {np.median([r[2]['cost'] for r in rows]):.2f}x a dance on the spot (median)")


def plot_paths(png: Path) -> None:
    """The hips' path seen from above: a built-in-style dance and the real WAVEFILE dance for WAVEFILE's song."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gpchoreo.body.kinematics import forward_kinematics
    from gpchoreo.body.motion import load_motion
    from gpchoreo.body.skeleton import load_skeleton
    from gpchoreo.io.audio import load_audio
    from gpchoreo.learn.style import load_default_style
    from gpchoreo.make.options import DanceOptions
    from gpchoreo.make.pipeline import dance_song
    from gpchoreo.make.stage import style_stage
    from gpchoreo.music.beatgrid import read_grid

    sk = load_skeleton(DATA / "models" / "tsumi_miku_v4" / "tsumi_miku_v4.pmx")
    song = "songs/wavefile_short.mp3"
    y, sr = load_audio(DATA / song)
    style = load_default_style()
    ours = dance_song(y, sr, style, read_grid(reference_beats(song)), DanceOptions(seed=0, audio_start_frame=155))
    still = dance_song(y, sr, style, read_grid(reference_beats(song)),
                       DanceOptions(seed=0, audio_start_frame=155, in_place=True))
    real = load_motion(DATA / "dances" / "wavefile" / "wavefile_v2.vmd")
    fig, axes = plt.subplots(1, 3, figsize=(12, 4.4), sharex=True, sharey=True)
    w, d = style_stage(style)
    for ax, (title, m) in zip(axes, [("gpchoreo (built-in style)", ours.motion), ("gpchoreo --in-place", still.motion),
                                     ("the real WAVEFILE dance", real)]):
        pos, _ = forward_kinematics(m, sk, ik=False)
        hips = pos[150:, sk.index("下半身")]
        ax.plot(hips[:, 0], hips[:, 2], lw=0.7)
        ax.plot(hips[0, 0], hips[0, 2], "o", color="green")
        ax.add_patch(plt.Rectangle((-w / 2, -d / 2), w, d, fill=False, ls="--", color="gray"))
        ax.set_title(title, fontsize=10)
        ax.set_aspect("equal")
        ax.set_xlabel("x (units; the camera looks from -z)")
    axes[0].set_ylabel("z (units)")
    fig.suptitle("The hips' path from above, WAVEFILE's song after the first 5 s (dashed: the default stage)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(png, dpi=80)
    print(f"wrote {png}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=("stage", "camera"), default="stage")
    ap.add_argument("--table", action="store_true", help="--part camera: the real-dance table instead of the cost")
    ap.add_argument("--set", choices=("report", "tune"), default="report")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--plot", metavar="PNG", type=Path, help="also draw the hips' paths (README picture)")
    args = ap.parse_args(argv)
    if args.part == "camera":
        import _camera
        return _camera.main(["--table"] if args.table else [])
    if args.plot:
        plot_paths(args.plot)
    seeds = [int(s) for s in args.seeds.split(",")]
    stage_part(REPORT if args.set == "report" else TUNE, seeds)
    return 0


if __name__ == "__main__":
    sys.exit(main())
