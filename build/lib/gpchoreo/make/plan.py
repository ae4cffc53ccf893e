"""Planning a dance: what every bar of the song plays, decided once, before anything is rendered.

The data goes one way: song -> grid (:func:`~gpchoreo.make.timeline.fit_grid_to_song`) -> structure repeats
(:func:`gpchoreo.music.structure.repeated_bars`) -> :class:`DancePlan` (a cluster per bar, a real bar of it per
bar, how each move is played, where every frame sits) -> frames (:mod:`gpchoreo.make.render`). Every output made
for a dance (the body, a face, a camera) reads the plan; none reaches into another's renderer.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError
from ..learn.style import Style
from ..music.beatgrid import BeatGrid
from .options import DanceOptions
from .sequence import choose_sequence, join_costs, transition_log_prob
from .timeline import MODEL_BEATS, FramePlan, output_times, plan_frames


@dataclass(frozen=True)
class DancePlan:
    """Everything decided about a dance before it is rendered.

    Attributes
    ----------
    grid : BeatGrid
        The song's grid cut to the bars the song covers (audio seconds).
    clusters : ndarray of int, shape (n_bars,)
        The cluster (move family) of every bar.
    members : ndarray of int, shape (n_bars,), or None
        The real training bar (style member) each bar plays; None when bars play cluster curves.
    gain : ndarray, shape (n_members,), or None
        Amplitude gain of every style member at the song's tempo (:func:`~gpchoreo.make.moves.tempo_gain`).
    shifts : dict of int -> float, or None
        Move (member or cluster) -> bar-phase shift that puts its pauses on the beats.
    frames : FramePlan
        Bar, phase and blend progress of every output frame.
    times : ndarray, shape (n_frames,)
        Audio time of every output frame, seconds (frame ``audio_start_frame`` is audio time 0).
    repeats : dict of int -> int
        Bar j -> the earlier bar whose move it repeats (the structure copies the plan honoured).
    options : DanceOptions
    song_duration : float
        Length of the song, seconds.
    travel, offsets : ndarray, shape (n_bars, d), or None
        Each bar's travel and its mean position on the stage (:func:`gpchoreo.make.stage.stage_path`);
        None for a dancer on the spot (``--in-place``, a render of cluster curves, a style without travel).
    """

    grid: BeatGrid
    clusters: np.ndarray
    members: np.ndarray | None
    gain: np.ndarray | None
    shifts: dict | None
    frames: FramePlan
    times: np.ndarray
    options: DanceOptions
    repeats: dict = field(default_factory=dict)
    song_duration: float = 0.0
    travel: np.ndarray | None = None
    offsets: np.ndarray | None = None

    @property
    def fps(self) -> float:
        """Output frames per second."""
        return self.options.fps

    @property
    def cluster_render(self) -> str:
        """How a cluster's curve is rendered where a bar plays its cluster (``"sharp"`` under member rendering)."""
        render = self.options.render
        return "sharp" if render == Style.MEMBER_RENDER else render

    @property
    def n_frames(self) -> int:
        return len(self.times)


def plan_dance(style: Style, grid: BeatGrid, duration: float, options: DanceOptions | None = None,
               repeats: dict | None = None) -> DancePlan:
    """Decide a new dance for a song: a cluster and a real bar per bar, how each is played, the frames' timeline.

    Parameters
    ----------
    style : Style
    grid : BeatGrid
        The song's beats, audio seconds, already cut to the bars the song covers
        (:func:`~gpchoreo.make.timeline.fit_grid_to_song`; the structure analysis that finds ``repeats``
        numbers the same bars).
    duration : float
        Song length, seconds; the frames cover it.
    options : DanceOptions, optional
        Seed, variety, pins, speed warp, render mode, ... (defaults: :class:`DanceOptions`).
    repeats : dict of int -> int, optional
        Bar j -> an earlier bar i whose music it repeats (bar indices from 0;
        :func:`gpchoreo.music.structure.repeated_bars`): bar j dances bar i's move family, as
        choreographies repeat a chorus, a fresh member of it or exactly bar i's as
        ``options.structure`` says (``"off"``: ignored). User pins win.

    Returns
    -------
    DancePlan

    Raises
    ------
    ParameterError
        When a pin names a bar the song does not have or a cluster the style does not have.
    """
    o = options if options is not None else DanceOptions()
    fps = o.fps
    pins = _checked_pins(o, grid, style)
    rng = np.random.default_rng(o.seed)
    by_member = o.render == Style.MEMBER_RENDER
    clusters, copies = _choose_clusters(style, grid, o, pins, repeats, rng)
    times = output_times(duration, o.audio_start_frame, fps)
    frames = plan_frames(grid, times, o.zip, blend_beats=o.blend_beats, model_beats=MODEL_BEATS)
    members = gain = shifts = travel = offsets = None
    if by_member:
        from .members import choose_members
        from .stage import StageLimits, has_travel, stage_path, style_habits, style_stage
        bar_tempo = bar_tempi(grid)
        stage = None if o.in_place or not has_travel(style) else StageLimits(*(o.stage or style_stage(style)))
        members = choose_members(style, clusters, bar_tempo, rng, variety=o.variety, repeats=copies,
                                 options=o.member_options, blend_fraction=1.0 / max(1, grid.meter),
                                 repeat_mode="exact" if o.structure == "exact" else "moves",
                                 join_scale=o.join_scale, stage=stage, habits=style_habits(style))
        if stage is not None:
            travel, offsets = stage_path(style, members, stage)
        if o.amplitude > 0:
            from .moves import tempo_gain
            gain = tempo_gain(style.member_tempo(), float(np.median(bar_tempo)), o.amplitude, o.max_gain)
    if o.align_moves:
        from .moves import move_phase_shifts
        # what plays in each bar: a member (its own model, scaled by its gain) or the cluster's curve
        played = members if by_member else clusters
        model = style.member_renderer(gain=gain) if by_member else style.renderer(o.render)
        shifts = move_phase_shifts(style, played, model, fps)
    return DancePlan(grid=grid, clusters=clusters, members=members, gain=gain, shifts=shifts, frames=frames,
                     times=times, options=o, repeats=copies, song_duration=float(duration), travel=travel,
                     offsets=offsets)


def bar_tempi(grid: BeatGrid) -> np.ndarray:
    """Tempo of every bar of a grid, BPM, shape (n_bars,): its beats over its length."""
    bars = np.asarray(grid.bars)
    beats = np.asarray(grid.times)
    n_beats = np.searchsorted(beats, bars[:, 1] - 1e-6) - np.searchsorted(beats, bars[:, 0] - 1e-6)
    return 60.0 * np.maximum(n_beats, 1) / np.maximum(bars[:, 1] - bars[:, 0], 1e-6)


def _checked_pins(o: DanceOptions, grid: BeatGrid, style: Style) -> dict:
    """The user's pins (bar from 0 -> cluster), each checked against the song's bars and the style's clusters."""
    pins = o.bar_pins()
    for b, c in pins.items():
        if not 0 <= b < grid.n_bars:
            raise ParameterError(f"--pin {b + 1}={c}: the song has {grid.n_bars} bars, numbered 1..{grid.n_bars}")
        if not 0 <= c < style.n_clusters:
            raise ParameterError(f"--pin {b + 1}={c}: the style has {style.n_clusters} clusters, "
                                 f"numbered 0..{style.n_clusters - 1}")
    return pins


def _choose_clusters(style: Style, grid: BeatGrid, o: DanceOptions, pins: dict, repeats: dict | None,
                     rng: np.random.Generator) -> tuple[np.ndarray, dict]:
    """A cluster per bar under the connectivity constraints, the pins and the music's repeats.

    Returns
    -------
    clusters : ndarray of int, shape (n_bars,)
    copies : dict of int -> int
        The repeats honoured (bar j copies bar i's move; pinned bars excluded).
    """
    from ..body import pose_ops

    # A run longer than the song is no constraint; capping it keeps the sequencer's state space
    # (cluster x run length) bounded by the song, not by the option.
    max_repeat = min(o.max_repeat, grid.n_bars)
    blend_fraction = 1.0 / max(1, grid.meter)
    if o.render == Style.MEMBER_RENDER:
        from .members import member_join_costs
        cost = member_join_costs(style, blend_fraction=blend_fraction, join_scale=o.join_scale)
    else:
        cost = join_costs(style.renderer(o.render), style.n_clusters, style.feature_scale,
                          pose_ops.quat_groups(style.encoder()), blend_fraction=blend_fraction)
    log_trans = transition_log_prob(style.transitions)
    eligible = _eligible(style, o.min_support)
    clusters = choose_sequence(grid.n_bars, cost, log_trans, rng, variety=o.variety, pins=pins,
                               max_repeat=max_repeat, eligible=eligible)
    copies = {j: i for j, i in (repeats or {}).items()
              if 0 <= i < j < grid.n_bars and j not in (pins or {})} if o.structure != "off" else {}
    if copies:
        # Second pass: the repeated bars copy their source's move; the sources keep theirs, and
        # the bars in between are drawn again around these pins (connectivity still holds).
        fixed = dict(pins or {})
        for j, i in sorted(copies.items()):
            fixed.setdefault(i, int(clusters[i]))
            fixed[j] = fixed[i]
        clusters = choose_sequence(grid.n_bars, cost, log_trans, rng, variety=o.variety, pins=fixed,
                                   max_repeat=max_repeat, eligible=eligible)
    return clusters, copies


def _eligible(style: Style, min_support: int) -> np.ndarray:
    """Clusters with enough support; all of them when none has (a tiny style)."""
    ok = style.cluster_support() >= min_support
    return ok if ok.any() else np.ones(style.n_clusters, dtype=bool)
