"""``gpchoreo dance SONG -o DANCE.vmd``: the main job."""

from __future__ import annotations

import os

from ..errors import ParameterError
from ..io.progress import LINE_WIDTH, WARN_PREFIX, info, shorten, warn

#: Below this share of the song danced, say so: the rest of the song holds still.
MIN_DANCED_SHARE = 0.5


def parse_pins(text: str | None) -> dict[int, int]:
    """``"12=5,13=5"`` -> {12: 5, 13: 5}: bar number -> cluster.

    Bars count from 1, as the preview labels them; clusters are numbered as
    ``gpchoreo info STYLE`` lists them (from 0).
    """
    pins: dict[int, int] = {}
    if not text:
        return pins
    for item in text.split(","):
        item = item.strip()
        if not item:
            continue
        try:
            bar, cluster = item.split("=")
            bar, cluster = int(bar), int(cluster)
        except ValueError:
            raise ParameterError(f"--pin: expected BAR=CLUSTER items like 12=5, got {item!r}") from None
        if bar in pins and pins[bar] != cluster:
            raise ParameterError(f"--pin: bar {bar} is pinned twice ({bar}={pins[bar]} and {item})")
        pins[bar] = cluster
    return pins


def dance_options(args):
    """The :class:`~gpchoreo.make.options.DanceOptions` of parsed arguments (checked)."""
    from ..make.options import DanceOptions

    structure = args.structure or "moves"
    if args.no_structure:
        if args.structure not in (None, "off"):
            raise ParameterError(f"--no-structure and --structure {args.structure} contradict each other; give one")
        structure = "off"
    from ..make.stage import parse_stage

    stage = parse_stage(args.stage) if args.stage is not None else None
    return DanceOptions(seed=args.seed, variety=args.variety, pins=parse_pins(args.pin), zip=args.zip,
                        render=args.render, max_repeat=args.max_repeat, structure=structure,
                        audio_start_frame=args.audio_start_frame, model_name=args.model_name, energy=args.energy,
                        stage=stage, in_place=args.in_place)


def register(sub) -> None:
    from ._grid import add_grid_arguments

    p = sub.add_parser("dance", help="make a dance (.vmd) for a song",
                       description="Make an MMD dance for a song: beats and bars from the audio, one learned "
                                   "move per bar under connectivity constraints, joined over each bar's last beat.")
    p.add_argument("song", help="audio file (wav, flac, ogg, mp3, m4a)")
    p.add_argument("-o", "--output", required=True, metavar="DANCE.vmd")
    p.add_argument("--style", help="style file from `gpchoreo train` (default: the built-in style)")
    p.add_argument("--seed", type=int, default=0, help="same song + seed = the same dance, byte for byte")
    p.add_argument("--variety", type=float, default=1.0,
                   help="0 = always the best-connected move; higher = more varied (default 1)")
    p.add_argument("--pin", metavar="BAR=CLUSTER,...",
                   help="force bars to clusters, e.g. 12=5,13=5 (bars count from 1 as the preview shows them; "
                        "clusters as `gpchoreo info STYLE` lists them)")
    p.add_argument("--stage", metavar="WxD", help="the stage the dancer travels on, width x depth in MMD units "
                   "(e.g. 24x16; default: as the style's own dancers used it)")
    p.add_argument("--in-place", action="store_true", help="no travel: the dancer keeps to one spot")
    p.add_argument("--zip", type=float, default=0.0, metavar="Z",
                   help="speed warp in [0, 1]: slower after each beat, faster before it (0 = constant)")
    p.add_argument("--render", choices=("members", "sharp", "medoid", "centroid"), default="members",
                   help="what a bar plays: one real bar (member) of its cluster, a new one each time unless the "
                        "music repeats (members, default); or one representative per cluster: a typical member "
                        "that moves at least as much as the cluster's lower quartile (sharp), the member nearest "
                        "the centroid (medoid), or the paper's centroid (the members' mean, which moves least)")
    p.add_argument("--energy", type=float, default=None, metavar="X",
                   help="how much the dance moves: 1 = as much as the style's typical dancer, 0.7 calmer, 1.3 "
                        "livelier; the moves' amplitude is scaled 0.7-1.4 x to get there (X in 0.25..4; default: "
                        "the moves as they are)")
    p.add_argument("--max-repeat", type=int, default=2, help="longest run of one move unless pinned")
    p.add_argument("--structure", choices=("moves", "exact", "off"), default=None,
                   help="where the music repeats an earlier section: dance its move families again, each bar a "
                        "fresh real bar of the family (moves, default: the chorus looks like the chorus, no bar a "
                        "copy), repeat the earlier bars exactly (exact), or ignore the repeats (off)")
    p.add_argument("--no-structure", action="store_true",
                   help="the same as --structure off: a second chorus gets new moves")
    p.add_argument("--model-name", default="gpchoreo", help="model name written into the VMD header")
    p.add_argument("--audio-start-frame", type=int, default=0, metavar="N",
                   help="VMD frame at which the song starts (default 0)")
    p.add_argument("--face", choices=("off", "eyes", "full"), default="full",
                   help="morph keys for the model's face: lip sync from the song's voice, blinks and the style's "
                        "expressions (full, default), blinks only (eyes), or none (off)")
    p.add_argument("--keys", choices=("full", "reduced"), default="full",
                   help="one key per frame (full) or fewer keys with Bezier curves, for editing in MMD; in "
                        "both, a held pose (the lead-in before --audio-start-frame, a still intro or outro) "
                        "is keyed at its ends only")
    p.add_argument("--preview", metavar="OUT", help="also render a preview video/image (.mp4, .gif, .png)")
    p.add_argument("--preview-model", metavar="MODEL", help=".pmx/.pmd skeleton for the preview")
    p.add_argument("--camera", metavar="CAMERA.vmd", help="also write a camera motion that films the dance, cut to "
                   "the song (as `gpchoreo camera`; the same --seed)")
    p.add_argument("--view", metavar="MODEL", help="then watch the new dance on this .pmx/.pmd model with the "
                   "song in the browser (as `gpchoreo view`; Ctrl-C stops it)")
    add_grid_arguments(p)
    p.set_defaults(func=run)


def warn_if_doubtful(grid, song) -> bool:
    """Print one warning line on stderr (even under --quiet) when the tracked grid is doubtful, naming the
    options that fix it (--bpm, --meter, --downbeat-shift, --beats); the dance is made anyway. True if warned."""
    from ..music.confidence import doubt_warning
    from ..music.tracking import confidence_of

    warning = doubt_warning(confidence_of(grid), song)
    if warning:
        warn(warning)
    return warning is not None


def dance_face(result, style, channels, sr: int, mode: str, seed: int):
    """The morph keys of a dance's face (None for ``--face off``) from the song's channels."""
    if mode == "off":
        return None
    from ..learn.face_stats import face_stats_of
    from ..make.face import FaceOptions, face_for_dance

    return face_for_dance(result, channels, sr, face_stats_of(style), FaceOptions(mode=mode, seed=seed))


def run(args) -> int:
    from ..io.atomic import check_distinct_outputs, check_output_path, is_stream
    from ..io.audio import load_audio, load_audio_channels
    from ..learn.style import load_default_style, load_style
    from ..make.pipeline import dance_song
    from ..music.grid_options import grid_for_song
    from ._checks import check_vmd_output
    from ._grid import grid_options

    options = dance_options(args)
    grid_opts = grid_options(args)
    check_vmd_output(args.output, hint=" (a video: --preview OUT.mp4)")   # -o dance.mp4 meant as the video
    inputs = [f for f in (args.song, args.style, args.beats, args.preview_model, args.view) if f is not None]
    check_output_path(args.output, inputs, binary=True)
    check_distinct_outputs([("-o", args.output), ("--preview", args.preview), ("--camera", args.camera)])
    if args.view and is_stream(args.output):
        raise ParameterError(f"--view plays the dance from its file: give -o DANCE.vmd, not {args.output}")
    if args.camera is not None:
        _check_camera_output(args.camera, args.output, inputs)
    preview_skeleton = None
    if args.preview:
        # everything the preview needs is checked now, so a bad --preview leaves no .vmd behind either
        from ..show.preview import output_kind
        output_kind(args.preview)
        check_output_path(args.preview, inputs + [args.output])
        if args.preview_model:
            from ..body.skeleton import load_skeleton
            preview_skeleton = load_skeleton(args.preview_model)
    elif args.preview_model:
        raise ParameterError("--preview-model is the skeleton of the --preview; give --preview OUT too")
    if args.view:
        from ..body.skeleton import load_skeleton
        load_skeleton(args.view)  # a bad model fails before the dance is made
    style = load_style(args.style) if args.style else load_default_style()
    channels = None
    if args.face == "off":
        samples, sr = load_audio(args.song)
    else:   # decoded once: the dance hears the mix, the face looks for the voice in its centre
        samples, channels, sr = load_audio_channels(args.song)
    tracked = grid_for_song(args.song, grid_opts, samples=samples, sr=sr)
    warn_if_doubtful(tracked, args.song)
    result = dance_song(samples, sr, style, tracked, options)
    motion, grid, repeats = result.motion, result.grid, result.repeats
    if result.danced_share < MIN_DANCED_SHARE:
        source = os.path.basename(args.beats) if args.beats else (f"--bpm {args.bpm}" if args.bpm else "tracked")
        rest = (f") covers {grid.n_bars} bar(s), {100 * result.danced_share:.0f} % of the "
                f"{result.song_duration:.1f}-s song; the rest holds still")
        head = "the beat grid ("
        warn(head + shorten(source, LINE_WIDTH - len(WARN_PREFIX) - len(head) - len(rest)) + rest)
    morphs = dance_face(result, style, channels, sr, args.face, args.seed)
    motion.to_vmd(args.output, keys=args.keys, model_name=args.model_name, inputs=inputs, morphs=morphs)
    info(f"{os.path.basename(args.song)}: {grid.tempo:.1f} BPM, {grid.meter}/4, {grid.n_bars} bars; "
         f"{len(set(result.clusters.tolist()))} distinct moves of {style.n_clusters}")
    if repeats:
        info(f"  {len(repeats)} bars repeat earlier music and "
             f"{'their moves exactly' if options.structure == 'exact' else 'its move families'}")
    info(f"wrote {args.output} ({motion.n_frames} frames, {motion.duration:.1f} s)")
    if args.camera is not None:
        _write_camera(args, result, samples, sr, inputs + [args.output])
    if args.preview:
        from ..show.preview import render_dance_preview
        render_dance_preview(motion, args.preview, audio_path=args.song,
                             audio_start_frame=args.audio_start_frame, grid=grid,
                             model_path=args.preview_model, skeleton=preview_skeleton, inputs=inputs)
        info(f"wrote {args.preview}")
    if args.view:
        from ._viewing import build_page, show
        return show(build_page(args.output, args.view, args.song, args.audio_start_frame, grid, camera=args.camera))
    return 0


def _check_camera_output(path, dance_out, inputs) -> None:
    from ..io.atomic import check_output_path

    if not str(path).lower().endswith(".vmd"):
        raise ParameterError(f"{path}: --camera writes an MMD camera motion; name it .vmd")
    check_output_path(path, inputs + [dance_out], binary=True)


def _write_camera(args, result, samples, sr, inputs) -> None:
    """``--camera``: film the dance just made (its grid, motion and repeats) and write the camera motion."""
    from ..make.camera import CameraOptions, film_dance

    cam = film_dance(result, samples, sr, CameraOptions(seed=args.seed, audio_start_frame=args.audio_start_frame))
    cam.to_vmd(args.camera, inputs=inputs)
    info(f"wrote {args.camera} ({len(cam.keys)} camera keys, {len(cam.shots)} shots)")
