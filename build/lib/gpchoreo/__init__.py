"""gpchoreo: automatic MikuMikuDance choreography after Fukayama & Goto (ACE 2014).

The Python API. Every function takes keyword-only options and accepts either a path or data
already loaded::

    import gpchoreo

    grid = gpchoreo.track_beats("song.mp3")                 # BeatGrid: beats [s], bars, meter
    motion = gpchoreo.dance("song.mp3", seed=7)             # Motion on the built-in style
    motion.to_vmd("dance.vmd")                              # plays on any standard MMD model
    report = gpchoreo.evaluate(motion, song="song.mp3")     # beat alignment, smoothness, feet, ...
    style = gpchoreo.train(["dances/"])                     # learn a style from .vmd files

Time is in seconds, tempo in BPM; arrays put time first. The stages live in sub-packages that
follow the data flow: :mod:`gpchoreo.io` (bytes <-> arrays), :mod:`gpchoreo.body` (motions,
skeletons, poses), :mod:`gpchoreo.music` (beat grids), :mod:`gpchoreo.learn` (bar GPs,
X-means, styles), :mod:`gpchoreo.make` (new dances), :mod:`gpchoreo.measure` (metrics) and
:mod:`gpchoreo.show` (previews).
"""

from __future__ import annotations

import importlib
import os
from dataclasses import replace
from typing import TYPE_CHECKING

from .errors import GpchoreoError, InvalidFileError, NoBeatError, ParameterError

__version__ = "0.1.0"

if TYPE_CHECKING:  # the annotations below; at run time these load lazily (see __getattr__)
    from .body.motion import Motion
    from .learn.style import Style
    from .make.options import DanceOptions
    from .music.beatgrid import BeatGrid
    from .music.grid_options import GridOptions

# Loaded on first use, so that `import gpchoreo` (and the command line's start) stays light.
_LAZY = {
    "Motion": "body.motion", "load_motion": "body.motion",
    "Style": "learn.style", "load_style": "learn.style", "load_default_style": "learn.style",
    "save_style": "learn.style", "DanceOptions": "make.options", "BeatGrid": "music.beatgrid",
    "read_grid": "music.beatgrid", "GridOptions": "music.grid_options",
}


def __getattr__(name):
    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))

__all__ = ["train", "dance", "track_beats", "evaluate", "load_style", "load_default_style", "save_style",
           "load_motion", "read_grid", "Style", "Motion", "BeatGrid", "GridOptions", "DanceOptions",
           "GpchoreoError", "InvalidFileError", "NoBeatError", "ParameterError", "__version__"]


def _song(song):
    """(samples, sr, name) of a song given as a path or as ``(samples, sr)``."""
    if isinstance(song, (str, os.PathLike)):
        from .io.audio import load_audio

        samples, sr = load_audio(song)
        return samples, sr, os.fspath(song)
    try:
        samples, sr = song
    except (TypeError, ValueError):
        raise ParameterError("a song is a path to an audio file or a (samples, sample_rate) pair") from None
    import numpy as np

    samples = np.asarray(samples, dtype=np.float32)
    if samples.ndim != 1:
        raise ParameterError(f"song samples must be mono, shape (n,); got shape {samples.shape}")
    if not (isinstance(sr, (int, np.integer)) and sr > 0):
        raise ParameterError(f"the sample rate must be a positive whole number of Hz, got {sr!r}")
    return samples, int(sr), "<audio>"


def _grid(grid, samples, sr, name) -> BeatGrid:
    """A BeatGrid from what the caller gave: None (track), GridOptions, a BeatGrid or a beat-file path."""
    from .music.beatgrid import BeatGrid
    from .music.grid_options import GridOptions, grid_for_song

    if isinstance(grid, BeatGrid):
        return grid
    if isinstance(grid, (str, os.PathLike)):
        grid = GridOptions(beats=grid)
    if grid is not None and not isinstance(grid, GridOptions):
        raise ParameterError(f"grid must be a BeatGrid, GridOptions or a beat file's path, got {type(grid).__name__}")
    return grid_for_song(name if name != "<audio>" else None, grid, samples=samples, sr=sr)


def track_beats(song, *, options: GridOptions | None = None) -> BeatGrid:
    """The beat grid of a song: beat times, beat-in-bar numbers, bars and meter.

    Parameters
    ----------
    song : str or PathLike or (ndarray, int)
        An audio file (wav, flac, ogg, mp3, m4a, ...) or mono samples, shape (n,), with their
        sample rate in Hz.
    options : GridOptions, optional
        A beat file, a fixed tempo, the meter, a downbeat shift or the tracker (default: track with
        the built-in tracker).

    Returns
    -------
    BeatGrid
        Times in seconds of the song.

    Raises
    ------
    NoBeatError
        Silence, noise or speech: no beat to dance to.
    """
    samples, sr, name = _song(song)
    return _grid(options, samples, sr, name)


def dance(song, *, style=None, seed: int | None = None, grid=None, options: DanceOptions | None = None,
          face: str = "full") -> Motion:
    """A new MMD dance for a song.

    Parameters
    ----------
    song : str or PathLike or (ndarray, int)
        An audio file, or mono samples, shape (n,), with their sample rate in Hz.
    style : str or PathLike or Style, optional
        A style file from :func:`train` / ``gpchoreo train``, or a Style (default: the built-in style).
    seed : int, optional
        Same song + style + seed = the same dance, byte for byte (default: ``options.seed``, 0).
    grid : BeatGrid or GridOptions or str or PathLike, optional
        The song's beats: a grid, how to get one, or a beat file (default: track the song).
    options : DanceOptions, optional
        Variety, pins, speed warp ("zip"), render mode, music-structure repeats, ...
    face : {"full", "eyes", "off"}
        The model's face as morph keys (``Motion.morph_keys``): lip sync from the song's voice, blinks and the
        style's expressions (full); blinks only (eyes); none (off). A song given as samples is mono: its voice
        is found less well than in a stereo file's centre.

    Returns
    -------
    Motion
        Dense 30 fps motion with its face; :meth:`Motion.to_vmd` writes both.
    """
    from .learn.style import Style, load_default_style, load_style
    from .make.options import DanceOptions
    from .make.pipeline import dance_song

    if style is None:
        style = load_default_style()
    elif not isinstance(style, Style):
        style = load_style(style)
    o = options if options is not None else DanceOptions()
    if seed is not None:
        o = replace(o, seed=seed)
    from .make.face import FaceOptions

    face_options = FaceOptions(mode=face, seed=o.seed)
    if isinstance(song, (str, os.PathLike)) and face != "off":
        from .io.audio import load_audio_channels

        samples, channels, sr = load_audio_channels(song)      # decoded once, as `gpchoreo dance` does
        name = os.fspath(song)
    else:
        samples, sr, name = _song(song)
        channels = samples
    result = dance_song(samples, sr, style, _grid(grid, samples, sr, name), o)
    motion = result.motion
    if face != "off":
        from .learn.face_stats import face_stats_of
        from .make.face import face_for_dance

        motion.morph_keys = face_for_dance(result, channels, sr, face_stats_of(style), face_options)
    return motion


def train(inputs, *, grid: GridOptions | None = None, audio=None, audio_start_frame: int = 0, seed: int = 0,
          max_clusters: int = 64, mirror: bool = False, jobs: int | None = None, cache: bool = True,
          client=None) -> Style:
    """Learn a dance style from .vmd motions.

    Parameters
    ----------
    inputs : str or PathLike or list of them
        .vmd files, folders of them, or a ``corpus.toml`` manifest (see the README).
    grid : GridOptions, optional
        For .vmd files given directly: their beat file (audio time), or ``bpm`` / ``offset``
        (first downbeat, seconds of motion time) / ``meter``. Default: the grid comes from each
        dance's song when the manifest names one, else from the motion itself.
    audio : str or PathLike, optional
        The song of the single .vmd given (beats tracked from it).
    audio_start_frame : int
        The motion frame that plays at audio time 0 (with ``audio`` or a beat file).
    seed : int
        Seeds X-means.
    max_clusters : int
        Upper bound on the number of clusters.
    mirror : bool
        Also learn the left-right mirror image of every bar (twice the moves, for a small corpus).
    jobs : int, optional
        Worker processes for the per-motion analysis and GP fits (default: all cores; 1 = this process).
    cache : bool
        Reuse per-motion results from the user's cache folder (deleting that folder is always safe).
    client : dask.distributed.Client, optional
        Run the per-motion work as tasks on this Dask cluster (``pip install gpchoreo[dask]``).
        The style is the same, byte for byte, whichever of the three runs it.

    Returns
    -------
    Style
        Save it with :func:`save_style`; :func:`gpchoreo.learn.training.train_style` also gives
        the training report.
    """
    from .learn.corpus import collect_entries
    from .learn.training import train_style
    from .music.grid_options import GridOptions

    if isinstance(inputs, (str, os.PathLike)):
        inputs = [inputs]
    g = grid if grid is not None else GridOptions()
    entries = collect_entries(list(inputs), audio=audio, beats=g.beats, bpm=g.bpm, offset=g.offset,
                              meter=g.meter, audio_start_frame=audio_start_frame)
    from .learn.compute import ComputeOptions
    style, _ = train_style(entries, seed=seed, max_clusters=max_clusters, mirror=mirror,
                           compute=ComputeOptions(jobs=jobs, cache=cache, client=client))
    return style


def evaluate(dance, *, song, grid=None, audio_start_frame: int = 0, skeleton=None, ref=None) -> dict:
    """Dance metrics of a motion against its song: beat alignment, join smoothness, foot contact, ...

    Parameters
    ----------
    dance : Motion or str or PathLike
        The dance, or its .vmd file.
    song : str or PathLike or (ndarray, int)
        Its song (an audio file, or mono samples with their sample rate).
    grid : BeatGrid or GridOptions or str or PathLike, optional
        The song's beats (default: tracked from the song).
    audio_start_frame : int
        The motion frame that plays at audio time 0.
    skeleton : Skeleton, optional
        The model to measure on (default: the standard skeleton).
    ref : str or PathLike, optional
        A real face track (.vmd) for the same song and start frame: the face measures then compare the
        dance's mouth with it.

    Returns
    -------
    dict
        Metric name -> value (:data:`gpchoreo.measure.evaluate.METRICS` describes each; the ``face_*``
        measures of :data:`gpchoreo.measure.face_metrics.FACE_METRICS` too when the dance has a face).
    """
    from .body.motion import Motion, load_motion
    from .io.vmd import VmdMotion, read_vmd
    from .measure.evaluate import evaluate_motion
    from .measure.face_metrics import face_measures

    if isinstance(dance, Motion):
        motion = dance
        face = VmdMotion(morph_keys=motion.morph_keys) if motion.morph_keys is not None else VmdMotion()
        n_frames = motion.start_frame + motion.n_frames
    else:
        face = read_vmd(dance)
        motion = load_motion(dance)
        n_frames = max(face.n_frames, motion.n_frames)
    samples, sr, name = _song(song)
    result = evaluate_motion(motion, _grid(grid, samples, sr, name), audio_start_frame, skeleton=skeleton,
                             duration=len(samples) / sr)
    if len(face.morph_keys) or ref is not None:
        result.update(face_measures(face, read_vmd(ref) if ref is not None else None, n_frames=n_frames))
    return result
