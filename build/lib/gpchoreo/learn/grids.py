"""Where a training motion's beat grid comes from, and the check of a song's offset against the dance.

A beats file, the song (tracked once per song and process), a fixed tempo, or the motion itself
(:mod:`gpchoreo.music.motion_beats`), in that order of priority.
"""

from __future__ import annotations

import functools

import numpy as np

from ..music.beatgrid import BeatGrid
from .corpus import CorpusEntry


@functools.lru_cache(maxsize=8)
def _song_grid(path: str) -> BeatGrid:
    """Tracked beats of a song, cached: several motions (model fits, dancers) often share one."""
    from ..music.tracking import track_beats
    from ..io.audio import load_audio
    samples, sr = load_audio(path)
    return track_beats(samples, sr, name=path)


def grid_for_entry(entry: CorpusEntry, motion, song: BeatGrid | None = None,
                   world_positions=None) -> tuple[BeatGrid, str]:
    """The beat grid of a training motion in motion time (seconds from VMD frame 0).

    Priority: a beats file, the song audio (tracked), a fixed bpm + offset, a bpm with the
    bar phase from the motion, and finally tempo and phase from the motion alone. ``song``, when
    given, is the song's grid already tracked (in audio time), used instead of tracking it again;
    ``world_positions``, the motion's forward kinematics on the standard skeleton, when computed already.
    """
    shift = entry.audio_start_frame / motion.fps
    if entry.beats is not None:
        from ..music.beatgrid import read_grid
        return read_grid(entry.beats).offset(shift), "beats file"
    if entry.audio is not None:
        grid = song if song is not None else _song_grid(str(entry.audio))
        return grid.offset(shift), "audio"
    if entry.bpm is not None and entry.offset is not None:
        return BeatGrid.from_bpm(entry.bpm, entry.offset, entry.meter or 4, motion.duration), "fixed bpm"
    from ..errors import NoBeatError
    from ..music.motion_beats import grid_from_motion
    if entry.bpm is not None:
        try:
            return grid_from_motion(motion, meter=entry.meter or 4, bpm=entry.bpm, name=str(entry.motion),
                                    world_positions=world_positions), \
                "bpm + motion phase"
        except NoBeatError:
            meter = entry.meter or 4
            if motion.duration + 0.5 / motion.fps < meter * 60.0 / entry.bpm:
                raise
            # Too short to find a bar phase (a one-bar loop): loops and clips start on a downbeat.
            return BeatGrid.from_bpm(entry.bpm, 0.0, meter, motion.duration + 1.0 / motion.fps), \
                "bpm, starting on a downbeat"
    return grid_from_motion(motion, meter=entry.meter or 4, name=str(entry.motion),
                            world_positions=world_positions), "motion"


#: A dance whose pauses sit more than this many frames off its song's beats gets a warning.
MAX_SONG_LAG = 2


def check_song_offset(entry: CorpusEntry, motion, grid: BeatGrid, world_positions=None) -> str | None:
    """A warning when a dance's kinematic beats disagree with its song's grid, else None.

    A real dance made for its song pauses on the song's beats; when its pauses sit more than
    :data:`MAX_SONG_LAG` frames off them, the song offset (``audio_start_frame``) is probably wrong.
    The message names the offset that would fit. The grid is used as given: a user's offset is
    never corrected silently. ``world_positions``: as for :func:`grid_for_entry`.
    """
    from ..music.motion_beats import grid_lag
    lag, n = grid_lag(motion, grid, world_positions=world_positions)
    if n == 0 or abs(lag) <= MAX_SONG_LAG:
        return None
    fit = entry.audio_start_frame + lag
    if fit < 0:   # offsets start at frame 0: name the first one a whole number of beats later
        beat = motion.fps * 60.0 / grid.tempo
        fit = int(round(fit + np.ceil(-fit / beat) * beat))
    return (f"its pauses fall {abs(lag)} frames {'before' if lag < 0 else 'after'} its song's beats at "
            f"audio_start_frame = {entry.audio_start_frame}; audio_start_frame = {fit} "
            f"would fit, or a whole number of beats from it (the offset was used as given; check it)")
