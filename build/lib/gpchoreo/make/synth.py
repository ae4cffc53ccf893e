"""A new dance for a song in one call: plan it (:mod:`gpchoreo.make.plan`), then render it (:mod:`gpchoreo.make.render`)."""

from __future__ import annotations

import numpy as np

from ..body.motion import Motion
from ..learn.style import Style
from ..music.beatgrid import BeatGrid
from .options import DanceOptions
from .plan import plan_dance
from .render import render_plan
from .timeline import fit_grid_to_song


def synthesize(style: Style, grid: BeatGrid, duration: float, options: DanceOptions | None = None,
               repeats: dict | None = None) -> tuple[Motion, np.ndarray]:
    """A new dance for a song: its grid cut to the song (:func:`~gpchoreo.make.timeline.fit_grid_to_song`),
    :func:`~gpchoreo.make.plan.plan_dance`, then :func:`~gpchoreo.make.render.render_plan` (their parameters;
    see there; ``repeats`` number the bars of the cut grid).

    Returns
    -------
    motion : Motion
        Dense motion of the encoder's bones at ``options.fps``, frame 0 = VMD frame 0.
    clusters : ndarray of int, shape (n_bars,)
        The cluster of every bar.
    """
    o = options if options is not None else DanceOptions()
    grid = fit_grid_to_song(grid, -o.audio_start_frame / o.fps, duration)
    plan = plan_dance(style, grid, duration, o, repeats=repeats)
    return render_plan(style, plan), plan.clusters
