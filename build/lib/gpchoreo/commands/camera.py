"""``gpchoreo camera DANCE.vmd --audio SONG -o CAMERA.vmd``: a camera motion that films any dance."""

from __future__ import annotations

import os
from ..errors import ParameterError
from ..io.progress import info


def register(sub) -> None:
    from ._grid import add_grid_arguments

    p = sub.add_parser(
        "camera", help="make a camera motion (.vmd) that films a dance, cut to its song",
        description="Film a dance (any .vmd, a real one too): shots of several kinds (full body, knees up, waist "
                    "up, face close-up, low and high angles, side views) framed on the dancer's bones, cut on the "
                    "song's beats and bar lines (more often where the music and the dance are dense, the same "
                    "way where the music repeats), moving inside a shot (follow, orbit, push in, pull out). "
                    "Without --audio the grid comes from --beats, --bpm/--offset or the motion itself.")
    p.add_argument("dance", metavar="DANCE.vmd", help="the dance to film")
    p.add_argument("-o", "--output", required=True, metavar="CAMERA.vmd", help="the camera motion to write")
    p.add_argument("--audio", metavar="SONG", help="the dance's song: its beats, loudness and repeats")
    p.add_argument("--audio-start-frame", type=int, default=0, metavar="N",
                   help="the motion frame at which the song starts (default 0)")
    p.add_argument("--model", metavar="MODEL", help="frame the dancer on this .pmx/.pmd model's bones "
                   "(default: gpchoreo's standard skeleton)")
    p.add_argument("--seed", type=int, default=0, help="same dance + song + seed = the same camera, byte for byte")
    add_grid_arguments(p)
    p.set_defaults(func=run)


def camera_grid(args, motion, samples=None, sr=None):
    """The grid in audio seconds: from the song (or --beats/--bpm with it), else --beats/--bpm or the motion."""
    from ..music.grid_options import grid_for_song
    from ._grid import grid_options

    opts = grid_options(args)
    if args.audio is not None:
        return grid_for_song(args.audio, opts, samples=samples, sr=sr)
    if opts.offbeat:
        raise ParameterError("--offbeat moves a song's tracked beats; give --audio SONG, or the beats with --beats")
    if opts.bpm is not None:
        return opts.fixed_grid(motion.duration + 1.0)
    if opts.beats is not None:
        from ..music.beatgrid import read_grid
        return opts.shifted(read_grid(opts.beats, meter=opts.meter or 4))
    from ..music import motion_beats
    grid = motion_beats.grid_from_motion(motion, bpm_range=opts.bpm_range or motion_beats.BPM_RANGE)
    # the motion's grid is in motion time: audio time 0 = frame audio_start_frame
    return opts.shifted(grid.offset(-args.audio_start_frame / 30.0) if args.audio_start_frame else grid)


def run(args) -> int:
    from ..body.motion import load_motion
    from ..io.atomic import check_output_path
    from ..make.camera import CameraOptions, MusicCues, film, music_cues
    from ..measure.camera import camera_statistics
    from ._checks import check_audio_start_frame, check_seed
    from ._grid import grid_options
    from ._checks import check_file, check_vmd_output

    check_seed(args.seed)
    check_audio_start_frame(args.audio_start_frame)
    grid_options(args)
    check_vmd_output(args.output, "an MMD camera motion")
    dance = check_file(args.dance, "dance")
    inputs = [f for f in (args.dance, args.audio, args.beats, args.model) if f is not None]
    for f in inputs[1:]:
        check_file(f, "input")
    check_output_path(args.output, inputs, binary=True)
    skeleton = None
    if args.model:
        from ..body.skeleton import load_skeleton
        skeleton = load_skeleton(args.model)
    motion = load_motion(dance)
    if not motion.bone_names:
        raise ParameterError(f"{dance}: no bone keys: give the dance to film, not a camera motion")
    cues = MusicCues()
    samples = sr = None
    if args.audio is not None:
        from ..io.audio import load_audio
        samples, sr = load_audio(args.audio)
    grid = camera_grid(args, motion, samples, sr)
    if samples is not None:
        from ..music.structure import repeated_bars
        cues = music_cues(samples, sr, grid, repeated_bars(samples, sr, grid))
    cam = film(motion, grid, CameraOptions(seed=args.seed, audio_start_frame=args.audio_start_frame),
               music=cues, skeleton=skeleton)
    cam.to_vmd(args.output, inputs=inputs)
    st = camera_statistics(cam.keys, grid, args.audio_start_frame)
    info(f"{os.path.basename(str(dance))}: {grid.tempo:.1f} BPM, {grid.meter}/4; {st['cuts']} cuts, median shot "
         f"{st['shot_median_s']:.2f} s ({st['shot_median_bars']:.2f} bars), "
         f"{100 * st['cuts_on_beat']:.0f} % of cuts on a beat, {100 * st['cuts_on_downbeat']:.0f} % on a downbeat")
    info(f"wrote {args.output} ({st['keys']} camera keys, {len(cam.shots)} shots)")
    return 0
