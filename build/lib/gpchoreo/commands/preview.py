"""``gpchoreo preview DANCE.vmd -o out.mp4|.gif|.png``: a stick-figure preview of a dance."""

from __future__ import annotations

import time
from pathlib import Path


from ..errors import ParameterError
from ..io.progress import info, warn

VMD_FPS = 30.0
MAX_SHEET_FRAMES = 200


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
    p.add_argument("--look", choices=("stick", "model"), default="stick",
                   help="stick figure (default), or the real --model with textures and physics, rendered by "
                        "the `gpchoreo view` page in headless Chromium (.mp4 or .png; falls back to the stick "
                        "figure with a warning when no browser is found)")
    p.add_argument("--camera", metavar="CAMERA.vmd", help="--look model: film through this camera motion "
                   "(from `gpchoreo camera`) instead of the fixed front view")
    p.add_argument("--browser", metavar="PATH", help="the Chromium for --look model (default: chromium, "
                   "chromium-browser or google-chrome on PATH)")
    p.add_argument("--no-physics", action="store_true", help="--look model: no hair/skirt physics")
    from ._grid import add_grid_arguments

    add_grid_arguments(p)
    p.set_defaults(func=run)


def _parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ParameterError(f"--size must look like 960x540, got {text!r}") from None
    return w, h


def _model_look(args, motion_path, audio, grid, size, kind) -> bool:
    """Render ``--look model``; False (after a one-line warning) when no browser is found."""
    from ..show.browser import find_browser
    from ..show.model_preview import render_model_preview
    from ._viewing import build_page, warn_missing_textures

    browser = find_browser(args.browser)
    if browser is None:
        warn("no Chromium found (chromium, chromium-browser, google-chrome; or --browser PATH): "
             "rendering the stick figure instead" + (" (not through --camera)" if args.camera else ""))
        return False
    info(f"rendering the model in {browser}")
    page = build_page(motion_path, args.model, audio, args.audio_start_frame, grid, title=args.title,
                      camera=args.camera)
    warn_missing_textures(page)
    render_model_preview(page, args.output, browser, start=args.start, end=args.end,
                         out_fps=VMD_FPS if args.fps is None else args.fps, size=size,
                         n_sheet_frames=args.frames, physics=not args.no_physics,
                         inputs=[getattr(args, "beats", None)])
    return True


def run(args) -> int:
    from ..show import preview
    from ..io.atomic import check_output_path
    from ..body.motion import load_motion
    from ._checks import check_file
    from ._grid import beat_grid

    out = Path(args.output)
    kind = preview.output_kind(out)  # fail on a bad extension before any work
    motion_path = check_file(args.motion, "motion")
    audio = check_file(args.audio, "audio file") if args.audio else None
    if args.model:
        check_file(args.model, "model")
    size = _parse_size(args.size)
    views = tuple(v.strip() for v in args.views.split(",") if v.strip())
    preview.check_options(views, size, VMD_FPS if args.fps is None else args.fps)
    if kind == "png" and args.fps is not None:
        raise ParameterError(f"--fps would be ignored: {out.name} is a sheet of still frames (--frames N sets "
                             f"how many); name a .mp4 or .gif for a video")
    if args.start is not None and args.end is not None and not args.end > args.start:   # both looks
        raise ParameterError(f"--end {args.end:g} s must be after --start {args.start:g} s")
    from ._grid import grid_options
    grid_options(args)  # checked before any work, and also without a song (no grid_for_song then)
    if not 1 <= args.frames <= MAX_SHEET_FRAMES:  # each frame is a ~470x270 px cell of one PNG in memory
        raise ParameterError(f"--frames must be 1..{MAX_SHEET_FRAMES}, got {args.frames}")
    from ._checks import check_audio_start_frame
    check_audio_start_frame(args.audio_start_frame)
    beats_file = getattr(args, "beats", None)
    check_output_path(out, [motion_path, audio, args.model, beats_file, args.camera])
    if args.look == "model":
        if not args.model:
            raise ParameterError("--look model needs --model MODEL.pmx (the model to render)")
        if kind not in ("mp4", "png"):
            raise ParameterError(f"{out}: --look model writes .mp4 or .png, not .{kind}")
    elif args.browser or args.no_physics or args.camera:
        raise ParameterError("--browser, --no-physics and --camera are options of --look model")

    t0 = time.perf_counter()
    motion = load_motion(motion_path)
    if motion.fps != VMD_FPS:
        raise ParameterError(f"{motion_path}: expected a 30 fps motion, got {motion.fps}")
    # Motion frame f plays at audio time (f - audio_start_frame) / 30.
    grid = beat_grid(args, -args.audio_start_frame / VMD_FPS, motion.duration)
    if args.look == "model" and _model_look(args, motion_path, audio, grid, size, kind):
        info(f"wrote {out} (model look; {time.perf_counter() - t0:.1f} s)")
        return 0
    title = args.title
    if title is None:
        title = motion_path.name + (f" on {Path(args.model).name}" if args.model else "")
    preview.render_dance_preview(motion, out, audio_path=audio, audio_start_frame=args.audio_start_frame,
                                 grid=grid, model_path=args.model, start=args.start, end=args.end,
                                 out_fps=args.fps, size=size, views=views, title=title, ik=not args.no_ik,
                                 n_sheet_frames=args.frames, inputs=[motion_path, beats_file])
    info(f"wrote {out} ({kind}; {motion.n_frames} motion frames, {time.perf_counter() - t0:.1f} s)")
    return 0
