"""Left-right mirroring of motions and pose vectors: the same move danced with the other hand.

MMD space is left-handed with Y up and X to the model's side, so the mirror image of a pose in
the YZ plane (x -> -x) is:

- every 左 bone becomes the 右 bone and the other way round (IK bones included),
- a translation (x, y, z) becomes (-x, y, z),
- a rotation R becomes S R S with S = diag(-1, 1, 1). For a unit quaternion (x, y, z, w) about axis
  a by angle θ, S R S turns about ``det(S) · S a = (a_x, -a_y, -a_z)`` by the same θ, so the
  quaternion becomes (x, -y, -z, w).

MMD bones rotate in axes parallel to the world's (a bone's rest frame has no orientation of its
own), so on a skeleton whose rest pose is itself symmetric these rules give exactly the X-mirror
image of the posed joints (tested with :func:`gpchoreo.body.kinematics.forward_kinematics`).
Mirroring twice is the identity.
"""

from __future__ import annotations

import numpy as np

from .motion import Motion

_SWAP = str.maketrans({"左": "右", "右": "左"})

#: Sign applied to position (x, y, z) and quaternion (x, y, z, w) components by the mirror.
POSITION_SIGN = np.array([-1.0, 1.0, 1.0])
QUATERNION_SIGN = np.array([1.0, -1.0, -1.0, 1.0])


def mirror_name(name: str) -> str:
    """The bone on the other side: 左 and 右 swapped wherever they occur (左足ＩＫ -> 右足ＩＫ)."""
    return name.translate(_SWAP)


def mirror_motion(motion: Motion) -> Motion:
    """The X-mirror image of a motion.

    Parameters
    ----------
    motion : Motion
        Any bones; those without a side (センター, 上半身, ...) keep their name.

    Returns
    -------
    Motion
        Same bone list and frames; bone ``b`` of the result holds the mirrored curves of bone
        ``mirror_name(b)`` of the input when the input has it. A sided bone whose partner is
        missing is renamed to the partner, so nothing is dropped.
    """
    names = list(motion.bone_names)
    index = {n: i for i, n in enumerate(names)}
    src = [index.get(mirror_name(n), i) for i, n in enumerate(names)]
    out_names = [n if mirror_name(n) in index else mirror_name(n) for n in names]
    pos = motion.positions[:, src] * POSITION_SIGN
    quat = motion.quaternions[:, src] * QUATERNION_SIGN
    return Motion(out_names, pos, quat, fps=motion.fps, model_name=motion.model_name,
                  start_frame=motion.start_frame)


def pose_mirror_map(encoder) -> tuple[np.ndarray, np.ndarray]:
    """How a pose vector of ``encoder`` mirrors: ``mirrored = poses[..., perm] * sign``.

    Parameters
    ----------
    encoder : PoseEncoder
        Its columns are ``(bone, "pos" | "quat", component)``.

    Returns
    -------
    perm : ndarray of int, shape (d,)
        Column of the input that each output column takes (the partner bone's same component,
        or the column itself when the partner is not encoded).
    sign : ndarray, shape (d,)
        -1 for position x and quaternion y, z; +1 elsewhere.
    """
    cols = encoder.columns_
    where = {c: i for i, c in enumerate(cols)}
    perm = np.arange(len(cols))
    sign = np.ones(len(cols))
    for i, (bone, kind, comp) in enumerate(cols):
        perm[i] = where.get((mirror_name(bone), kind, comp), i)
        if (kind == "pos" and comp == "x") or (kind == "quat" and comp in "yz"):
            sign[i] = -1.0
    return perm, sign


def mirror_poses(encoder, poses: np.ndarray) -> np.ndarray:
    """Mirror pose vectors (any leading shape, last axis = the encoder's d columns).

    Linear in the poses, so it also mirrors bar curves, drifts and pose differences.
    """
    perm, sign = pose_mirror_map(encoder)
    return np.asarray(poses)[..., perm] * sign
