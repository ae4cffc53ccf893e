"""``gpchoreo view DANCE.vmd --model MODEL.pmx``: watch a dance on a real model, in the browser."""

from __future__ import annotations

from pathlib import Path

from ..io.progress import info

VMD_FPS = 30.0


def register(subparsers) -> None:
    from ._grid import add_grid_arguments

    p = subparsers.add_parser(
        "view", help="watch a dance on an MMD model with its song, in the browser",
        description="Serve a page on 127.0.0.1 (random port, random token in the URL) that plays the dance on "
                    "the model with the song: leg IK, hair/skirt physics (toggle), play/pause/seek, the beats "
                    "and bars on the time bar, a metronome (m) and grid edits saved as SONG.beats. Only the files named here and the model's own textures are "
                    "served. Ctrl-C stops it. URL parameters: t=SECONDS, paused=1, physics=0|1, ui=0.")
    p.add_argument("motion", metavar="DANCE.vmd", help="the dance")
    p.add_argument("--model", required=True, metavar="MODEL", help="the .pmx or .pmd model (its textures "
                   "are read from beside it)")
    p.add_argument("--audio", metavar="SONG", help="the song (mp3, m4a, ogg, wav: what the browser plays); "
                   "its beats are tracked for the time bar unless --beats/--bpm is given")
    p.add_argument("--audio-start-frame", type=int, default=0, metavar="N",
                   help="the motion frame at which the song starts (default 0)")
    p.add_argument("--export", metavar="DIR", help="write a self-contained folder (index.html, scripts, your "
                   "files) for any static web server instead of serving; DIR must be new or empty")
    p.add_argument("--no-open", action="store_true", help="print the URL, do not open a browser")
    add_grid_arguments(p)
    p.set_defaults(func=run)


def build_page(motion_path, model_path, audio=None, audio_start_frame: int = 0, grid=None, title=None):
    """A :class:`~gpchoreo.show.viewer.ViewerPage` for these files (the model is read to check it)."""
    from ..body.skeleton import load_skeleton
    from ..show.viewer import ViewerPage, beats_for_page, grid_for_page

    motion_path = Path(motion_path)
    load_skeleton(model_path)  # a bad model fails here, in one line, not in the browser
    return ViewerPage(motion=motion_path, model=Path(model_path), audio=None if audio is None else Path(audio),
                      audio_start_frame=audio_start_frame, beats=beats_for_page(grid, audio_start_frame),
                      grid=grid_for_page(grid), title=title or f"{motion_path.name} on {Path(model_path).name}")


def show(page, export_dir=None, open_browser: bool = True) -> int:
    """Export or serve ``page`` (the CLI's last step, shared with ``gpchoreo dance --view``)."""
    from ..show import viewer

    warn_missing_textures(page)
    if export_dir is not None:
        out = viewer.export(page, export_dir)
        info(f"wrote {out} (open index.html through any static web server, e.g. "
             f"`python -m http.server -d {out}`)")
        return 0
    viewer.serve(page, open_browser=open_browser, say=lambda m: print(m, flush=True))
    return 0


def warn_missing_textures(page) -> None:
    """One line per texture the model names that is not beside it (or would leave its folder)."""
    from ..show.viewer import model_textures

    for m in ([] if page.model is None else model_textures(page.model)[1]):
        info(f"{page.model}: texture {m} not found beside the model; the page shows that material's colour")


def run(args) -> int:
    from ._checks import check_audio_start_frame
    from ._grid import grid_options
    from .preview import _check_file, beat_grid

    motion_path = _check_file(args.motion, "motion")
    model = _check_file(args.model, "model")
    audio = _check_file(args.audio, "audio file") if args.audio else None
    check_audio_start_frame(args.audio_start_frame)
    grid_options(args)  # checked before any work
    if args.export is not None:
        from ..show.viewer import ViewerPage, check_export_target

        check_export_target(ViewerPage(motion=motion_path, model=model, audio=audio), args.export)
    from ..body.motion import load_motion

    duration = load_motion(motion_path).duration
    grid = beat_grid(args, -args.audio_start_frame / VMD_FPS, duration)
    page = build_page(motion_path, model, audio, args.audio_start_frame, grid)
    return show(page, args.export, open_browser=not args.no_open)
