"""Stick-figure previews of dances (.mp4, .gif, a .png contact sheet): the options, the clip and its beats.

Input is always world bone positions in MMD space (Y up, left-handed, the model faces -Z), as
:func:`gpchoreo.body.kinematics.forward_kinematics` returns them, plus each bone's parent index (the views
are described in :mod:`gpchoreo.show.stick`). This module checks the options, picks the clip's frames and
the beats under them, and hands them to :mod:`~gpchoreo.show.video` or :mod:`~gpchoreo.show.sheet`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import InvalidFileError, ParameterError
from ..io.atomic import check_output_path
from .labels import beat_labels
from .sheet import render_sheet
from .stick import VIEWS, figure_spec
from .video import render_video

#: Output formats by file extension.
VIDEO_EXTENSIONS = (".mp4", ".gif")
SHEET_EXTENSIONS = (".png",)
EXTENSIONS = VIDEO_EXTENSIONS + SHEET_EXTENSIONS


# ----------------------------------------------------------------------------------------------- checks
def _check_inputs(world_positions, parents, fps, bone_names):
    world = np.asarray(world_positions, dtype=np.float64)
    if world.ndim != 3 or world.shape[2] != 3 or world.shape[0] < 1:
        raise ParameterError(f"world_positions must have shape (n_frames, n_bones, 3), got {world.shape}")
    parents = np.asarray(parents).reshape(-1)
    if parents.shape[0] != world.shape[1]:
        raise ParameterError(f"{parents.shape[0]} parents for {world.shape[1]} bones")
    if not np.all(np.isfinite(world)):
        raise ParameterError("world_positions contain NaN or inf")
    if not (np.isfinite(fps) and fps > 0):
        raise ParameterError(f"fps must be positive, got {fps}")
    if bone_names is not None and len(bone_names) != world.shape[1]:
        raise ParameterError(f"{len(bone_names)} bone names for {world.shape[1]} bones")
    return world, parents.astype(np.int64)


def output_kind(out_path) -> str:
    """``"mp4"``, ``"gif"`` or ``"png"`` from the extension; ParameterError for anything else."""
    ext = Path(out_path).suffix.lower()
    if ext not in EXTENSIONS:
        raise ParameterError(f"{out_path}: unsupported output type {ext or '(none)'!r}; "
                             f"use one of {', '.join(EXTENSIONS)}")
    return ext[1:]


def _even(n: float) -> int:
    return max(2, int(round(n / 2.0)) * 2)


def clip_frames(n_frames: int, fps: float, start, end, out_fps: float):
    """Source frame index of every output frame and the output frames' times on the motion timeline."""
    duration = n_frames / fps
    t0 = 0.0 if start is None else float(start)
    t1 = duration if end is None else min(float(end), duration)
    if not np.isfinite(t0) or not np.isfinite(t1) or t0 < 0:
        raise ParameterError(f"start/end must be finite seconds >= 0, got start={start}, end={end}")
    if t0 >= duration:
        raise ParameterError(f"start {t0:.2f} s is past the end of the motion ({duration:.2f} s)")
    if t1 <= t0:
        raise ParameterError(f"end {t1:.2f} s must be after start {t0:.2f} s")
    n_out = max(1, int(np.floor((t1 - t0) * out_fps + 1e-9)))
    t = t0 + np.arange(n_out) / out_fps
    idx = np.clip(np.round(t * fps).astype(np.int64), 0, n_frames - 1)
    return idx, t


# ----------------------------------------------------------------------------------------------- render
def render(world_positions, parents, out_path, fps: float = 30.0, audio_path=None, audio_offset: float = 0.0,
           beat_times=None, downbeat_times=None, bar_numbers: bool = True, title: str = "",
           size=(960, 540), views=("front", "side"), start=None, end=None, bone_names=None,
           out_fps: float | None = None, n_sheet_frames: int = 12, first_frame: int = 0, inputs=(),
           quiet: bool | None = None):
    """Render a stick-figure preview of a dance.

    Parameters
    ----------
    world_positions : array_like, shape (n_frames, n_bones, 3)
        World bone positions in MMD units (Y up, the model faces -Z), sampled at ``fps``.
    parents : array_like of int, shape (n_bones,)
        Parent of each bone, -1 for roots.
    out_path : str or PathLike
        ``.mp4`` (H.264, with the song when ``audio_path`` is given), ``.gif`` or ``.png`` (a contact
        sheet of ``n_sheet_frames`` evenly spaced frames).
    fps : float
        Frame rate of ``world_positions`` (VMD: 30).
    audio_path : str or PathLike, optional
        The song, muxed into an .mp4 so that motion frame 0 plays with audio time ``audio_offset``.
    audio_offset : float
        Audio time in seconds of motion frame 0 (``-audio_start_frame / 30`` for a VMD made to start
        ``audio_start_frame`` frames before the song).
    beat_times, downbeat_times : array_like, shape (n_beats,) / (n_downbeats,), optional
        Beats and downbeats in audio time (seconds): drive the beat flash, the beat-in-bar counter and
        the bar number.
    bar_numbers : bool
        Show the bar number.
    title : str
        Shown at the top left.
    size : (int, int)
        Video frame size in pixels (rounded to even numbers for H.264).
    views : tuple of str
        Any of ``"front"``, ``"side"``, ``"top"``, drawn side by side.
    start, end : float, optional
        The clip, in seconds on the motion's timeline (motion frame f is at f / fps).
    first_frame : int
        The motion frame number of ``world_positions[0]`` (when a caller passes only part of a motion);
        labels, ``start``/``end`` and audio times stay on the whole motion's timeline.
    bone_names : list of str, optional
        MMD bone names of the bones: picks the body bones and the left/right colours.
    out_fps : float, optional
        Frame rate of the video (default ``fps``); e.g. 15 for a quicker preview.
    n_sheet_frames : int
        Frames on a .png contact sheet.
    inputs : iterable of paths
        Files that must not be overwritten (the motion, the song).
    quiet : bool, optional
        Suppress the progress bar.

    Returns
    -------
    Path
        ``out_path``.
    """
    kind = output_kind(out_path)
    world, parents = _check_inputs(world_positions, parents, fps, bone_names)
    views, (w, h), out_fps = check_options(views, size, fps if out_fps is None else out_fps)
    if audio_path is not None:
        ap = Path(audio_path)
        if not ap.is_file():
            raise InvalidFileError(ap, "audio file not found" if not ap.exists() else "not a file")
    all_inputs = list(inputs) + ([audio_path] if audio_path is not None else [])
    check_output_path(out_path, all_inputs)
    t_first = int(first_frame) / fps
    idx, t = clip_frames(world.shape[0], fps, None if start is None else max(start - t_first, 0.0),
                          None if end is None else end - t_first, out_fps if kind != "png" else fps)
    t = t + t_first
    spec = figure_spec(parents, bone_names, world[idx[0]])
    if spec.segments.shape[0] == 0:
        raise ParameterError("the skeleton has no bone links to draw")
    clip = world[idx]
    audio_t = audio_offset + t
    labels = beat_labels(audio_t, beat_times, downbeat_times)
    ctx = dict(spec=spec, clip=clip, frames=idx + int(first_frame), times=t, audio_times=audio_t, labels=labels,
               bar_numbers=bar_numbers, title=title, views=views, fps=fps,
               show_song=audio_path is not None or audio_offset != 0.0)
    # a failed write of the output is named by io.atomic; any other OSError (ffmpeg missing) keeps its message
    if kind == "png":
        render_sheet(ctx, out_path, all_inputs, n_sheet_frames, w)
    else:
        render_video(ctx, out_path, all_inputs, kind, (w, h), out_fps, audio_path, audio_offset + t[0], quiet)
    return Path(out_path)


def check_options(views=("front", "side"), size=(960, 540), out_fps: float = 30.0):
    """Validate the view list, frame size and frame rate of :func:`render`.

    Returns
    -------
    views : tuple of str
    size : (int, int)
        Rounded to even numbers (H.264 with 4:2:0 chroma needs them).
    out_fps : float
    """
    views = tuple(views)
    if not views or any(v not in VIEWS for v in views):
        raise ParameterError(f"views must be some of {', '.join(VIEWS)}, got {', '.join(views) or 'none'}")
    out_fps = float(out_fps)
    if not (np.isfinite(out_fps) and 1 <= out_fps <= 120):   # below 1 fps ffmpeg fails with its own words
        raise ParameterError(f"--fps (the video's frame rate) must be 1..120 frames a second, got {out_fps:g}")
    w, h = _even(size[0]), _even(size[1])
    if not (64 <= w <= 7680 and 64 <= h <= 4320):
        raise ParameterError(f"size must be between 64x64 and 7680x4320 pixels, got {size[0]}x{size[1]}")
    return views, (w, h), out_fps

# ----------------------------------------------------------------------------------------------- motions
def render_dance_preview(motion, out_path, audio_path=None, audio_start_frame: int = 0, grid=None,
                         model_path=None, skeleton=None, start=None, end=None, out_fps=None, size=(960, 540),
                         views=("front", "side"), title=None, ik: bool = True, n_sheet_frames: int = 12,
                         inputs=(), quiet: bool | None = None):
    """Preview a :class:`~gpchoreo.body.motion.Motion`: forward kinematics (with leg IK), then :func:`render`.

    Parameters
    ----------
    motion : Motion
        The dance (VMD semantics, 30 fps).
    out_path : str or PathLike
        ``.mp4``, ``.gif`` or ``.png``.
    audio_path : str or PathLike, optional
        The song, muxed into an .mp4.
    audio_start_frame : int
        The motion frame at which the song starts: motion frame f plays at audio time
        ``(f - audio_start_frame) / fps``.
    grid : BeatGrid, optional
        Beats in audio time (seconds) for the beat counter and bar numbers.
    model_path : str or PathLike, optional
        A .pmx/.pmd model for the skeleton; ``skeleton`` gives one directly; default: the standard
        skeleton.
    start, end : float, optional
        The clip in seconds on the motion's timeline; kinematics are solved for the clip only.
    out_fps, size, views, n_sheet_frames, quiet
        As in :func:`render`.
    title : str, optional
        Default: the model's file name, if any.
    ik : bool
        Solve leg IK.
    inputs : iterable of paths
        Files that must not be overwritten.

    Returns
    -------
    Path
    """
    from ..body.kinematics import forward_kinematics
    from ..body.skeleton import standard_skeleton

    output_kind(out_path)
    views, size, fr = check_options(views, size, motion.fps if out_fps is None else out_fps)
    all_inputs = list(inputs) + [p for p in (audio_path, model_path) if p is not None]
    check_output_path(out_path, all_inputs)
    if skeleton is None:
        if model_path is not None:
            from ..body.skeleton import load_skeleton

            skeleton = load_skeleton(model_path)
        else:
            skeleton = standard_skeleton()
    n = motion.n_frames
    if n < 1:
        raise ParameterError("the motion has no frames")
    for name, value in (("--start", start), ("--end", end)):
        if value is not None and not (math.isfinite(value) and value >= 0):
            raise ParameterError(f"{name} must be finite seconds >= 0, got {value}")
    if start is not None and end is not None and not end > start:   # in the user's values, before rounding
        raise ParameterError(f"--end {end:g} s must be after --start {start:g} s")
    f0 = 0 if start is None else int(np.floor(max(0.0, float(start)) * motion.fps))
    f1 = n if end is None else int(min(n, np.ceil(float(end) * motion.fps) + 1))
    if f0 >= n:
        raise ParameterError(f"--start {start:g} s is past the end of the motion ({motion.duration:.2f} s)")
    if f1 <= f0:
        raise ParameterError(f"--end {end:g} s must be after --start {start:g} s")
    # Solve the kinematics of the clip only: IK is the slow part of a long dance.
    world, _ = forward_kinematics(motion.frames(f0, f1), skeleton, ik=ik)
    if title is None:
        title = f"{Path(model_path).name}" if model_path is not None else ""
    return render(world, skeleton.parents, out_path, fps=motion.fps, audio_path=audio_path,
                  audio_offset=-audio_start_frame / motion.fps,
                  beat_times=None if grid is None else grid.times,
                  downbeat_times=None if grid is None else grid.downbeats, title=title, size=size,
                  views=views, start=start, end=end, bone_names=list(skeleton.names), out_fps=fr,
                  n_sheet_frames=n_sheet_frames, first_frame=f0, inputs=inputs, quiet=quiet)
