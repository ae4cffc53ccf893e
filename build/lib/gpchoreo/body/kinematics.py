"""Forward kinematics of an MMD skeleton, with MMD's CCD leg IK and append (付与) rotation.

:func:`forward_kinematics` turns a :class:`~gpchoreo.body.motion.Motion` (VMD semantics: local
translation offsets from rest, local rotations) into world positions and rotations of every
bone of a :class:`~gpchoreo.body.skeleton.Skeleton`, vectorised over frames. MMD's rule, for bone ``i``
with parent ``p``::

    world_rot[i] = world_rot[p] * q[i]
    world_pos[i] = world_pos[p] + rotate(world_rot[p], rest[i] - rest[p] + t[i])

(a root uses ``rest[i] + t[i]`` and ``q[i]``). Bone axes at rest are the world axes.
IK chains are then solved by cyclic coordinate descent like MMD, in deform order, with
angle limits (the knee may bend one way only), starting from the motion's own rotations of
the links. One deliberate difference: a one-axis link that has a link above it (the knee
under the hip) takes a closed-form step -- the hinge angle that puts the hip at the goal's
distance from the ankle -- instead of the plain CCD step, which creeps for a nearly straight
leg (hundreds of iterations for a 0.5 unit error); the hip's CCD step then lands the foot
exactly. When the goal is out of reach the leg points straight at it, as in MMD.
Iterations stop early once every frame is on target or no frame improves.

Append (付与) rotation and translation are applied (shoulder cancel 肩C, twist bones,
腰キャンセル, D bones, eyes), taken from the source's effective local rotation/translation
(after its own append and IK), in deform order.

Known gaps: the PMX "local append" flag (0x80), fixed/local axes and external parents are
read but not used by FK; VMD IK on/off keys are not honoured (IK is all on or all off);
physics bones stay kinematic.
"""

from __future__ import annotations

import math

import numpy as np

from . import quat as Q
from ..io.model_records import FLAG_APPEND_ROTATE, FLAG_APPEND_TRANSLATE, MAX_IK_ITERATIONS, IKChain, IKLink

__all__ = ["forward_kinematics"]


def _qpow(q: np.ndarray, r: float) -> np.ndarray:
    """``q ** r`` for unit quaternions (..., 4): the same axis, ``r`` times the angle."""
    if r == 1.0:
        return q
    if r == 0.0:
        return np.broadcast_to(Q.IDENTITY, q.shape).copy()
    q = np.where(q[..., 3:4] < 0, -q, q)
    w = np.clip(q[..., 3], -1.0, 1.0)
    half = np.arccos(w)
    s = np.sin(half)
    safe = np.where(s > 1e-9, s, 1.0)
    axis = q[..., :3] / safe[..., None]
    nh = half * r
    out = np.concatenate([axis * np.sin(nh)[..., None], np.cos(nh)[..., None]], axis=-1)
    return np.where((s > 1e-9)[..., None], out, Q.IDENTITY)


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate v (n, 3) by unit q (n, 4); component-wise, faster than quat.rotate's np.cross."""
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    vx, vy, vz = v[..., 0], v[..., 1], v[..., 2]
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    out = np.empty(np.broadcast_shapes(q.shape[:-1], v.shape[:-1]) + (3,))
    out[..., 0] = vx + w * tx + (y * tz - z * ty)
    out[..., 1] = vy + w * ty + (z * tx - x * tz)
    out[..., 2] = vz + w * tz + (x * ty - y * tx)
    return out


def _multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b of (n, 4) quaternions (same as quat.multiply, fewer temporaries)."""
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    out = np.empty(np.broadcast_shapes(a.shape[:-1], b.shape[:-1]) + (4,))
    out[..., 0] = aw * bx + ax * bw + ay * bz - az * by
    out[..., 1] = aw * by - ax * bz + ay * bw + az * bx
    out[..., 2] = aw * bz + ax * by - ay * bx + az * bw
    out[..., 3] = aw * bw - ax * bx - ay * by - az * bz
    return out


class _Pose:
    """Working state of one FK evaluation of a :class:`~gpchoreo.body.skeleton.Skeleton`: per bone, arrays over frames.

    ``local_t[b]`` (n_frames, 3) / ``local_q[b]`` (n_frames, 4) are None for a bone at rest
    in every frame, which saves both memory and work for the many bones a dance never
    touches. Arrays are never modified in place, so a child may share its parent's world
    rotation array.
    """

    def __init__(self, skeleton, local_t: list, local_q: list, n_frames: int):
        sk = skeleton
        self.sk = sk
        self.n_frames = n_frames
        self.local_t = local_t
        self.local_q = local_q
        nb = sk.n_bones
        self.eff_t = [None] * nb
        self.eff_q = [None] * nb
        self.wpos = [None] * nb
        self.wrot = [None] * nb
        par = sk.parents
        rest = sk.rest_positions
        self.offsets = np.where((par >= 0)[:, None], rest - rest[np.maximum(par, 0)], rest)
        self.app_rot = (sk.flags & FLAG_APPEND_ROTATE).astype(bool) & (sk.append_parents >= 0)
        self.app_mov = (sk.flags & FLAG_APPEND_TRANSLATE).astype(bool) & (sk.append_parents >= 0)
        self._identity = np.broadcast_to(Q.IDENTITY, (n_frames, 4))

    def quat(self, b):
        """Local rotation (n_frames, 4) of bone b (a read-only identity view at rest)."""
        q = self.local_q[b]
        return self._identity if q is None else q

    def update(self, bones):
        sk = self.sk
        for b in bones:
            q = self.local_q[b]
            t = self.local_t[b]
            a = sk.append_parents[b]
            if self.app_rot[b] and self.eff_q[a] is not None:
                aq = _qpow(self.eff_q[a], float(sk.append_rates[b]))
                q = aq if q is None else _multiply(aq, q)
            if self.app_mov[b] and self.eff_t[a] is not None:
                at = self.eff_t[a] * sk.append_rates[b]
                t = at if t is None else t + at
            self.eff_q[b] = q
            self.eff_t[b] = t
            off = self.offsets[b] if t is None else self.offsets[b] + t
            p = sk.parents[b]
            if p < 0:
                self.wpos[b] = np.broadcast_to(off, (self.n_frames, 3)) if t is None else off
                self.wrot[b] = self._identity if q is None else q
            else:
                self.wpos[b] = self.wpos[p] + _rotate(self.wrot[p], off)
                self.wrot[b] = self.wrot[p] if q is None else _multiply(self.wrot[p], q)


def _hinge_axis(link: IKLink):
    """The single axis (0, 1, 2) a limited link may turn about, or None."""
    if link.limit_min is None:
        return None
    free = [k for k in range(3) if not (abs(link.limit_min[k]) < 1e-6 and abs(link.limit_max[k]) < 1e-6)]
    return free[0] if len(free) == 1 else None


def _path(sk, top: int, target: int) -> list:
    """Bones from just below ``top`` down to ``target`` (root-first), or [] if unrelated."""
    path = []
    b = target
    while b >= 0 and b != top:
        path.append(b)
        b = int(sk.parents[b])
    return path[::-1] if b == top else []


def _solve_chain(pose: _Pose, chain: IKChain, tol: float = 1e-4):
    sk = pose.sk
    n_iter = min(int(chain.iterations), MAX_IK_ITERATIONS)
    limit = float(chain.limit_angle) if chain.limit_angle > 0 else math.pi
    links = [l for l in chain.links if l.bone != chain.target]
    if not links:
        return
    # Bones to refresh after turning a link: every bone from that link down to the target.
    order = sk.deform_order()
    rank = {b: i for i, b in enumerate(order)}
    refresh = {}
    for l in links:
        below = _path(sk, l.bone, chain.target)
        refresh[l.bone] = sorted(set([l.bone] + below), key=rank.__getitem__)
    goal = pose.wpos[chain.bone]
    prev = None
    for _ in range(n_iter):
        err = np.linalg.norm(pose.wpos[chain.target] - goal, axis=-1)
        # Stop when every frame is on target, or when no frame improves any more (an
        # unreachable goal: the chain already points straight at it).
        if np.max(err, initial=0.0) < tol or (prev is not None and np.max(np.abs(prev - err), initial=0.0) < 1e-7):
            break
        prev = err
        for k, link in enumerate(links):
            L = link.bone
            inv = Q.conjugate(pose.wrot[L])
            lp = pose.wpos[L]
            e = _rotate(inv, pose.wpos[chain.target] - lp)
            t = _rotate(inv, goal - lp)
            axis_k = _hinge_axis(link)
            if axis_k is not None and k + 1 < len(links):
                # Plain CCD creeps for a nearly straight knee (hundreds of iterations). Set the
                # hinge angle so that the next link (the hip) is as far from the target as it
                # is from the goal; the hip's own CCD step then lands the foot exactly.
                nq = _hinge_distance(pose, link, axis_k, links[k + 1].bone, chain.target, goal)
                # One-axis joint (the knee): turn about that axis only, clamp the total angle.
                u, v = [(1, 2), (2, 0), (0, 1)][axis_k]
                delta = np.arctan2(t[..., v], t[..., u]) - np.arctan2(e[..., v], e[..., u])
                delta = (delta + np.pi) % (2 * np.pi) - np.pi
                delta = np.clip(delta, -limit, limit)
            elif axis_k is not None:
                q = pose.quat(L)
                cur = 2.0 * np.arctan2(q[..., axis_k], q[..., 3])
                cur = (cur + np.pi) % (2 * np.pi) - np.pi
                new = np.clip(cur + delta, link.limit_min[axis_k], link.limit_max[axis_k])
                nq = np.zeros_like(q)
                nq[..., axis_k] = np.sin(new / 2)
                nq[..., 3] = np.cos(new / 2)
            else:
                en = np.linalg.norm(e, axis=-1, keepdims=True)
                tn = np.linalg.norm(t, axis=-1, keepdims=True)
                e = e / np.maximum(en, 1e-12)
                t = t / np.maximum(tn, 1e-12)
                ang = np.arccos(np.clip(np.sum(e * t, axis=-1), -1.0, 1.0))
                ang = np.minimum(ang, limit)
                ax = np.cross(e, t)
                an = np.linalg.norm(ax, axis=-1)
                ok = (an > 1e-9) & (ang > 1e-7)
                ax = ax / np.where(an > 1e-9, an, 1.0)[..., None]
                half = np.where(ok, ang / 2, 0.0)
                dq = np.concatenate([ax * np.sin(half)[..., None], np.cos(half)[..., None]], -1)
                nq = Q.normalize(_multiply(pose.quat(L), dq))
                if link.limit_min is not None:
                    nq = _clamp_euler(nq, link.limit_min, link.limit_max)
            pose.local_q[L] = nq
            pose.update(refresh[L])


def _hinge_distance(pose: _Pose, link: IKLink, axis_k: int, upper: int, target: int,
                    goal: np.ndarray) -> np.ndarray:
    """Hinge rotation (n_frames, 4) of ``link`` that puts ``target`` at the goal's distance from ``upper``.

    Works in the frame of the link's parent F: the knee turns by phi about its axis, moving
    the target vector v (knee -> ankle) about that axis; with h = knee -> hip, the distance
    |v(phi) - h| must equal D = |goal - hip| (clamped to what the leg can reach), i.e.
    v(phi) . h = (|v|^2 + |h|^2 - D^2) / 2, which has a closed form in phi.
    """
    L = link.bone
    p = pose.sk.parents[L]
    F = pose.wrot[p] if p >= 0 else pose._identity
    invF = Q.conjugate(F)
    K = pose.wpos[L]
    v = _rotate(invF, pose.wpos[target] - K)
    h = _rotate(invF, pose.wpos[upper] - K)
    q = pose.quat(L)
    cur = 2.0 * np.arctan2(q[..., axis_k], q[..., 3])
    cur = (cur + np.pi) % (2 * np.pi) - np.pi
    # The current rotation is projected on the hinge axis first (as the clamp would do).
    u, w = [(1, 2), (2, 0), (0, 1)][axis_k]
    vn2 = np.sum(v * v, -1)
    hn2 = np.sum(h * h, -1)
    D = np.linalg.norm(goal - pose.wpos[upper], axis=-1)
    c0 = 0.5 * (vn2 + hn2 - D * D)
    P = v[..., u] * h[..., u] + v[..., w] * h[..., w]
    S = v[..., u] * h[..., w] - v[..., w] * h[..., u]
    R = np.hypot(P, S)
    alpha = np.arctan2(S, P)
    c = np.clip((c0 - v[..., axis_k] * h[..., axis_k]) / np.maximum(R, 1e-12), -1.0, 1.0)
    beta = np.arccos(c)
    lo, hi = link.limit_min[axis_k], link.limit_max[axis_k]
    best = None
    for sgn in (1.0, -1.0):
        th = cur + alpha + sgn * beta
        th = (th + np.pi) % (2 * np.pi) - np.pi
        inside = (th >= lo) & (th <= hi)
        thc = np.clip(th, lo, hi)
        # Prefer a solution inside the limits, then the one nearest the current angle.
        cost = np.where(inside, 0.0, 10.0) + np.abs(thc - cur)
        if best is None:
            best, best_cost = thc, cost
        else:
            best = np.where(cost < best_cost, thc, best)
            best_cost = np.minimum(cost, best_cost)
    best = np.where(R > 1e-9, best, np.clip(cur, lo, hi))
    nq = np.zeros_like(q)
    nq[..., axis_k] = np.sin(best / 2)
    nq[..., 3] = np.cos(best / 2)
    return nq


def _clamp_euler(q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Clamp rotations (n, 4) to Euler limits, radians.

    The rotation is split as R = Rx(a) Ry(b) Rz(c) (intrinsic X, Y, Z), each angle clipped
    to [lo, hi] and the rotation rebuilt.
    """
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    r00 = 1.0 - 2.0 * (y * y + z * z)
    r01 = 2.0 * (x * y - z * w)
    r02 = 2.0 * (x * z + y * w)
    r12 = 2.0 * (y * z - x * w)
    r22 = 1.0 - 2.0 * (x * x + y * y)
    ea = np.clip(np.arctan2(-r12, r22), lo[0], hi[0])
    eb = np.clip(np.arcsin(np.clip(r02, -1.0, 1.0)), lo[1], hi[1])
    ec = np.clip(np.arctan2(-r01, r00), lo[2], hi[2])
    zero = np.zeros_like(ea)
    qa = np.stack([np.sin(ea / 2), zero, zero, np.cos(ea / 2)], -1)
    qb = np.stack([zero, np.sin(eb / 2), zero, np.cos(eb / 2)], -1)
    qc = np.stack([zero, zero, np.sin(ec / 2), np.cos(ec / 2)], -1)
    return _multiply(_multiply(qa, qb), qc)


def forward_kinematics(motion, skeleton, ik: bool = True):
    """World positions and rotations of every skeleton bone in every frame.

    Parameters
    ----------
    motion : Motion
        Local translation offsets (n_frames, n_motion_bones, 3) and rotations (..., 4) with
        VMD semantics. Motion bones the skeleton lacks are ignored; skeleton bones the motion
        lacks stay at rest.
    skeleton : Skeleton
    ik : bool
        Solve the IK chains (MMD's CCD) after plain FK.

    Returns
    -------
    world_positions : ndarray, shape (n_frames, n_bones, 3)
        MMD units, indexed by skeleton bone order.
    world_rotations : ndarray, shape (n_frames, n_bones, 4)
        Unit quaternions (x, y, z, w).
    """
    sk = skeleton
    nf = motion.n_frames
    nb = sk.n_bones
    local_t = [None] * nb
    local_q = [None] * nb
    for j, name in enumerate(motion.bone_names):
        i = sk.get(name)
        if i is not None:
            t = np.ascontiguousarray(motion.positions[:, j])
            q = np.ascontiguousarray(motion.quaternions[:, j])
            if np.any(t):
                local_t[i] = t
            if np.any(q[:, :3]):
                local_q[i] = Q.normalize(q)
    pose = _Pose(sk, local_t, local_q, nf)
    order = sk.deform_order()
    pose.update(order)
    if ik and sk.ik_chains and nf:
        rank = {b: i for i, b in enumerate(order)}
        ch = sk.children()
        app_children = [[] for _ in range(nb)]
        for i, a in enumerate(sk.append_parents):
            if a >= 0:
                app_children[a].append(i)
        chains = sorted(sk.ik_chains, key=lambda c: rank[c.bone])
        for chain in chains:
            _solve_chain(pose, chain)
            # Everything that hangs from a link, or copies a link's rotation, moved.
            seen = set()
            stack = [l.bone for l in chain.links]
            while stack:
                b = stack.pop()
                if b in seen:
                    continue
                seen.add(b)
                stack.extend(ch[b])
                stack.extend(app_children[b])
            pose.update(sorted(seen, key=rank.__getitem__))
    return np.stack(pose.wpos, axis=1), np.stack(pose.wrot, axis=1)
