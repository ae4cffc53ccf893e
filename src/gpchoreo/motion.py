"""Dense motions: per-bone local positions and rotations on a regular frame grid.

A :class:`Motion` is what every later stage works on. It is made from a sparse VMD
(see :func:`gpchoreo.motion.sample_vmd`) and written back with
:func:`gpchoreo.io.vmd.motion_to_vmd`.

Values follow VMD semantics: ``positions`` are the bone's translation *offset from its
rest position* in its parent's frame (MMD units, 1 unit ~ 8 cm), ``quaternions`` are the
bone's local rotation as (x, y, z, w). A bone with no keys is at rest: offset 0 and the
identity quaternion (0, 0, 0, 1).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import ParameterError

VMD_FPS = 30.0


@dataclass
class Motion:
    """A dense motion of named bones.

    Parameters
    ----------
    bone_names : list of str
        Japanese MMD bone names, one per bone axis of the arrays.
    positions : ndarray, shape (n_frames, n_bones, 3), float64
        Local translation offsets from the rest pose, MMD units.
    quaternions : ndarray, shape (n_frames, n_bones, 4), float64
        Local rotations as unit quaternions (x, y, z, w).
    fps : float
        Frames per second (VMD: 30).
    model_name : str
        The model name to write into a VMD header.
    start_frame : int
        The VMD frame number of ``positions[0]`` (normally 0).
    """

    bone_names: list[str]
    positions: np.ndarray
    quaternions: np.ndarray
    fps: float = VMD_FPS
    model_name: str = ""
    start_frame: int = 0
    _index: dict = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        self.positions = np.asarray(self.positions, dtype=np.float64)
        self.quaternions = np.asarray(self.quaternions, dtype=np.float64)
        n_bones = len(self.bone_names)
        if self.positions.ndim != 3 or self.positions.shape[1:] != (n_bones, 3):
            raise ParameterError(
                f"positions must have shape (n_frames, {n_bones}, 3), got {self.positions.shape}")
        if self.quaternions.shape != self.positions.shape[:2] + (4,):
            raise ParameterError(
                f"quaternions must have shape {self.positions.shape[:2] + (4,)}, got {self.quaternions.shape}")
        if not self.fps > 0:
            raise ParameterError(f"fps must be positive, got {self.fps}")
        self._index = {name: i for i, name in enumerate(self.bone_names)}

    @property
    def n_frames(self) -> int:
        return self.positions.shape[0]

    @property
    def n_bones(self) -> int:
        return len(self.bone_names)

    @property
    def duration(self) -> float:
        """Length in seconds (``n_frames / fps``)."""
        return self.n_frames / self.fps

    @property
    def times(self) -> np.ndarray:
        """Time of each frame in seconds, shape (n_frames,), frame 0 at ``start_frame / fps``."""
        return (np.arange(self.n_frames) + self.start_frame) / self.fps

    def bone_index(self, name: str) -> int | None:
        """Index of bone ``name`` or None when the motion does not have it."""
        return self._index.get(name)

    def has_bone(self, name: str) -> bool:
        return name in self._index

    def copy(self) -> "Motion":
        return Motion(list(self.bone_names), self.positions.copy(), self.quaternions.copy(),
                      self.fps, self.model_name, self.start_frame)

    def frames(self, start: int, stop: int) -> "Motion":
        """The sub-motion of frames ``[start, stop)`` (indices into the arrays)."""
        return Motion(list(self.bone_names), self.positions[start:stop].copy(),
                      self.quaternions[start:stop].copy(), self.fps, self.model_name,
                      self.start_frame + start)

    @classmethod
    def rest(cls, bone_names, n_frames: int, fps: float = VMD_FPS, model_name: str = "") -> "Motion":
        """A motion of ``n_frames`` frames where every bone stays at rest."""
        n = len(bone_names)
        pos = np.zeros((n_frames, n, 3))
        quat = np.zeros((n_frames, n, 4))
        quat[..., 3] = 1.0
        return cls(list(bone_names), pos, quat, fps, model_name)
