"""``gpchoreo beats SONG_OR_VMD``: find (or take) the beat grid, write it, print tempo/meter/bars, plot it."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import ParameterError


def register(subparsers) -> None:
    from ._grid import add_grid_arguments

    p = subparsers.add_parser("beats", help="beats, downbeats and meter of a song (or of a dance .vmd)",
                              description="Track the beats and bar lines of a song, or estimate them from a "
                                          "dance motion (.vmd); write them as time<TAB>beat_number lines.")
    p.add_argument("input", metavar="SONG_OR_VMD", help="audio file (wav, flac, ogg, mp3, m4a, ...) or .vmd")
    p.add_argument("-o", "--output", metavar="FILE", help="write the grid here (time<TAB>beat_number)")
    p.add_argument("--explain", action="store_true", help="say how sure the tracker is of each part of the grid "
                   "and every option that fixes it, the one to try first marked")
    p.add_argument("--plot", metavar="PNG", help="plot the onset envelope (or motion speed) with the grid")
    v = p.add_argument_group("hear and fix the grid in the browser (a song only)")
    v.add_argument("--view", action="store_true", help="open the song with its grid over its onset strength: "
                   "a metronome (m), grid edits from the playhead on, Save beats downloads SONG.beats")
    v.add_argument("--model", metavar="MODEL", help="with --view: a .pmx/.pmd model standing beside the grid")
    v.add_argument("--export", metavar="DIR", help="with --view: write the page as a folder for any static web "
                   "server instead of serving it (DIR must be new or empty)")
    v.add_argument("--no-open", action="store_true", help="with --view: print the URL, do not open a browser")
    add_grid_arguments(p)
    p.set_defaults(func=run)


def _grid_from_vmd(path: str, args, opts):
    """Grid and speed curve of a dance: --beats / --bpm if given, else estimated from the motion (near
    --bpm-hint if given)."""
    from ..music import motion_beats  # helper module for motion tempo; imported only for .vmd input
    from ..music.beatgrid import read_grid
    from ..body.motion import load_motion

    if opts.offbeat:
        raise ParameterError(f"{path}: --offbeat moves a song's tracked beats; a dance's beats come from its "
                             f"motion (move them with --beats FILE)")
    motion = load_motion(path)
    duration = motion.positions.shape[0] / float(motion.fps)
    if opts.bpm is not None:
        grid = opts.fixed_grid(duration)
    elif opts.beats is not None:
        grid = opts.shifted(read_grid(opts.beats, meter=opts.meter or 4))
    else:
        grid = opts.shifted(motion_beats.grid_from_motion(motion,
                                                          bpm_range=opts.bpm_range or motion_beats.BPM_RANGE))
    speed, fps = motion_beats.motion_speed(motion)
    curve = (np.arange(speed.size) / float(fps), np.asarray(speed, dtype=float), "motion speed")
    return grid, curve


def _check_view(args, path: str):
    """The --view options, checked before any tracking; the page to fill in, or None without --view."""
    from ..show.viewer import ViewerPage, check_export_target

    if not args.view:
        for flag, value in (("--model", args.model), ("--export", args.export), ("--no-open", args.no_open)):
            if value:
                raise ParameterError(f"{flag} is an option of --view: give --view too")
        return None
    if Path(path).suffix.lower() == ".vmd":
        raise ParameterError(f"{path}: --view shows a song with its grid; watch a dance with `gpchoreo view`")
    model = None
    if args.model is not None:
        from ..body.skeleton import load_skeleton
        from ._checks import check_file

        model = Path(check_file(args.model, "model"))
        load_skeleton(model)  # a bad model fails here, in one line, not in the browser
    page = ViewerPage(motion=None, model=model, audio=Path(path), title=os.path.basename(path))
    if args.export is not None:
        check_export_target(page, args.export)
    return page


def _onset_for_page(feat) -> tuple:
    """(frames per second, onset strength scaled to [0, 1]) for the page's close-up of the grid."""
    env = np.asarray(feat.onset + feat.low, dtype=float)
    top = float(np.percentile(env, 99.5)) if env.size else 0.0
    return float(feat.fps), np.clip(env / top if top > 0 else env, 0.0, 1.0)


def _plot(png: str, grid, curve, title: str, inputs, conf=None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..io.atomic import atomic_path

    times, values, label = curve if curve is not None else (None, None, None)
    dur = grid.times[-1] + grid.period if times is None else max(times[-1], grid.times[-1])
    # long songs get several rows of ~30 s so single beats stay visible
    row = 30.0
    n_rows = int(min(12, max(1, np.ceil(dur / row))))
    row = dur / n_rows
    fig, axes = plt.subplots(n_rows, 1, figsize=(16, 1.9 * n_rows + 0.6), squeeze=False)
    for r, ax in enumerate(axes[:, 0]):
        a, b = r * row, (r + 1) * row
        if times is not None:
            m = (times >= a) & (times <= b)
            ax.plot(times[m], values[m], color="0.35", lw=0.7, label=label if r == 0 else None)
        if conf is not None:  # where the tracker is unsure, shade
            from ..music.confidence import unsure_spans

            for s0, s1 in unsure_spans(grid.times, conf.unsure):
                if s1 >= a and s0 <= b:
                    ax.axvspan(max(s0, a), min(s1, b), color="orange", alpha=0.25, lw=0,
                               label=None)
        sel = (grid.times >= a) & (grid.times <= b)
        for t, n in zip(grid.times[sel], grid.beat_numbers[sel]):
            if n == 1:
                ax.axvline(t, color="red", lw=1.6, alpha=0.85)
            else:
                ax.axvline(t, color="tab:blue", lw=0.8, alpha=0.6, ls="--")
        ax.set_xlim(a, b)
        ax.set_yticks([])
        ax.tick_params(labelsize=7)
    from ..show.text import displayable, text_family
    sure = f", {conf.describe()}" if conf is not None else ""
    shade = "; orange = beats the music does not show" if conf is not None and conf.unsure.any() else ""
    axes[0, 0].set_title(displayable(f"{title}: {grid.tempo:.1f} BPM, meter {grid.meter}, {grid.n_bars} bars{sure} "
                                     f"(red = downbeat, blue dashed = beat{shade})"),
                         fontsize=10, fontfamily=text_family())
    axes[-1, 0].set_xlabel("time [s]")
    fig.tight_layout()
    with atomic_path(png, inputs=inputs) as tmp:
        fig.savefig(tmp, dpi=80, format="png")
    plt.close(fig)


def run(args) -> int:
    from ..music.confidence import doubt_explanation, doubt_warning
    from ..music.grid_options import grid_for_song
    from ..music.features import compute_features
    from ..music.tracking import confidence_of
    from ._grid import grid_options
    from ..io.audio import load_audio
    from ..music.beatgrid import write_grid
    from ..io.progress import info, warn
    from ..io.paths import printable

    path = args.input
    opts = grid_options(args)  # checked also for a .vmd, whose grid does not go through grid_for_song
    inputs = [path] + ([args.beats] if getattr(args, "beats", None) else [])
    from ..io.atomic import check_distinct_outputs, check_output_path, summary_file

    for out in (args.output, args.plot):
        if out is not None:
            check_output_path(out, inputs, binary=out is args.plot)
    check_distinct_outputs([("-o", args.output), ("--plot", args.plot)])
    if args.plot is not None and not str(args.plot).lower().endswith(".png"):
        raise ParameterError(f"{args.plot}: --plot writes a PNG file (name it .png)")
    page = _check_view(args, path)
    name = os.path.basename(path)
    if Path(path).suffix.lower() == ".vmd":
        grid, curve = _grid_from_vmd(path, args, opts)
    else:
        samples, sr = load_audio(path)
        info(f"{name}: {samples.shape[0] / sr:.1f} s of audio")
        grid = grid_for_song(path, opts, samples=samples, sr=sr)
        curve = None
        if args.plot is not None or page is not None:
            feat = compute_features(samples, sr)
            env = feat.onset + feat.low
            curve = (np.arange(env.size) / feat.fps, env, "onset envelope")
        if page is not None:
            from ..show.viewer import beats_for_page, grid_for_page

            page.grid, page.beats = grid_for_page(grid), beats_for_page(grid)
            page.onset, page.duration = _onset_for_page(feat), samples.shape[0] / sr
    if args.output is not None:
        write_grid(grid, args.output, inputs=inputs)
    if args.plot is not None:
        _plot(args.plot, grid, curve, name, inputs, conf=confidence_of(grid))
    conf = confidence_of(grid)
    sure = f", {conf.describe()}" if conf is not None else ""
    out = summary_file(args.output)   # after `-o -` the grid has standard output to itself
    print(printable(f"{name}: tempo {grid.tempo:.1f} BPM, meter {grid.meter}{sure}, {grid.n_bars} bars, "
                    f"{len(grid)} beats, first downbeat at {grid.downbeats[0]:.3f} s" if grid.downbeats.size else
                    f"{name}: tempo {grid.tempo:.1f} BPM, meter {grid.meter}{sure}, no complete bar"), file=out)
    if args.explain:
        print("\n".join(printable(line) for line in doubt_explanation(conf, path)), file=out)
        return 0
    warning = doubt_warning(conf, path)
    if warning:
        warn(warning)
    if page is not None:
        from ._viewing import show

        return show(page, args.export, open_browser=not args.no_open)
    return 0
