"""``gpchoreo train INPUTS... -o STYLE``: learn a dance style from .vmd motions."""

from __future__ import annotations

import argparse

from ..io.progress import info


def register(sub) -> None:
    p = sub.add_parser("train", help="learn a dance style from .vmd files, folders or a corpus manifest",
                       description="Learn a dance style: one GP per bar of every dance, clustered with "
                                   "BIC-driven X-means. Each dance's bar grid comes from its song when the "
                                   "manifest names one, else from the motion itself.")
    p.add_argument("inputs", nargs="+", metavar="INPUT", help=".vmd files, folders of them, or a corpus.toml")
    p.add_argument("-o", "--output", required=True, metavar="STYLE", help="style file to write (.npz)")
    p.add_argument("--audio", help="the song of the single .vmd given (beats tracked from it)")
    p.add_argument("--beats", help="beat annotation file of the single .vmd given (audio time)")
    p.add_argument("--audio-start-frame", type=int, default=0, metavar="N",
                   help="motion frame that plays at audio time 0 (with --audio/--beats)")
    p.add_argument("--bpm", type=float, help="tempo of the motions given, when known")
    p.add_argument("--offset", type=float, help="first downbeat in seconds of motion time (with --bpm)")
    p.add_argument("--meter", type=int, help="beats per bar (default: 4 for motions without audio)")
    p.add_argument("--max-clusters", type=int, default=64,
                   help="upper bound on the clusters X-means may find (default 64)")
    p.add_argument("--seed", type=int, default=0, help="seeds X-means: same inputs + seed = the same style")
    p.add_argument("--mirror", action=argparse.BooleanOptionalAction, default=False,
                   help="also learn the left-right mirror image of every bar: twice the moves, for a very small "
                        "corpus (default: off)")
    p.add_argument("--jobs", type=int, metavar="N",
                   help="worker processes for the per-motion analysis and GP fits (default: all cores)")
    p.add_argument("--no-cache", dest="cache", action="store_false",
                   help="recompute every motion instead of reusing results from the cache folder")
    p.add_argument("--dask", metavar="ADDRESS",
                   help="run the per-motion work on a running Dask scheduler, e.g. tcp://host:8786 "
                        "(needs gpchoreo[dask]; workers need gpchoreo installed)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..learn.corpus import collect_entries
    from ..errors import ParameterError
    from ..learn.style import save_style
    from ..learn.training import train_style

    from ..music.grid_options import GridOptions

    # --beats/--bpm/--offset/--meter checked as the other commands check them
    GridOptions(beats=args.beats, bpm=args.bpm, offset=args.offset, meter=args.meter)
    from ._checks import check_audio_start_frame, refuse_ignored
    check_audio_start_frame(args.audio_start_frame)
    # a grid comes from the first of --beats, --audio, --bpm: the options after the winner would be ignored
    winner = "--beats" if args.beats else "--audio" if args.audio else None
    refuse_ignored(winner, [("--audio", args.audio if args.beats else None), ("--bpm", args.bpm),
                            ("--offset", args.offset), ("--meter", args.meter)])
    if args.audio_start_frame and not (args.audio or args.beats):
        raise ParameterError("--audio-start-frame places the song of --audio or --beats; give one of them")
    if not str(args.output).lower().endswith(".npz"):
        raise ParameterError(f"{args.output}: a style file is written as .npz (name it e.g. mystyle.npz)")
    if args.max_clusters < 1:
        raise ParameterError(f"--max-clusters must be >= 1, got {args.max_clusters}")
    from ._checks import check_seed
    check_seed(args.seed)
    if args.jobs is not None and args.jobs < 1:
        raise ParameterError(f"--jobs must be >= 1 (worker processes), got {args.jobs}")
    if args.dask and args.jobs is not None:
        raise ParameterError("--jobs sets the local pool; with --dask the cluster's workers do the work")
    entries = collect_entries(args.inputs, audio=args.audio, beats=args.beats, bpm=args.bpm,
                              offset=args.offset, meter=args.meter, audio_start_frame=args.audio_start_frame)
    from ..learn.corpus import files_read
    inputs = files_read(entries) + list(args.inputs) + [f for f in (args.audio, args.beats) if f]
    from ..io.atomic import check_output_path
    check_output_path(args.output, inputs)  # fail before the long work, not after
    from ..learn.compute import ComputeOptions, connect_dask
    client = connect_dask(args.dask) if args.dask else None   # fails before the long work, not after
    compute = ComputeOptions(jobs=args.jobs, cache=args.cache, client=client)
    try:
        style, report = train_style(entries, seed=args.seed, max_clusters=args.max_clusters,
                                    mirror=args.mirror, compute=compute)
    finally:
        if compute.client is not None:
            compute.client.close()
    save_style(style, args.output, inputs=inputs)
    info(report.summary())
    from ..io import progress
    if progress.QUIET:  # a song offset the dance contradicts is shown even with -q
        for path, why in report.warnings:
            info(f"warning: {path}: {why}", quiet=False)
    info(f"wrote {args.output}")
    return 0
