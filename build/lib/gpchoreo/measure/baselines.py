"""Baseline dances to measure gpchoreo against (issue "Measuring dances").

Four systems, each a plain function returning ``(Motion, per-bar labels or None)``:

- :func:`real_dance`: a real dance for its own song (the upper reference);
- :func:`random_bars`: random real bars from a training corpus pasted onto the new song's bars,
  each real bar's encoded poses resampled by bar phase onto the new bar's frames — no GP, no
  connectivity, no blending (the lower reference: real moves, no choreography);
- :func:`paper`: Fukayama & Goto (2014) as written — 1-bar GP models, every cluster represented
  by its centroid, a uniformly random first cluster, then a sequence chosen by the connectivity
  of joins alone (no real-dance transition evidence, no support floor), linear interpolation
  (slerp for rotations) into the next bar during its last beat ("the fourth beat");
- :func:`gpchoreo_default`: :func:`gpchoreo.make.synth.synthesize` with its defaults.

Where the paper is silent, :func:`paper` keeps gpchoreo's choices: how freely the sequence is
sampled (``variety``), the repeat cap (without one, pure connectivity keeps one cluster for the
whole song, since a cluster joins itself at zero cost), and the lead-in / lead-out to a standing
pose at the song's edges. It does not clamp the feet above the floor (the paper does not).
"""

from __future__ import annotations

import numpy as np

from ..music.beatgrid import BeatGrid
from ..errors import ParameterError
from ..body.motion import Motion

#: System names as the CLI and benchmarks spell them.
SYSTEMS = ("real", "random-bars", "paper", "gpchoreo")


def _frame_times(duration: float, audio_start_frame: int, fps: float) -> np.ndarray:
    if not (np.isfinite(duration) and duration > 0):
        raise ParameterError(f"song duration must be positive, got {duration}")
    if audio_start_frame < 0:
        raise ParameterError(f"audio_start_frame must be >= 0, got {audio_start_frame}")
    n_frames = int(audio_start_frame + np.ceil(duration * fps)) + 1
    return (np.arange(n_frames) - audio_start_frame) / fps


def real_dance(path) -> Motion:
    """A real dance (.vmd) as a dense 30 fps motion; evaluate it with the song's own audio_start_frame."""
    from ..body.motion import load_motion
    return load_motion(path)


def corpus_bars_of(entries, encoder=None) -> list:
    """Every moving full bar of the corpus entries (:class:`gpchoreo.learn.bars.Bar`, bar-normalised poses)."""
    from ..body.pose import PoseEncoder
    from ..learn.training import TrainReport, corpus_bars

    bars, _, _, _ = corpus_bars(list(entries), encoder or PoseEncoder(), TrainReport())
    if not bars:
        raise ParameterError("random bars: no corpus entry yields a usable bar")
    return bars


def resample_bar(bar, phases: np.ndarray) -> np.ndarray:
    """A real bar's poses at other bar phases, shape (len(phases), n_dims).

    Linear in phase between the bar's frames, held at its first / last frame outside them (a real
    bar is not periodic: its end does not wrap to its start). Quaternions come out slightly short
    of unit length; :meth:`PoseEncoder.inverse_transform` renormalises them.
    """
    src_ph = np.asarray(bar.phases, dtype=np.float64)
    src = np.asarray(bar.poses, dtype=np.float64)
    ph = np.clip(np.asarray(phases, dtype=np.float64), src_ph[0], src_ph[-1])
    j = np.clip(np.searchsorted(src_ph, ph, side="right") - 1, 0, len(src_ph) - 2)
    span = src_ph[j + 1] - src_ph[j]
    w = np.where(span > 0, (ph - src_ph[j]) / np.where(span > 0, span, 1.0), 0.0)
    return (1.0 - w)[:, None] * src[j] + w[:, None] * src[j + 1]


def random_bars(source, grid: BeatGrid, duration: float, seed: int = 0, encoder=None,
                audio_start_frame: int = 0, fps: float = 30.0, model_name: str = "") -> tuple[Motion, np.ndarray]:
    """Random real bars pasted onto a song's bars: no GP, no constraints, no blending.

    Parameters
    ----------
    source : list of CorpusEntry or list of Bar
        The training corpus, or its bars already cut (:func:`corpus_bars_of`, same ``encoder``).
    grid : BeatGrid
        The new song's beats, audio seconds.
    duration : float
        Song length, seconds; the motion covers it (plus ``audio_start_frame`` frames before it).
    seed : int
        Which bars are drawn (uniformly, with replacement).
    encoder : PoseEncoder, optional
        Default ``PoseEncoder()``.
    audio_start_frame : int
        The motion frame at which the song starts.

    Returns
    -------
    motion : Motion
        Dense motion of the encoder's bones; frames outside the song's bars stand at rest.
    picks : ndarray of int, shape (n_bars,)
        Index into the source bars of the bar pasted onto each song bar.
    """
    from ..body import pose_ops
    from ..learn.bars import Bar
    from ..body.pose import PoseEncoder
    from ..make.timeline import plan_frames

    encoder = encoder or PoseEncoder()
    source = list(source)
    bars = source if source and all(isinstance(b, Bar) for b in source) else corpus_bars_of(source, encoder)
    if not bars:
        raise ParameterError("random bars: no source bars")
    if grid.n_bars < 1:
        raise ParameterError(f"the song ({duration:.1f} s) is shorter than one bar: no full bar in its beat grid")
    d = bars[0].poses.shape[1]
    if d != encoder.n_dims_:
        raise ParameterError(f"source bars have {d} pose dims, the encoder {encoder.n_dims_}")
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, len(bars), size=grid.n_bars)
    times = _frame_times(duration, audio_start_frame, fps)
    plan = plan_frames(grid, times, 0.0)
    poses = np.broadcast_to(pose_ops.rest_pose(encoder), (len(times), d)).copy()
    for k in range(grid.n_bars):
        sel = np.nonzero(plan.bar == k)[0]
        if len(sel):
            poses[sel] = resample_bar(bars[picks[k]], plan.phase[sel])
    motion = encoder.inverse_transform(poses, fps=fps, model_name=model_name)
    return motion, picks


def paper(style, grid: BeatGrid, duration: float, seed: int = 0, audio_start_frame: int = 0,
          fps: float = 30.0, model_name: str = "", variety: float = 1.0,
          max_repeat: int = 2) -> tuple[Motion, np.ndarray]:
    """The paper as written: centroids, random first cluster, connectivity, last-beat blend.

    Parameters
    ----------
    style : Style
    grid : BeatGrid
        The song's beats, audio seconds.
    duration : float
        Song length, seconds.
    seed : int
        The first cluster (uniform over all clusters) and the sampling of the rest.
    variety : float
        Sequencing temperature, as in ``synthesize`` (the paper does not say; 0 = always the
        best-connected next cluster).
    max_repeat : int
        Longest run of one cluster (the paper does not say; see the module docstring).

    Returns
    -------
    motion : Motion
    clusters : ndarray of int, shape (n_bars,)
    """
    from ..make.sequence import choose_sequence, join_costs
    from ..make.render import render_curves
    from ..make.timeline import plan_frames

    if grid.n_bars < 1:
        raise ParameterError(f"the song ({duration:.1f} s) is shorter than one bar: no full bar in its beat grid")
    rng = np.random.default_rng(seed)
    K = style.n_clusters
    first = int(rng.integers(0, K))
    from ..body.pose_ops import quat_groups
    # The paper's bar model is purely circular: no drift term, a linear last-beat blend.
    cost = join_costs(style.renderer("centroid", drift=False), K, style.feature_scale,
                      quat_groups(style.encoder()), blend_fraction=1.0 / max(1, grid.meter))
    # Connectivity alone: the real-dance transition evidence is gpchoreo's addition.
    clusters = choose_sequence(grid.n_bars, cost, np.zeros((K, K)), rng, variety=variety,
                               pins={0: first}, max_repeat=max_repeat, evidence_weight=0.0)
    times = _frame_times(duration, audio_start_frame, fps)
    plan = plan_frames(grid, times, 0.0)
    poses = render_curves(style, clusters, plan, "centroid", blend="linear", drift=False)
    motion = style.encoder().inverse_transform(poses, fps=fps, model_name=model_name)
    return motion, clusters


def gpchoreo_default(style, grid: BeatGrid, duration: float, seed: int = 0, audio_start_frame: int = 0,
                     fps: float = 30.0, model_name: str = "") -> tuple[Motion, np.ndarray]:
    """gpchoreo's own dance: :func:`gpchoreo.make.synth.synthesize` with its defaults."""
    from ..make.options import DanceOptions
    from ..make.synth import synthesize
    return synthesize(style, grid, duration, DanceOptions(seed=seed, audio_start_frame=audio_start_frame,
                                                          fps=fps, model_name=model_name))


def generate(system: str, grid: BeatGrid, duration: float, seed: int = 0, style=None, corpus=None,
             audio_start_frame: int = 0, model_name: str = "") -> tuple[Motion, np.ndarray | None]:
    """Run one generating system by name: ``"random-bars"`` (needs ``corpus``: entries or bars),
    ``"paper"`` or ``"gpchoreo"`` (need ``style``). Returns (motion, per-bar clusters or None)."""
    if system == "random-bars":
        if corpus is None:
            raise ParameterError("the random-bars baseline needs a training corpus (--corpus MANIFEST)")
        motion, _ = random_bars(corpus, grid, duration, seed, encoder=style.encoder() if style else None,
                                audio_start_frame=audio_start_frame, model_name=model_name)
        return motion, None  # its picks are source bars, not clusters
    if system in ("paper", "gpchoreo"):
        if style is None:
            raise ParameterError(f"the {system} system needs a style")
        fn = paper if system == "paper" else gpchoreo_default
        return fn(style, grid, duration, seed, audio_start_frame=audio_start_frame, model_name=model_name)
    raise ParameterError(f"unknown system {system!r}; generating systems: random-bars, paper, gpchoreo")
