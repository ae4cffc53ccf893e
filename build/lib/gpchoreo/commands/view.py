"""``gpchoreo view DANCE.vmd --model MODEL.pmx``: watch a dance on a real model, in the browser."""

from __future__ import annotations

VMD_FPS = 30.0


def register(subparsers) -> None:
    from ._grid import add_grid_arguments

    p = subparsers.add_parser(
        "view", help="watch a dance on an MMD model with its song, in the browser",
        description="Serve a page on 127.0.0.1 (random port, random token in the URL) that plays the dance on "
                    "the model with the song: leg IK, hair/skirt physics (toggle), play/pause/seek, the beats "
                    "and bars on the time bar, a metronome (m) and grid edits saved as SONG.beats. Only the files "
                    "named here and the model's own textures are served. Ctrl-C stops it. URL parameters: t=SECONDS, paused=1, physics=0|1, ui=0.")
    p.add_argument("motion", metavar="DANCE.vmd", help="the dance")
    p.add_argument("--model", required=True, metavar="MODEL", help="the .pmx or .pmd model (its textures "
                   "are read from beside it)")
    p.add_argument("--audio", metavar="SONG", help="the song (mp3, m4a, ogg, wav: what the browser plays); "
                   "its beats are tracked for the time bar unless --beats/--bpm is given")
    p.add_argument("--audio-start-frame", type=int, default=0, metavar="N",
                   help="the motion frame at which the song starts (default 0)")
    p.add_argument("--camera", metavar="CAMERA.vmd", help="play through this camera motion (from `gpchoreo "
                   "camera`, or any MMD camera .vmd); key C switches to the free orbit view and back")
    p.add_argument("--export", metavar="DIR", help="write a self-contained folder (index.html, scripts, your "
                   "files) for any static web server instead of serving; DIR must be new or empty")
    p.add_argument("--no-open", action="store_true", help="print the URL, do not open a browser")
    add_grid_arguments(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from ._checks import check_audio_start_frame, check_file
    from ._grid import beat_grid, grid_options
    from ._viewing import build_page, check_camera, show

    motion_path = check_file(args.motion, "motion")
    model = check_file(args.model, "model")
    audio = check_file(args.audio, "audio file") if args.audio else None
    check_audio_start_frame(args.audio_start_frame)
    grid_options(args)  # checked before any work
    if args.export is not None:
        from ..show.viewer import ViewerPage, check_export_target

        check_export_target(ViewerPage(motion=motion_path, model=model, audio=audio,
                                       camera=check_camera(args.camera) if args.camera else None), args.export)
    from ..body.motion import load_motion

    duration = load_motion(motion_path).duration
    grid = beat_grid(args, -args.audio_start_frame / VMD_FPS, duration)
    page = build_page(motion_path, model, audio, args.audio_start_frame, grid, camera=args.camera)
    return show(page, args.export, open_browser=not args.no_open)
