"""``gpchoreo dance SONG -o DANCE.vmd``: the main job."""

from __future__ import annotations

from ..errors import ParameterError
from ..io.progress import info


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


def check_options(args) -> None:
    """Refuse nonsense option values before any work (ParameterError naming the option)."""
    import math

    if args.audio_start_frame < 0:
        raise ParameterError(f"--audio-start-frame must be >= 0, got {args.audio_start_frame}")
    if not 0 <= args.seed < 2 ** 63:
        raise ParameterError(f"--seed must be a whole number >= 0, got {args.seed}")
    if not (math.isfinite(args.variety) and args.variety >= 0):
        raise ParameterError(f"--variety must be a number >= 0, got {args.variety}")
    if not (math.isfinite(args.zip) and 0 <= args.zip <= 1):
        raise ParameterError(f"--zip must be between 0 and 1, got {args.zip}")
    if not str(args.output).lower().endswith(".vmd"):  # e.g. -o dance.mp4 meant as the video
        raise ParameterError(f"{args.output}: -o writes an MMD motion; name it .vmd (a video: --preview OUT.mp4)")
    if args.max_repeat < 1:
        raise ParameterError(f"--max-repeat must be >= 1 (bars in a row), got {args.max_repeat}")


def register(sub) -> None:
    from ..music.tracking import add_grid_arguments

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
    p.add_argument("--zip", type=float, default=0.0, metavar="Z",
                   help="speed warp in [0, 1]: slower after each beat, faster before it (0 = constant)")
    p.add_argument("--render", choices=("members", "sharp", "medoid", "centroid"), default="members",
                   help="what a bar plays: one real bar (member) of its cluster, a new one each time unless the "
                        "music repeats (members, default); or one representative per cluster: a typical member "
                        "that moves at least as much as the cluster's lower quartile (sharp), the member nearest "
                        "the centroid (medoid), or the paper's centroid (the members' mean, which moves least)")
    p.add_argument("--max-repeat", type=int, default=2, help="longest run of one move unless pinned")
    p.add_argument("--no-structure", action="store_true",
                   help="do not repeat the dance where the music repeats (a second chorus gets new moves)")
    p.add_argument("--model-name", default="gpchoreo", help="model name written into the VMD header")
    p.add_argument("--audio-start-frame", type=int, default=0, metavar="N",
                   help="VMD frame at which the song starts (default 0)")
    p.add_argument("--keys", choices=("full", "reduced"), default="full",
                   help="one key per frame (full) or fewer keys with Bezier curves, for editing in MMD")
    p.add_argument("--preview", metavar="OUT", help="also render a preview video/image (.mp4, .gif, .png)")
    p.add_argument("--preview-model", metavar="MODEL", help=".pmx/.pmd skeleton for the preview")
    add_grid_arguments(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from ..io.atomic import check_output_path
    from ..music.tracking import grid_for_song
    from ..io.audio import load_audio
    from ..io.vmd import write_vmd
    from ..make.output import dance_to_vmd
    from ..learn.style import load_default_style, load_style
    from ..make.synth import fit_grid_to_song, synthesize

    from ..music.tracking import check_grid_arguments

    check_options(args)
    check_grid_arguments(args)
    pins = parse_pins(args.pin)
    check_output_path(args.output, [args.song, args.style])
    preview_skeleton = None
    if args.preview:
        # everything the preview needs is checked now, so a bad --preview leaves no .vmd behind either
        from ..show.preview import output_kind
        output_kind(args.preview)
        check_output_path(args.preview, [args.song, args.style, args.output, args.preview_model])
        if args.preview_model:
            from ..io.pmx import read_model
            preview_skeleton = read_model(args.preview_model)
    elif args.preview_model:
        raise ParameterError("--preview-model is the skeleton of the --preview; give --preview OUT too")
    style = load_style(args.style) if args.style else load_default_style()
    samples, sr = load_audio(args.song)
    duration = len(samples) / sr
    grid = fit_grid_to_song(grid_for_song(args.song, args, samples=samples, sr=sr),
                            -args.audio_start_frame / 30.0, duration)
    for b, c in pins.items():
        if not 1 <= b <= grid.n_bars:
            raise ParameterError(f"--pin {b}={c}: the song has {grid.n_bars} bars, numbered 1..{grid.n_bars}")
        if not 0 <= c < style.n_clusters:
            raise ParameterError(f"--pin {b}={c}: the style has {style.n_clusters} clusters, "
                                 f"numbered 0..{style.n_clusters - 1}")
    repeats = {}
    if not args.no_structure:
        from ..music.structure import repeated_bars
        repeats = repeated_bars(samples, sr, grid)
    motion, clusters = synthesize(style, grid, duration, seed=args.seed, variety=args.variety,
                                  repeats=repeats,
                                  pins={b - 1: c for b, c in pins.items()},
                                  zip_amount=args.zip, render=args.render,
                                  audio_start_frame=args.audio_start_frame, model_name=args.model_name,
                                  max_repeat=args.max_repeat)
    vmd = dance_to_vmd(motion, args.model_name, args.keys)
    write_vmd(vmd, args.output, inputs=[args.song, args.style])
    info(f"{args.song}: {grid.tempo:.1f} BPM, {grid.meter}/4, {grid.n_bars} bars"
         + (f" ({len(repeats)} repeat earlier music and their moves)" if repeats else "")
         + f"; {len(set(clusters.tolist()))} distinct moves of {style.n_clusters}")
    info(f"wrote {args.output} ({motion.n_frames} frames, {motion.duration:.1f} s)")
    if args.preview:
        from ..show.preview import render_dance_preview
        render_dance_preview(motion, args.preview, audio_path=args.song,
                             audio_start_frame=args.audio_start_frame, grid=grid,
                             model_path=args.preview_model, skeleton=preview_skeleton)
        info(f"wrote {args.preview}")
    return 0
