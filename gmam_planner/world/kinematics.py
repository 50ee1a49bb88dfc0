"""Forward and inverse kinematics of the workcell's arms: the grasp frame's pose at a
configuration, IK onto a grasp-frame target, the reach test that spares IK its hopeless
targets, and what the hand's geometry gives (the shoulder's position, the gripper's opening).

:class:`Kinematics` is a collaborator of :class:`~gmam_planner.world.workcell.Workcell`: it
reads the scene's per-arm table (body, joints, limits, gripper link) and the grasp frame's
offset from the gripper link, and moves an arm only through the workcell's ``set_config``.
IK checks its answers with the workcell's ``arm_valid``.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Callable

import numpy as np

from ..cell.geometry import Pose
from ..util.stdio import quiet_stdout

with quiet_stdout((1, 2)):  # the module prints its build time on import
    import pybullet

if TYPE_CHECKING:
    from .workcell import Workcell

# Joint damping for IK along short Cartesian lines (each solve seeded by the previous point).
# With pybullet's default damping each iteration moves only a few per cent of the way: one
# random 1 cm step in three was still 2.5 mm off after 200 iterations (4 ms), beyond the
# lines' 1 mm tolerance; at 0.01 four of four were within 0.1 mm after 20 iterations.
# Solves from far seeds keep the default: its heavy damping keeps them near the seed, and
# plans built on undamped grasp solutions were longer (shelves, 12 queries).
IK_LINE_DAMPING = 0.01


class Kinematics:
    """FK, IK and the wrist's reach of a workcell's arms."""

    def __init__(self, workcell: Workcell):
        self._wc = workcell
        scene = workcell.scene
        self._pb, self._cid, self._arm = scene.client, scene.cid, scene.arm_info
        self._grasp_in_link = scene.grasp_in_link
        self._link_in_grasp = {arm: p.inverse() for arm, p in self._grasp_in_link.items()}
        self._wrist_bounds: dict[str, tuple] = {}  # see wrist_reaches

    def _gripper_link_pose(self, arm: str) -> Pose:
        a = self._arm[arm]
        s = pybullet.getLinkState(a.body, a.gripper_link, computeForwardKinematics=True,
                                  physicsClientId=self._cid)
        return Pose.of(s[4], s[5])

    def fk(self, arm: str, q: np.ndarray | None = None) -> Pose:
        """Grasp-frame pose of ``arm`` at ``q`` (the arm stays at ``q``), or at its current config."""
        if q is not None:
            self._wc.set_config(arm, q)
        return self._gripper_link_pose(arm) * self._grasp_in_link[arm]

    def ik(self, arm: str, target: Pose, rng: np.random.Generator, seed_q: np.ndarray | None = None,
           restarts: int = 8,
           tol_pos: float = 0.005, tol_ang: float = 0.05, max_iterations: int = 200,
           check_collision: bool = True, damping: float | None = None,
           accept: Callable[[np.ndarray], bool] | None = None) -> np.ndarray | None:
        """A collision-free (``arm_valid``) configuration whose grasp frame is at ``target``.

        Tries ``seed_q`` (or the home configuration) first, then ``restarts`` random seeds.
        ``damping``: every joint's damping in pybullet's solver (None: pybullet's default).
        ``accept``: a further test of a solution (e.g. against the object the hand holds); a
        solution it rejects is an IK branch like a colliding one, and the next seed is tried.
        Returns None when no attempt is within ``tol_pos`` (m) and ``tol_ang`` (rad), valid
        and accepted.  The arm is left at its previous configuration.
        """
        a = self._arm[arm]
        pb = self._pb
        saved = a.q.copy()
        seeds = [np.asarray(seed_q, float) if seed_q is not None else self._wc.home(arm)]
        seeds += [rng.uniform(a.lo, a.hi) for _ in range(restarts)]  # drawn whatever follows
        if not self.wrist_reaches(arm, target):
            return None  # no configuration puts the wrist there: every seed would fail
        link_target = target * self._link_in_grasp[arm]
        pos, orn = link_target.position.tolist(), link_target.orientation.tolist()
        col = a.ik_columns
        extra = {} if damping is None else {"jointDamping": [damping] * a.ik_dofs}
        result = None
        for seed in seeds:
            self._wc.set_config(arm, seed)
            sol = pb.calculateInverseKinematics(a.body, a.gripper_link, pos, orn,
                                                maxNumIterations=max_iterations,
                                                residualThreshold=1e-5, **extra)
            q = np.clip(np.array([sol[c] for c in col]), a.lo, a.hi)
            got = self.fk(arm, q)
            if got.distance(target) > tol_pos or got.angle(target) > tol_ang:
                continue
            if check_collision and not self._wc.arm_valid(arm, q):
                continue
            if accept is not None and not accept(q):
                continue
            result = q
            break
        self._wc.set_config(arm, saved)
        return result

    def wrist_reaches(self, arm: str, target: Pose) -> bool:
        """A necessary condition for IK at ``target`` (grasp frame): the last joint's origin,
        fixed in the grasp frame, within the arm's reach of the second joint's origin.

        Most failing IK at the query poses (shelves: 190 of 276 calls) failed this way, after
        running all its restarts.  The s1 origin moves only with s0, on a circle about the s0
        axis; the reach is the largest s1-to-w2 distance over sampled configurations plus a
        margin, and the test uses the point's distance to that circle."""
        bound = self._wrist_bounds.get(arm)
        if bound is None:
            bound = self._wrist_bounds[arm] = self._wrist_bound(arm)
        offset, center, axis, radius, reach = bound
        v = (target.matrix() @ offset)[:3] - center
        along = float(v @ axis)
        across = float(np.linalg.norm(v - along * axis))
        return math.hypot(along, across - radius) <= reach

    def grasp_reach(self, arm: str) -> tuple[np.ndarray, float]:
        """A ball, (centre, radius in m), that holds every grasp-frame position passing
        :meth:`wrist_reaches`: the wrist's torus about the s1 circle, grown by the wrist's
        distance from the grasp frame."""
        bound = self._wrist_bounds.get(arm)
        if bound is None:
            bound = self._wrist_bounds[arm] = self._wrist_bound(arm)
        offset, center, _, radius, reach = bound
        return center.copy(), float(radius + reach + np.linalg.norm(offset[:3]))

    def _wrist_bound(self, arm: str, samples: int = 3000, margin: float = 0.03):
        """(w2 origin in the grasp frame as a homogeneous point, centre, axis and radius of
        the s1 origin's circle, reach in m)."""
        a = self._arm[arm]
        pb = self._pb
        saved = a.q.copy()

        def origin(j: int) -> np.ndarray:  # of joint j's frame (its child link's URDF frame)
            return np.array(pb.getLinkState(a.body, a.joints[j], computeForwardKinematics=True)[4],
                            dtype=float)

        self._wc.set_config(arm, self._wc.home(arm))
        s0, s1 = origin(0), origin(1)
        s0_rot = pb.getLinkState(a.body, a.joints[0], computeForwardKinematics=True)[5]
        axis = np.array(pb.getMatrixFromQuaternion(s0_rot)).reshape(3, 3) @ np.array(
            pb.getJointInfo(a.body, a.joints[0])[13], dtype=float)
        axis /= np.linalg.norm(axis)
        center = s0 + float((s1 - s0) @ axis) * axis
        radius = float(np.linalg.norm(s1 - center))
        offset = self.fk(arm, self._wc.home(arm)).inverse().matrix() @ np.r_[origin(6), 1.0]
        # s1 turns about an axis through its own origin, so only the elbow and wrist joints
        # change the s1-to-w2 distance: sampled, a third with the elbow straight (its lower
        # limit), where the distance is largest
        rng = np.random.default_rng(0)
        reach = 0.0
        for i in range(samples):
            q = rng.uniform(a.lo, a.hi)
            if i < samples // 3:
                q[3] = a.lo[3]
            self._wc.set_config(arm, q)
            reach = max(reach, float(np.linalg.norm(origin(6) - origin(1))))
        self._wc.set_config(arm, saved)
        return offset, center, axis, radius, reach + margin

    def shoulder(self, arm: str) -> np.ndarray:
        """The shoulder's position (the s1 joint's child link) with the arm at home: where the
        reach filters measure from."""
        info, wc = self._arm[arm], self._wc
        saved = wc.config(arm)
        wc.set_config(arm, wc.home(arm))
        out = np.array(self._pb.getLinkState(info.body, info.joints[1])[4], dtype=float)
        wc.set_config(arm, saved)
        return out

    def gripper_opening(self, arm: str) -> float | None:
        """Free width between the fully open fingers of ``arm`` (m), measured on the collision
        shapes: rays cast along the closing axis (y) from the grasp frame's axis, at depths
        along the approach axis over the finger tips, hit the inner faces.  None when the rays
        miss the fingers."""
        pb, info, wc = self._pb, self._arm[arm], self._wc
        saved = wc.config(arm)
        wc.set_config(arm, wc.home(arm))
        try:
            m = self.fk(arm).matrix()
            y, z, o = m[:3, 1], m[:3, 2], m[:3, 3]
            width = math.inf
            for dz in np.linspace(-0.015, 0.015, 7):
                c = o + z * dz
                half = []
                for sign in (1.0, -1.0):
                    hit = math.inf
                    for r in pb.rayTestBatch([c.tolist()], [(c + sign * 0.06 * y).tolist()]):
                        if r[0] == info.body and r[1] in info.hand_links:
                            hit = 0.06 * r[2]
                    half.append(hit)
                width = min(width, sum(half))
            return width if math.isfinite(width) else None
        finally:
            wc.set_config(arm, saved)

    def object_pose_from_grasp(self, arm: str, q: np.ndarray, grasp: Pose) -> Pose:
        """Object pose when ``arm`` at ``q`` holds it with ``grasp`` (grasp frame in object frame)."""
        return self.fk(arm, q) * grasp.inverse()


__all__ = ["IK_LINE_DAMPING", "Kinematics"]
