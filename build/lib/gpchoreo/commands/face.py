"""``gpchoreo face SONG -o FACE.vmd``: a face-only motion (lip sync, blinks, expressions) for any dance of a song."""

from __future__ import annotations

import os

from ..io.progress import info


def register(sub) -> None:
    from ._grid import add_grid_arguments

    p = sub.add_parser("face", help="make a face-only .vmd (lip sync, blinks, expressions) for a song",
                       description="Make the face of a dance as morph keys alone: the mouth sings the song's lead "
                                   "voice (あ い う え お), the eyes blink (まばたき), and the style's expressions "
                                   "follow the music. Load it in MMD beside a dance someone else made for the song; "
                                   "it is the face `gpchoreo dance --face full` writes into its dances.")
    p.add_argument("song", help="audio file (wav, flac, ogg, mp3, m4a)")
    p.add_argument("-o", "--output", required=True, metavar="FACE.vmd")
    p.add_argument("--audio-start-frame", type=int, default=0, metavar="N",
                   help="VMD frame at which the song starts (default 0), as the dance's")
    p.add_argument("--style", help="style file whose dancers' faces to follow (default: the built-in style)")
    p.add_argument("--seed", type=int, default=0, help="seeds the blinks: same song + seed = the same face")
    p.add_argument("--face", choices=("eyes", "full"), default="full",
                   help="blinks only (eyes), or lip sync, blinks and expressions (full, default)")
    p.add_argument("--model-name", default="gpchoreo", help="model name written into the VMD header")
    add_grid_arguments(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from ..io.atomic import check_output_path
    from ..io.audio import load_audio_channels
    from ..io.morphs import merge_morph_keys
    from ..io.vmd import VmdMotion, check_model_name, encode_model_name, write_vmd
    from ..learn.face_stats import face_stats_of
    from ..learn.style import load_default_style, load_style
    from ..make.face import FaceOptions, song_face
    from ..music.grid_options import grid_for_song
    from ..music.voice import SR
    from ._checks import check_audio_start_frame, check_seed, check_vmd_output
    from ._grid import grid_options

    check_audio_start_frame(args.audio_start_frame)
    check_seed(args.seed)
    options = FaceOptions(mode=args.face, seed=args.seed)
    grid_opts = grid_options(args)
    check_vmd_output(args.output, "an MMD motion (morph keys)")
    check_model_name(args.model_name, "--model-name")   # as `dance` does: a cut name would match no model
    header = encode_model_name(args.model_name, "--model-name")
    inputs = [f for f in (args.song, args.style, args.beats) if f is not None]
    check_output_path(args.output, inputs, binary=True)
    style = load_style(args.style) if args.style else load_default_style()
    samples, stereo, sr = load_audio_channels(args.song, sr=SR)
    grid = grid_for_song(args.song, grid_opts, samples=samples, sr=sr)
    keys, n_frames = song_face(samples, stereo, sr, grid, audio_start_frame=args.audio_start_frame,
                               stats=face_stats_of(style), options=options)
    write_vmd(merge_morph_keys(VmdMotion(model_name_raw=header), keys), args.output, inputs=inputs)
    info(f"{os.path.basename(args.song)}: wrote {args.output} ({len(keys)} morph keys over {n_frames} frames)")
    return 0
