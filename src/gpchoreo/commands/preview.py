"""``gpchoreo preview DANCE.vmd -o out.mp4|.gif|.png``: a stick-figure preview of a dance."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..errors import InvalidFileError, ParameterError
from ..progress import info

VMD_FPS = 30.0


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "preview", help="render a dance as a stick figure (front and side) to .mp4, .gif or a .png sheet",
        description="Render a .vmd dance as a stick figure seen from the front and the side, with the song "
                    "muxed in (.mp4), its beats and bar numbers shown. A .png output is a contact sheet of "
                    "evenly spaced frames.")
    p.add_argument("motion", metavar="DANCE.vmd", help="the dance")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="out.mp4, out.gif or out.png")
    p.add_argument("--audio", metavar="SONG", help="the song: muxed into the video; its beats are tracked "
                   "unless --beats/--bpm is given")
    p.add_argument("--audio-start-frame", type=int, default=0, metavar="N",
                   help="the motion frame at which the song starts (default 0)")
    p.add_argument("--model", metavar="MODEL", help="a .pmx or .pmd model for the skeleton "
                   "(default: gpchoreo's standard skeleton)")
    p.add_argument("--start", type=float, default=None, metavar="S",
                   help="start of the clip, seconds on the motion's timeline (frame / 30)")
    p.add_argument("--end", type=float, default=None, metavar="S", help="end of the clip, seconds")
    p.add_argument("--fps", type=float, default=None, help="video frame rate (default 30; 15 renders twice as fast)")
    p.add_argument("--size", default="960x540", metavar="WxH", help="video size in pixels (default 960x540)")
    p.add_argument("--frames", type=int, default=12, metavar="N", help="frames on a .png sheet (default 12)")
    p.add_argument("--views", default="front,side", help="comma-separated views: front, side, top")
    p.add_argument("--no-ik", action="store_true", help="do not solve leg IK (show plain forward kinematics)")
    p.add_argument("--title", default=None, help="title line (default: the file name)")
    from ..beats import add_grid_arguments

    add_grid_arguments(p)
    p.set_defaults(func=run)


def _parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ParameterError(f"--size must look like 960x540, got {text!r}") from None
    return w, h


def _check_file(path, what: str) -> Path:
    p = Path(path)
    if not p.exists():
        raise InvalidFileError(p, f"{what} not found")
    if not p.is_file():
        raise InvalidFileError(p, f"{what} is not a file")
    return p


def beat_grid(args, audio_offset: float, motion_duration: float):
    """The beat grid asked for, or None: from --beats, --bpm, or the song's tracked beats."""
    from ..beatgrid import BeatGrid
    from ..beats import grid_for_song

    if getattr(args, "beats", None) is not None:
        _check_file(args.beats, "beat file")
    if args.audio is None and getattr(args, "bpm", None) is not None:
        # No song for the duration: a fixed grid over the motion's span of audio time.
        grid = BeatGrid.from_bpm(args.bpm, args.offset or 0.0, args.meter or 4,
                                 max(audio_offset + motion_duration, 1.0))
        shift = int(getattr(args, "downbeat_shift", 0) or 0)
        return grid.shift_downbeat(shift) if shift else grid
    if args.audio is None and getattr(args, "beats", None) is None:
        return None
    return grid_for_song(args.audio, args)


def run(args) -> int:
    from .. import preview
    from ..motion import load_motion
    from ..skeleton import forward_kinematics, standard_skeleton

    out = Path(args.output)
    kind = preview.output_kind(out)  # fail on a bad extension before any work
    motion_path = _check_file(args.motion, "motion")
    audio = _check_file(args.audio, "audio file") if args.audio else None
    if args.model:
        _check_file(args.model, "model")
    size = _parse_size(args.size)
    views = tuple(v.strip() for v in args.views.split(",") if v.strip())
    preview.check_options(views, size, VMD_FPS if args.fps is None else args.fps)
    if args.frames < 1:
        raise ParameterError(f"--frames must be >= 1, got {args.frames}")
    from ..atomic import check_output_path

    check_output_path(out, [motion_path, audio, args.model, getattr(args, "beats", None)])

    t0 = time.perf_counter()
    motion = load_motion(motion_path)
    if args.model:
        from ..io.pmx import read_model

        skeleton = read_model(args.model)
    else:
        skeleton = standard_skeleton()
    if motion.fps != VMD_FPS:
        raise ParameterError(f"{motion_path}: expected a 30 fps motion, got {motion.fps}")
    # Motion frame f plays at audio time (f - audio_start_frame) / 30.
    audio_offset = -args.audio_start_frame / VMD_FPS
    grid = beat_grid(args, audio_offset, motion.duration)
    # Solve the kinematics of the clip only (IK is the slow part of a long dance).
    f0 = 0 if args.start is None else int(max(0.0, args.start) * VMD_FPS)
    f1 = motion.n_frames if args.end is None else int(min(motion.n_frames, np.ceil(args.end * VMD_FPS) + 1))
    if f0 >= motion.n_frames:
        raise ParameterError(f"--start {args.start} s is past the end of the motion ({motion.duration:.2f} s)")
    if args.end is not None and f1 <= f0:
        raise ParameterError(f"--end {args.end} s must be after --start {args.start} s")
    world, _ = forward_kinematics(motion.frames(f0, f1), skeleton, ik=not args.no_ik)
    t_fk = time.perf_counter() - t0
    title = args.title
    if title is None:
        title = motion_path.name + (f" on {Path(args.model).name}" if args.model else "")
    beat_times = None if grid is None else grid.times
    downbeats = None if grid is None else grid.downbeats
    preview.render(world, skeleton.parents, out, fps=motion.fps, audio_path=audio, audio_offset=audio_offset,
                   beat_times=beat_times, downbeat_times=downbeats, title=title, size=size, views=views,
                   start=args.start, end=args.end, bone_names=list(skeleton.names), out_fps=args.fps,
                   n_sheet_frames=args.frames, first_frame=f0,
                   inputs=[motion_path, args.model, getattr(args, "beats", None)])
    info(f"wrote {out} ({kind}; motion {motion.n_frames} frames, forward kinematics {t_fk:.1f} s, "
         f"total {time.perf_counter() - t0:.1f} s)")
    return 0
