"""``gpchoreo evaluate``: dance-quality metrics of a dance against its song, or of a baseline's dance.

    gpchoreo evaluate DANCE.vmd --audio SONG [--audio-start-frame N] [--beats FILE ...] [--model X.pmx] [--json]
    gpchoreo evaluate --system paper|gpchoreo --audio SONG [--style STYLE] [--seed N] [-o OUT.vmd]
    gpchoreo evaluate --system random-bars --audio SONG --corpus corpus.toml [--leave-out ID] [--seed N]
    gpchoreo evaluate DANCE.vmd [--ref REAL.vmd] [--json]      (the face alone: no --audio, or a face-only .vmd)
"""

from __future__ import annotations

import json
import sys

from ..errors import ParameterError


def register(sub) -> None:
    from ._grid import add_grid_arguments

    p = sub.add_parser(
        "evaluate", help="dance-quality metrics of a dance (or a baseline's dance) for a song",
        description="Measure a dance against its song: beat alignment (Bailando and FACT), smoothness at bar "
                    "joins, foot contact, motion energy, diversity and (with --reference) the Fréchet distance "
                    "of its bars to real bars. With --system instead of a DANCE, first make the dance with a "
                    "baseline: random-bars (real bars pasted onto the song's bars), paper (Fukayama & Goto "
                    "as written) or gpchoreo (the defaults of `gpchoreo dance`).")
    p.add_argument("dance", nargs="?", metavar="DANCE.vmd", help="the dance to evaluate (omit with --system)")
    p.add_argument("--audio", metavar="SONG",
                   help="the song the dance is for (needed for everything but the face measures)")
    p.add_argument("--audio-start-frame", type=int, default=0, metavar="N",
                   help="motion frame at which the song starts (default 0)")
    p.add_argument("--model", metavar="X.pmx", help="measure on this model's skeleton (default: standard bones)")
    p.add_argument("--system", choices=("random-bars", "paper", "gpchoreo"),
                   help="evaluate the dance this system makes for the song instead of a DANCE file: "
                        "random-bars (real bars pasted), paper (the paper as written) or gpchoreo "
                        "(`gpchoreo dance --no-structure` with its other defaults)")
    p.add_argument("--style", help="style for --system paper/gpchoreo (default: the built-in style)")
    p.add_argument("--corpus", metavar="MANIFEST", help="corpus (TOML) for --system random-bars, and for --reference")
    p.add_argument("--leave-out", metavar="ID", action="append", default=[],
                   help="drop this dance id from --corpus (repeatable), e.g. the dance of the song evaluated")
    p.add_argument("--reference", action="store_true",
                   help="also the Fréchet distance of the dance's bars to the --corpus dances' bars (slow)")
    p.add_argument("--seed", type=int, default=0, help="seed for --system")
    p.add_argument("-o", "--output", metavar="OUT.vmd", help="write the --system dance here")
    p.add_argument("--camera", metavar="CAMERA.vmd", help="also the camera motion's shot statistics (cuts on the "
                   "beats, shot lengths, fov) and in_frame: the share of frames with the dancer on screen")
    p.add_argument("--ref", metavar="REAL.vmd",
                   help="a real dance for the same song and audio start frame to set the dance beside: its stage "
                        "figures (span, turned-away share, head height, path) and, when it has a face, the "
                        "mouth's balanced accuracy and correlation against it")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    add_grid_arguments(p)
    p.set_defaults(func=run)


def _corpus(args):
    from ..learn.corpus import load_manifest

    if not args.corpus:
        return None
    entries = load_manifest(args.corpus)
    unknown = sorted(set(args.leave_out) - {e.dance_id for e in entries})
    if unknown:  # a typo would silently leave the evaluated dance in the corpus
        raise ParameterError(f"--leave-out {','.join(unknown)}: no such dance id in {args.corpus}")
    keep = [e for e in entries if e.dance_id not in set(args.leave_out)]
    if not keep:
        raise ParameterError(f"--corpus {args.corpus}: no dance left after --leave-out {','.join(args.leave_out)}")
    return keep


def reference_features(entries, skeleton=None):
    """Kinetic bar features of every corpus entry's real bars, stacked (m, D)."""
    import numpy as np

    from ..errors import GpchoreoError
    from ..measure.evaluate import motion_bar_features
    from ..body.motion import load_motion
    from ..io.progress import progress
    from ..learn.training import grid_for_entry

    feats = []
    for e in progress(entries, desc="reference bars", unit="dance"):
        try:
            m = load_motion(e.motion)
            grid, _ = grid_for_entry(e, m)  # already in motion time
            f = motion_bar_features(m, grid, 0, skeleton)
        except GpchoreoError:
            continue
        if len(f):
            feats.append(f)
    if not feats:
        raise ParameterError("--reference: no corpus dance gave a full bar")
    return np.concatenate(feats)


def run(args) -> int:
    from ..music.grid_options import grid_for_song
    from ..measure.evaluate import METRICS, evaluate_motion, format_table
    from ..io.audio import load_audio

    from ._grid import grid_options

    from ._checks import check_audio_start_frame, check_vmd_output
    check_audio_start_frame(args.audio_start_frame)
    from ._checks import check_seed
    check_seed(args.seed)
    if args.leave_out and not args.corpus:
        raise ParameterError("--leave-out drops dances from --corpus; give --corpus MANIFEST too")
    grid_opts = grid_options(args)
    if args.dance and args.system:
        raise ParameterError("give either a DANCE.vmd or --system, not both")
    if not args.dance and not args.system:
        raise ParameterError("give a DANCE.vmd to evaluate, or --system random-bars|paper|gpchoreo")
    if args.output and not args.system:
        raise ParameterError("-o/--output writes the dance made by --system; there is none to write")
    if args.dance and (args.seed or args.style):   # they make the --system dance; a DANCE.vmd is taken as is
        option = "--style" if args.style else "--seed"
        raise ParameterError(f"{option} would be ignored: it makes the --system dance, and {args.dance} wins")
    if args.reference and not args.corpus:
        raise ParameterError("--reference needs --corpus MANIFEST (the real dances to compare with)")
    if args.system == "random-bars" and not args.corpus:
        raise ParameterError("--system random-bars needs --corpus MANIFEST (the real bars to paste)")
    from ..io.atomic import summary_file
    if args.output:
        check_vmd_output(args.output)
    if args.audio is None and args.system:
        raise ParameterError(f"--system {args.system} makes a dance for a song; give --audio SONG")
    if args.camera and args.audio is None:
        raise ParameterError("--camera needs --audio SONG: the cuts are measured against the song's beats")
    from ..io.vmd import read_vmd
    # each file read once: the dance gives its face, its bones and whether it has any; --ref its face and stage
    vmd = read_vmd(args.dance) if args.dance else None
    real = read_vmd(args.ref) if args.ref else None
    if vmd is not None and (args.audio is None or _face_only(vmd)):
        return _print_face_only(args, vmd, real)
    entries = _corpus(args)
    if args.output:
        from ..io.atomic import check_output_path
        from ..learn.corpus import files_read
        inputs = [f for f in (args.dance, args.audio, args.style, args.beats, args.model, args.corpus) if f]
        inputs += files_read(entries or [])
        check_output_path(args.output, inputs, binary=True)
    skeleton = None
    if args.model:
        from ..body.skeleton import load_skeleton
        skeleton = load_skeleton(args.model)

    clusters = None
    if vmd is not None:
        from ..body.motion import sample_vmd
        motion = sample_vmd(vmd)
    samples, sr = load_audio(args.audio)
    duration = len(samples) / sr
    grid = grid_for_song(args.audio, grid_opts, samples=samples, sr=sr)
    if args.system:
        from ..measure.baselines import generate
        from ..learn.style import load_default_style, load_style
        style = None
        if args.system != "random-bars" or args.style:
            style = load_style(args.style) if args.style else load_default_style()
        motion, clusters = generate(args.system, grid, duration, seed=args.seed, style=style, corpus=entries,
                                    audio_start_frame=args.audio_start_frame, model_name="gpchoreo")
        if args.output:
            from ..io.vmd import write_vmd
            from ..body.export import dance_to_vmd
            write_vmd(dance_to_vmd(motion, "gpchoreo"), args.output, inputs=inputs)
    face = face_report(vmd, real, args.ref, ref_needs_face=False) if vmd is not None else None
    ref = reference_features(entries, skeleton) if args.reference else None
    result = evaluate_motion(motion, grid, args.audio_start_frame, skeleton=skeleton, duration=duration,
                             clusters=clusters, reference_features=ref)
    camera = _camera_metrics(args, motion, grid, skeleton) if args.camera else None
    out = summary_file(args.output)   # after `-o -` the dance has standard output to itself
    stage = stage_comparison(result, args, skeleton, real)
    if args.json:
        from ..io.paths import printable
        doc = {"dance": args.dance and printable(args.dance), "system": args.system,
               "audio": printable(args.audio), "audio_start_frame": args.audio_start_frame, "metrics": result,
               "descriptions": {k: METRICS[k][0] for k in result}, "stage": stage}
        if camera is not None:
            from ..measure.camera import CAMERA_METRICS
            doc["camera"] = {"file": printable(args.camera), "metrics": camera,
                             "descriptions": {k: CAMERA_METRICS[k] for k in camera}}
        if face is not None:
            from ..measure.face_metrics import FACE_METRICS
            doc["face"] = {k: (None if isinstance(v, float) and v != v else v) for k, v in face.items()}
            doc["descriptions"].update({k: FACE_METRICS[k][0] for k in face})
        json.dump(doc, out, indent=1, ensure_ascii=False)
        out.write("\n")
    else:
        name = args.system or "dance"
        table = format_table({name: result}).splitlines()
        desc = [""] * 2 + [METRICS[line.split()[0]][0] for line in table[2:]]
        print("\n".join(f"{t}  {d}" for t, d in zip(table, desc)), file=out)
        print(lag_note(result["beat_lag"], motion.fps), file=out)
        print(format_stage(stage), file=out)
        if camera is not None:
            from ..measure.camera import format_camera
            print(f"camera {args.camera}:", file=out)
            print(format_camera(camera), file=out)
        if face is not None:
            print(format_face(face), file=out)
    return 0


def _camera_metrics(args, motion, grid, skeleton) -> dict:
    """``--camera``: the camera's statistics against the grid, in_frame over the posed dance."""
    from ..body.kinematics import forward_kinematics
    from ..body.skeleton import standard_skeleton
    from ..io.vmd import read_vmd
    from ..measure.camera import IN_FRAME_BONES, camera_statistics

    vmd = read_vmd(args.camera)
    if len(vmd.camera_keys) == 0:
        raise ParameterError(f"{args.camera}: no camera keys (is it a dance? --camera takes a camera motion)")
    sk = skeleton if skeleton is not None else standard_skeleton()
    names = [n for n in IN_FRAME_BONES if n in sk]
    world, _ = forward_kinematics(motion, sk)
    return camera_statistics(vmd.camera_keys, grid, args.audio_start_frame, world[:, [sk.index(n) for n in names]],
                             names)


def _face_only(vmd) -> bool:
    """True for a VMD with morph keys and no bone keys (the output of `gpchoreo face`)."""
    return len(vmd.bone_keys) == 0 and len(vmd.morph_keys) > 0


def _print_face_only(args, vmd, real) -> int:
    """``evaluate DANCE`` without a song (or on a face alone): the face measures only (``vmd``: DANCE read,
    ``real``: --ref read or None)."""
    face = face_report(vmd, real, args.ref)
    if face is None:
        raise ParameterError(f"{args.dance}: no morph keys, so no face to measure; give --audio SONG for the "
                             "dance's metrics")
    if args.json:
        from ..measure.face_metrics import FACE_METRICS
        doc = {"dance": args.dance, "ref": args.ref,
               "face": {k: (None if isinstance(v, float) and v != v else v) for k, v in face.items()},
               "descriptions": {k: FACE_METRICS[k][0] for k in face}}
        json.dump(doc, sys.stdout, indent=1, ensure_ascii=False)
        sys.stdout.write("\n")
    else:
        print(format_face(face))
    return 0


def face_report(vmd, real, ref_path=None, ref_needs_face: bool = True) -> dict | None:
    """The face measures of a dance (None when neither it nor --ref has morph keys).

    ``vmd`` is the dance read (:class:`~gpchoreo.io.vmd.VmdMotion`), ``real`` the --ref read (or None) from
    ``ref_path``, the file its messages name. A --ref without morph keys is refused when the face is all there
    is to compare (``ref_needs_face``); beside the body's metrics it still gives its stage figures, and the face
    is measured alone."""
    from ..measure.face_metrics import face_measures

    if real is not None and not len(real.morph_keys):
        if ref_needs_face:
            raise ParameterError(f"{ref_path}: --ref has no morph keys (no face to compare with)")
        real = None
    if not len(vmd.morph_keys) and real is None:
        return None
    return face_measures(vmd, real)


def format_face(face: dict) -> str:
    """The face measures as lines of text: name, value, description."""
    from ..measure.face_metrics import FACE_METRICS

    lines = ["face:"]
    for k, v in face.items():
        value = "n/a" if isinstance(v, float) and v != v else f"{v:.3f}" if isinstance(v, float) else str(v)
        lines.append(f"  {k:28s} {value:>8s}  {FACE_METRICS[k][0]}")
    return "\n".join(lines)


def stage_comparison(result: dict, args, skeleton, real=None) -> dict:
    """The dance's stage figures beside its style's dancers' (their median; the built-in style unless --style)
    and a real dance's (``real``: the --ref read, or None):
    ``{"dance": {...}, "style_dancers": {...}, "ref": {...}}``."""
    import numpy as np

    from ..body.stage import KEYS, motion_stage_measures
    from ..learn.style import load_default_style, load_style
    from ..make.stage import style_dance_figures

    out = {"dance": {k: result[f"stage_{k}"] for k in KEYS}}
    style = load_style(args.style) if args.style else load_default_style()
    dancers = style_dance_figures(style)
    if dancers:
        out["style_dancers"] = {k: float(np.median([d[k] for d in dancers if k in d])) for k in KEYS}
    if real is not None:
        from ..body.motion import sample_vmd
        out["ref"] = motion_stage_measures(sample_vmd(real), skeleton)
    return out


def format_stage(stage: dict) -> str:
    """The stage figures as a small table: one row per figure, a column per dance."""
    from ..body.stage import KEYS

    cols = [c for c in ("dance", "style_dancers", "ref") if c in stage]
    head = "stage        " + "".join(f"{c:>15}" for c in cols)
    rows = [head] + [f"{k:<13}" + "".join(f"{stage[c][k]:>15.2f}" for c in cols) for k in KEYS]
    return "\n".join(rows)


def lag_note(lag: int, fps: float) -> str:
    """One line saying whether the dance hits the beats, early or late (lag in frames, < 0 = early)."""
    if abs(lag) <= 1:
        return f"on the beat: the dance's pauses fall within one frame of the music's beats (lag {lag:+d})"
    return (f"off the beat: the dance hits {abs(lag)} frames ({abs(lag) / fps:.2f} s) "
            f"{'before' if lag < 0 else 'after'} the music's beats (lag {lag:+d})")
