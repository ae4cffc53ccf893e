"""A dance for a decoded song, in one call: grid fitted to the song -> structure repeats -> plan -> frames.

New outputs made beside the body (a face, a camera) take the :class:`Dance` (its plan, grid and motion); see
``docs/architecture.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..body.motion import Motion
from ..learn.style import Style
from ..music.beatgrid import BeatGrid
from .options import DanceOptions
from .plan import DancePlan, plan_dance
from .render import render_plan
from .timeline import fit_grid_to_song

__all__ = ["Dance", "dance_song"]


@dataclass(frozen=True)
class Dance:
    """What :func:`dance_song` made: the motion, the plan it was rendered from, and the music's repeats.

    The grid, the clusters and the song's length are the plan's (read through the properties below; one copy).

    Attributes
    ----------
    motion : Motion
        The dance, dense at ``options.fps``; frame ``audio_start_frame`` plays at audio time 0.
    plan : DancePlan
        What every bar plays and where every frame sits (:func:`gpchoreo.make.plan.plan_dance`).
    repeats : dict of int -> int
        Bar j (from 0) -> the earlier bar whose music it repeats, as the structure analysis found it (the
        plan's own ``repeats`` are those it honoured: pinned bars drop out). A face and a camera follow the
        music's repeats.
    """

    motion: Motion
    plan: DancePlan
    repeats: dict = field(default_factory=dict)

    @property
    def grid(self) -> BeatGrid:
        """The song's grid cut to the bars the song covers (audio seconds)."""
        return self.plan.grid

    @property
    def clusters(self) -> np.ndarray:
        """The cluster (move family) of every bar, shape (n_bars,)."""
        return self.plan.clusters

    @property
    def song_duration(self) -> float:
        """Length of the song, seconds."""
        return self.plan.song_duration

    @property
    def danced_share(self) -> float:
        """The share of the song that the grid's bars cover (the rest holds the neutral pose)."""
        bars = np.asarray(self.grid.bars).reshape(-1, 2)
        d = self.song_duration
        covered = np.clip(np.minimum(bars[:, 1], d) - np.maximum(bars[:, 0], 0.0), 0.0, None).sum()
        return float(covered) / d if d > 0 else 0.0


def dance_song(samples, sr: int, style: Style, grid: BeatGrid, options: DanceOptions | None = None) -> Dance:
    """Make a dance for a decoded song on a given beat grid.

    Parameters
    ----------
    samples : ndarray of float, shape (n,)
        The song, mono.
    sr : int
        Sample rate, Hz.
    style : Style
    grid : BeatGrid
        The song's beats in audio seconds (from tracking, a beat file or a fixed tempo).
    options : DanceOptions, optional

    Returns
    -------
    Dance
    """
    o = options if options is not None else DanceOptions()
    duration = len(samples) / sr
    grid = fit_grid_to_song(grid, -o.audio_start_frame / o.fps, duration)
    repeats = {}
    if o.structure != "off":
        from ..music.structure import repeated_bars
        repeats = repeated_bars(samples, sr, grid)
    plan = plan_dance(style, grid, duration, o, repeats=repeats)
    return Dance(motion=render_plan(style, plan), plan=plan, repeats=repeats)
