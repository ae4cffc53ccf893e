"""How a dance is made: :class:`DanceOptions`, checked once, passed down instead of a dozen arguments."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

from ..body.motion import MAX_AUDIO_START_FRAME
from ..errors import ParameterError
from ..io.vmd import check_model_name

__all__ = ["DanceOptions", "RENDER_MODES", "BLENDS", "KEY_MODES", "STRUCTURE_MODES", "MAX_AUDIO_START_FRAME"]

RENDER_MODES = ("members", "sharp", "medoid", "centroid")
STRUCTURE_MODES = ("moves", "exact", "off")
BLENDS = ("smooth", "linear")
KEY_MODES = ("full", "reduced")
# VMD keeps 20 bytes (Shift-JIS) for the model name.


@dataclass(frozen=True)
class DanceOptions:
    """Everything about a dance except the style and the song.

    Parameters
    ----------
    seed : int
        Same style + song + seed = the same dance, byte for byte (0 .. 2**63 - 1).
    variety : float
        Sequencing temperature: 0 = always the best-connected next move; higher = more varied.
    pins : mapping of int -> int
        Bar number -> cluster. Bars count from 1, as previews label them; clusters from 0, as
        ``gpchoreo info STYLE`` lists them.
    zip : float
        Speed warp in [0, 1]: slower along the circle right after each beat, faster before it.
    render : {"members", "sharp", "medoid", "centroid"}
        ``"members"`` (default): every bar plays one real bar (a member) of its cluster, chosen jointly
        over the song (:func:`gpchoreo.make.members.choose_members`); the others play one representative
        curve per cluster (:meth:`gpchoreo.learn.style.Style.model`).
    max_repeat : int
        Longest run of one cluster, in bars, unless pinned.
    structure : {"moves", "exact", "off"}
        What the dance does where the music repeats an earlier section (found by
        :func:`gpchoreo.music.structure.repeated_bars` in :func:`gpchoreo.dance`). ``"moves"``
        (default): the repeated bars dance the earlier bars' move families (the same cluster
        sequence, so a chorus looks like the chorus) but each plays a fresh member of its family,
        the mirror image of the earlier bar's member when the style has it; real dances repeat a
        chorus this way, with almost no bar a near copy of another. ``"exact"``: the repeated bars
        play exactly the earlier bars' members. ``"off"``: no repeats. ``True`` / ``False`` mean
        ``"moves"`` / ``"off"``. With one curve per cluster (``render`` other than ``"members"``)
        ``"moves"`` and ``"exact"`` are the same.
    audio_start_frame : int
        The VMD frame that plays at audio time 0.
    model_name : str
        Written into the VMD header (at most 20 bytes in Shift-JIS).
    fps : float
        Frame rate of the motion (VMD: 30).
    min_support : int
        A cluster is chosen automatically only when this many distinct real bars stand behind it.
    blend : {"smooth", "linear"}
        Weight curve of the last-beat join; "linear" is the paper's.
    foot_lock : bool
        Hold planted feet still.
    blend_beats : float
        Beats at the end of each bar that blend into the next move (1 = the paper's last beat).
    amplitude : float
        With ``render="members"``: a member learned faster than the song plays bigger by
        ``(its tempo / the song's) ** amplitude`` (one learned slower, smaller), within
        [1 / max_gain, max_gain], so that a move keeps about its own speed; 0 = as learned.
    max_gain : float
        Largest amplitude gain (>= 1) of ``amplitude``; its inverse is the smallest.
    align_moves : bool
        Play each move a little ahead or behind (within 0.4 beat) so that its pauses land on the beats.
    join_scale : float
        With ``render="members"``: join costs (cluster sequence and member choice) are divided by the
        joined moves' size to this power (:func:`gpchoreo.make.members.relative_join_scale`). 0 =
        absolute costs (before): they favour small moves, and the dance moved 24 % less than its
        style's bars (docs/variety.md); 1 over-corrects (112 %). 0.5 (default) was
        chosen on the 4 tuning dances (docs/variety.md, "Energy").
    member_options : MemberOptions, optional
        Weights of the member choice (:class:`gpchoreo.make.members.MemberOptions`).
    energy : float or None
        How much the dance moves, as a multiple of the style's typical dancer
        (:func:`gpchoreo.make.energy.style_dancer_energy`: mean joint speed): 1 = like the style's
        dancers, 0.7 calmer, 1.3 livelier. The moves' amplitude is scaled to get there, within
        0.7-1.4 x (:mod:`gpchoreo.make.energy`), so very small or large values stop at those bounds.
        In [0.25, 4]. None (default) = no normalisation: the dance moves as its moves do; on the
        tuning dances a fixed target per style was no closer to the real dancers (docs/variety.md,
        "Energy normalisation").
    stage : (float, float) or None
        ``--stage WxD``: the stage the dancer travels on, width (x) and depth (z) in MMD units. None
        (default): the style's own dancers' (:func:`gpchoreo.make.stage.style_stage`). Travel needs bars
        that play members (``render="members"``) and a style that stores their travel.
    in_place : bool
        ``--in-place``: no travel, the dancer keeps to one spot (for a video that frames one point).

    Raises
    ------
    ParameterError
        On nonsense, naming the option as the command line spells it.
    """

    seed: int = 0
    variety: float = 1.0
    pins: Mapping[int, int] = field(default_factory=dict)
    zip: float = 0.0
    render: str = "members"
    max_repeat: int = 2
    structure: str = "moves"
    audio_start_frame: int = 0
    model_name: str = "gpchoreo"
    fps: float = 30.0
    min_support: int = 3
    blend: str = "smooth"
    foot_lock: bool = True
    blend_beats: float = 1.0
    amplitude: float = 1.0
    max_gain: float = 2.0
    align_moves: bool = True
    member_options: object = None
    join_scale: float = 0.5
    energy: float | None = None
    stage: tuple | None = None
    in_place: bool = False

    def __post_init__(self):
        if not 0 <= self.seed < 2 ** 63:
            raise ParameterError(f"--seed must be a whole number >= 0, got {self.seed}")
        if not (math.isfinite(self.variety) and self.variety >= 0):
            raise ParameterError(f"--variety must be a number >= 0, got {self.variety}")
        if not (math.isfinite(self.zip) and 0 <= self.zip <= 1):
            raise ParameterError(f"--zip must be between 0 and 1, got {self.zip}")
        if self.render not in RENDER_MODES:
            raise ParameterError(f"--render must be one of {', '.join(RENDER_MODES)}, got {self.render!r}")
        if self.structure is True or self.structure is False:      # the bool of the first API
            object.__setattr__(self, "structure", "moves" if self.structure else "off")
        if self.structure not in STRUCTURE_MODES:
            raise ParameterError(f"--structure must be one of {', '.join(STRUCTURE_MODES)}, got {self.structure!r}")
        if self.max_repeat < 1:
            raise ParameterError(f"--max-repeat must be >= 1 (bars in a row), got {self.max_repeat}")
        if not 0 <= self.audio_start_frame <= MAX_AUDIO_START_FRAME:
            raise ParameterError(f"--audio-start-frame must be 0..{MAX_AUDIO_START_FRAME} (one hour), "
                                 f"got {self.audio_start_frame}")
        check_model_name(self.model_name, "--model-name")
        if not (math.isfinite(self.fps) and 1 <= self.fps <= 240):
            raise ParameterError(f"fps must be 1..240, got {self.fps}")
        if self.min_support < 1:
            raise ParameterError(f"min_support must be >= 1, got {self.min_support}")
        if not (math.isfinite(self.blend_beats) and 0 < self.blend_beats <= 4):
            raise ParameterError(f"blend_beats must be in (0, 4] beats, got {self.blend_beats}")
        if not (math.isfinite(self.amplitude) and 0 <= self.amplitude <= 4):
            raise ParameterError(f"amplitude must be in [0, 4], got {self.amplitude}")
        if not (math.isfinite(self.max_gain) and 1 <= self.max_gain <= 4):
            raise ParameterError(f"max_gain must be in [1, 4], got {self.max_gain}")
        if not (math.isfinite(self.join_scale) and 0 <= self.join_scale <= 2):
            raise ParameterError(f"join_scale must be in [0, 2], got {self.join_scale}")
        if self.energy is not None and not (isinstance(self.energy, numbers.Real) and math.isfinite(self.energy)
                                            and 0.25 <= self.energy <= 4):
            raise ParameterError(f"--energy must be a number in [0.25, 4] (1 = the style's dancers), got {self.energy}")
        if self.stage is not None:
            from .stage import StageLimits
            if len(self.stage) != 2:
                raise ParameterError(f"--stage takes WIDTHxDEPTH, got {self.stage!r}")
            StageLimits(float(self.stage[0]), float(self.stage[1]))   # checks the range
            object.__setattr__(self, "stage", (float(self.stage[0]), float(self.stage[1])))
            if self.in_place:
                raise ParameterError("--stage and --in-place: a dancer on the spot uses no stage; give one of them")
        if self.blend not in BLENDS:
            raise ParameterError(f"blend must be one of {', '.join(BLENDS)}, got {self.blend!r}")
        for bar, cluster in self.pins.items():
            if bar < 1 or cluster < 0:
                raise ParameterError(f"--pin {bar}={cluster}: bars count from 1 and clusters from 0")
        # frozen, and hashable-safe: nobody changes the pins behind the options' back
        object.__setattr__(self, "pins", MappingProxyType(dict(self.pins)))

    def bar_pins(self) -> dict[int, int]:
        """The pins by bar index (from 0), as the sequencer counts."""
        return {b - 1: c for b, c in self.pins.items()}
