"""How a dancer uses the stage: travel, facing and levels, as a viewer sees them.

Measured on world positions and rotations from forward kinematics (with leg IK), after a lead-in
(:data:`SKIP_SECONDS`, where most dances stand still or walk on):

- **span x, span z**: how far the hips (下半身) range across (x) and towards/away from the camera (z), MMD units;
- **turned away**: the share of frames in which the hips' forward axis points more than :data:`TURNED_DEG`
  degrees away from the front (MMD's models face -Z, the camera's default view);
- **head p5**: the 5th percentile of the head's (頭) height, units (lower = deeper crouches);
- **path**: the length of the hips' horizontal path, units.
"""

from __future__ import annotations

import numpy as np

from .quat import rotate
from ..errors import ParameterError

#: Seconds at the start of a dance left out of the stage measures (a lead-in).
SKIP_SECONDS = 5.0
#: The hips count as turned away beyond this yaw from the front, degrees.
TURNED_DEG = 60.0
HIPS = "下半身"
HEAD = "頭"
#: The keys of :func:`stage_measures`, in report order.
KEYS = ("span_x", "span_z", "turned_away", "head_p5", "path")


def forward_yaw(world_rotations: np.ndarray) -> np.ndarray:
    """Yaw of a bone's forward axis from the front, radians in (-pi, pi], for world rotations (n, 4) xyzw.

    MMD's models face -Z: a bone at rest points its forward axis (0, 0, -1) at the camera (yaw 0).
    """
    fwd = rotate(np.asarray(world_rotations, dtype=np.float64), np.array([0.0, 0.0, -1.0]))
    return np.arctan2(fwd[:, 0], -fwd[:, 2])


def hips_yaw(world_rotations: np.ndarray) -> np.ndarray:
    """:func:`forward_yaw` in degrees, in (-180, 180], for world rotations (n, 4) (the hips' or any bone's)."""
    return np.degrees(forward_yaw(world_rotations))


def stage_measures(world_positions: np.ndarray, world_rotations: np.ndarray, names, fps: float = 30.0,
                   skip: float = SKIP_SECONDS) -> dict:
    """The stage measures of a dance (module docstring).

    Parameters
    ----------
    world_positions : ndarray, shape (n_frames, n_bones, 3)
        From :func:`gpchoreo.body.skeleton.forward_kinematics`, MMD units.
    world_rotations : ndarray, shape (n_frames, n_bones, 4)
    names : sequence of str
        The skeleton's bone names (its order).
    fps : float
    skip : float
        Seconds left out at the start (fewer when the dance is shorter than twice that).

    Returns
    -------
    dict
        ``span_x``, ``span_z`` (units), ``turned_away`` (share, 0-1), ``head_p5`` (units), ``path`` (units).
    """
    names = list(names)
    for bone in (HIPS, HEAD):
        if bone not in names:
            raise ParameterError(f"the skeleton has no {bone} bone: no stage measures")
    n = len(world_positions)
    start = min(int(round(skip * fps)), n // 2)
    hips = np.asarray(world_positions[start:, names.index(HIPS)], dtype=np.float64)
    head_y = np.asarray(world_positions[start:, names.index(HEAD), 1], dtype=np.float64)
    if len(hips) < 2:
        raise ParameterError("the dance is too short for stage measures")
    yaw = hips_yaw(world_rotations[start:, names.index(HIPS)])
    step = np.linalg.norm(np.diff(hips[:, [0, 2]], axis=0), axis=1)
    return {"span_x": float(np.ptp(hips[:, 0])), "span_z": float(np.ptp(hips[:, 2])),
            "turned_away": float(np.mean(np.abs(yaw) > TURNED_DEG)),
            "head_p5": float(np.percentile(head_y, 5)), "path": float(step.sum())}


def motion_stage_measures(motion, skeleton=None, skip: float = SKIP_SECONDS, ik: bool = False) -> dict:
    """:func:`stage_measures` of a :class:`~gpchoreo.body.motion.Motion` on a skeleton (default: the standard one).

    The figures read the hips and the head, which hang above the leg IK, so the default skips the IK: the
    same figures, 5x cheaper (``tests/test_stage.py`` checks both ways agree on a real dance).
    """
    from .kinematics import forward_kinematics
    from .skeleton import standard_skeleton

    sk = standard_skeleton() if skeleton is None else skeleton
    pos, rot = forward_kinematics(motion, sk, ik=ik)
    return stage_measures(pos, rot, sk.names, motion.fps, skip)
