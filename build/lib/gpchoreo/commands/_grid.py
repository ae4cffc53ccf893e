"""The beat-grid options every command that needs bars shares (argparse side only)."""

from __future__ import annotations

from ..errors import ParameterError
from ..music.grid_options import TRACKERS, GridOptions


def add_grid_arguments(parser) -> None:
    """Add --beats, --bpm, --offset, --bpm-hint, --meter, --downbeat-shift, --offbeat and --tracker to an
    argparse parser."""
    g = parser.add_argument_group("beat grid (default: track the song's beats)")
    g.add_argument("--beats", metavar="FILE", help="beat file (time<TAB>beat_number, or Audacity / Sonic "
                   "Visualiser labels) instead of tracking")
    g.add_argument("--bpm", type=float, help="a fixed-tempo grid at this tempo instead of tracking")
    g.add_argument("--offset", type=float, default=None, metavar="SECONDS",
                   help="time of the first downbeat for --bpm (default 0)")
    g.add_argument("--bpm-hint", type=float, default=None, metavar="BPM",
                   help="track the beats near this tempo (within a third of an octave): for a song the "
                        "tracker counts at half or double speed")
    g.add_argument("--meter", type=int, default=None, help="beats per bar (default: inferred; 4 for --bpm)")
    g.add_argument("--downbeat-shift", action="append", default=[], metavar="K[@SECONDS]",
                   help="move the bar lines K beats later (negative: earlier); K@SECONDS only those from that "
                        "time of the song on (-1@105: the bar line slipped one beat late at 105 s). May be "
                        "given several times, also on top of --beats FILE: the K values first, then each "
                        "K@SECONDS in order")
    g.add_argument("--offbeat", action="store_true",
                   help="the tracked beats fall between the song's beats (the dance hits off the beat): "
                        "move every beat half a beat, then find the bar lines again")
    g.add_argument("--tracker", choices=TRACKERS, default="default",
                   help="beat tracker: 'default' (built in: the DSP tracker with our beat network), 'dsp' "
                        "(the DSP tracker alone) or 'madmom' (optional extra, its models are CC BY-NC-SA: "
                        "non-commercial use only)")


def parse_downbeat_shifts(values) -> tuple[int, tuple]:
    """``--downbeat-shift`` values (``K`` or ``K@SECONDS``) as (whole-song beats, ((K, seconds), ...)).

    Raises
    ------
    ParameterError
        A value that is not ``K`` or ``K@SECONDS`` with K a whole number and SECONDS a number.
    """
    whole, partial = 0, []
    for value in values:
        text = str(value).strip()
        k_text, at, t_text = text.partition("@")
        try:
            k = int(k_text)
            t = float(t_text) if at else None
        except ValueError:
            raise ParameterError(f"--downbeat-shift {value}: expected K or K@SECONDS (K a whole number of "
                                 f"beats, e.g. -1@105.5)") from None
        if t is None:
            whole += k
        else:
            partial.append((k, t))
    return whole, tuple(partial)


def grid_options(args) -> GridOptions:
    """The :class:`GridOptions` of parsed arguments (checked: ParameterError naming the option)."""
    whole, partial = parse_downbeat_shifts(args.downbeat_shift)
    return GridOptions(beats=args.beats, bpm=args.bpm, offset=args.offset, bpm_hint=args.bpm_hint, meter=args.meter,
                       downbeat_shift=whole, bar_line_shifts=partial, tracker=args.tracker, offbeat=args.offbeat)


def beat_grid(args, audio_offset: float, motion_duration: float):
    """The beat grid asked for, or None: from --beats, --bpm, or the song's tracked beats."""
    from ..music.grid_options import grid_for_song
    from ._checks import check_file

    opts = grid_options(args)
    if opts.beats is not None:
        check_file(opts.beats, "beat file")
    if args.audio is None and opts.bpm is not None:
        # No song for the duration: a fixed grid over the motion's span of audio time.
        return opts.fixed_grid(max(audio_offset + motion_duration, 1.0))
    if args.audio is None and opts.beats is None:
        return None
    return grid_for_song(args.audio, opts)
