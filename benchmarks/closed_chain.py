#!/usr/bin/env python3
"""Planning time and grasp error of the closed-chain planner, and a trial of OMPL's
constrained spaces on the same carry.

    python benchmarks/closed_chain.py --seeds 10
    python benchmarks/closed_chain.py --case gate --seeds 3
    python benchmarks/closed_chain.py --ompl atlas,projected --seeds 3 --seconds 10

The carry of test/motion/test_closed_chain.py: the Shelves Baxter moves a bar held by both
hands 0.2 m forward over a post between them.  Per seed, ClosedChainPlanner's time, its tree
vertices, the route's points and joint path length, the largest grasp error at the points and
midway between them (FK computed in test/chain_fixtures.py), and the largest joint step.
``--case``: a harder carry (a wide block, a gate narrower than the bar, a sideways move).

``--ompl``: the same carry with OMPL (ProjectedStateSpace or AtlasStateSpace, RRTConnect,
delta 0.05): a Python constraint holding the grippers' relative pose (six equations,
finite-difference Jacobian) and the workcell's carry check; prints whether it solved, the
seconds, and the validity and constraint calls.  Untuned: a measurement, not a verdict.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "test"))
from chain_fixtures import ARMS, GOAL, GRASPS, POST, START, bar_workcell, grasp_deviation, holding  # noqa: E402
from gmam_planner.cell.geometry import Pose, quat_to_matrix  # noqa: E402
from gmam_planner.motion.closed_chain import ClosedChainPlanner, carry_edge_valid  # noqa: E402

# harder carries (--case): boxes, the bar's start centre, its goal (x, y, z, yaw)
CASES = {
    # over a block 0.3 m wide, the bar going forward and turning 0.15 rad
    "block": ({"block": ([0.1, 0.3, 0.95], [0.72, 0.0, 0.475])}, (0.58, 0.05, 0.92), (0.84, 0.0, 0.97, 0.15)),
    # over two posts 0.24 m apart, narrower than the bar
    "gate": ({"p1": ([0.04, 0.04, 1.1], [0.72, 0.12, 0.55]), "p2": ([0.04, 0.04, 1.1], [0.72, -0.12, 0.55])},
             (0.6, 0.0, 0.95), (0.85, 0.0, 0.95, 0.0)),
    # sideways and forward past a thin post, turning -0.15 rad
    "lateral": ({"post": ([0.06, 0.06, 1.1], [0.7, 0.0, 0.55])}, (0.65, 0.12, 1.0), (0.8, -0.1, 1.0, -0.15)),
}


def ours(wc, qs: np.ndarray, qg, seeds: int, seconds: float) -> None:
    edge_valid = carry_edge_valid(wc, ARMS, GRASPS)
    for seed in range(seeds):
        r = ClosedChainPlanner(wc, GRASPS, seed=seed, seconds=seconds).plan(ARMS, qs, qg, edge_valid)
        if r.route is None:
            print(f"seed {seed}: {r.status.value} after {r.seconds:.2f} s: {r.reason}")
            continue
        pairs = list(zip(r.route, r.route[1:]))
        at = np.array([grasp_deviation(wc, q) for q in r.route])
        mid = np.array([grasp_deviation(wc, (a + b) / 2) for a, b in pairs])
        length = sum(float(np.linalg.norm(b - a)) for a, b in pairs)
        step = max(float(np.max(np.abs(b - a))) for a, b in pairs)
        print(f"seed {seed}: {r.seconds:.2f} s, {r.vertices} vertices, {len(r.route)} points, "
              f"{length:.2f} rad, at points {at[:, 0].max() * 1e3:.3f} mm {at[:, 1].max():.5f} rad, "
              f"midway {mid[:, 0].max() * 1e3:.3f} mm {mid[:, 1].max():.5f} rad, step {step:.3f} rad")


def ompl_trial(wc, qs: np.ndarray, qg: np.ndarray, kinds: list[str], seeds: int, seconds: float) -> None:
    import ompl.base as ob
    import ompl.geometric as og
    import ompl.util as ou

    kin = wc.kinematics

    def relative(q):
        return kin.fk("left", q[:7]).inverse() * kin.fk("right", q[7:])

    rel0 = relative(qs)
    m0 = quat_to_matrix(rel0.orientation)

    def error(q):
        r = relative(q)
        m = quat_to_matrix(r.orientation) @ m0.T
        return np.r_[r.position - rel0.position, 0.5 * np.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0],
                                                                  m[1, 0] - m[0, 1]])]

    calls = {"valid": 0, "jacobian": 0}

    class Rigid(ob.Constraint):
        def __init__(self):
            super().__init__(14, 6)

        def function(self, x, out):
            out[:] = error(np.asarray(x))

        def jacobian(self, x, out):
            calls["jacobian"] += 1
            x = np.asarray(x, float)
            e0 = error(x)
            for i in range(14):
                y = x.copy()
                y[i] += 1e-6
                out[:, i] = (error(y) - e0) / 1e-6

    def valid(s) -> bool:
        calls["valid"] += 1
        q = np.array([s[i] for i in range(14)])
        obj = kin.fk("left", q[:7]) * GRASPS["left"].inverse()
        wc.set_config("right", q[7:])
        return bool(wc.state_valid(None, obj, dict(GRASPS), object_moves=True))

    lo = np.r_[wc.limits("left")[0], wc.limits("right")[0]]
    hi = np.r_[wc.limits("left")[1], wc.limits("right")[1]]
    for kind in kinds:
        for seed in range(seeds):
            ou.RNG.setSeed(seed + 1)
            space = ob.RealVectorStateSpace(14)
            bounds = ob.RealVectorBounds(14)
            for i in range(14):
                bounds.setLow(i, float(lo[i]))
                bounds.setHigh(i, float(hi[i]))
            space.setBounds(bounds)
            constraint = Rigid()
            constraint.setTolerance(1e-4)
            space_type = ob.AtlasStateSpace if kind == "atlas" else ob.ProjectedStateSpace
            css = space_type(space, constraint)
            csi = ob.ConstrainedSpaceInformation(css)
            css.setup()
            css.setDelta(0.05)
            ss = og.SimpleSetup(csi)
            ss.setStateValidityChecker(valid)
            start, goal = css.allocState(), css.allocState()
            start.copy(qs.tolist())
            goal.copy(qg.tolist())
            if kind == "atlas":
                css.anchorChart(start)
                css.anchorChart(goal)
            ss.setStartAndGoalStates(start, goal)
            planner = og.RRTConnect(csi)
            planner.setRange(css.getRho_s() if kind == "atlas" else 0.3)
            ss.setPlanner(planner)
            ss.setup()
            calls.update(valid=0, jacobian=0)
            t0 = time.monotonic()
            solved = bool(ss.solve(seconds)) and ss.haveExactSolutionPath()
            print(f"ompl {kind} seed {seed}: solved {solved}, {time.monotonic() - t0:.2f} s of {seconds:g}, "
                  f"{calls['valid']} validity calls, {calls['jacobian']} Jacobians")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--seconds", type=float, default=20.0, help="each query's time limit")
    ap.add_argument("--ompl", default="", help="comma-separated: atlas, projected (instead of ours)")
    ap.add_argument("--case", choices=["post", *CASES], default="post",
                    help="the carry (not post: the goal is the bar's pose, its IK found by the planner)")
    args = ap.parse_args()
    if args.case != "post":
        boxes, start, (x, y, z, yaw) = CASES[args.case]
        wc = bar_workcell(boxes)
        goal = Pose.of((x, y, z), (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)))
        ours(wc, holding(wc, start), goal, args.seeds, args.seconds)
        wc.close()
        return
    wc = bar_workcell(POST)
    qs, qg = holding(wc, START), holding(wc, GOAL)
    if args.ompl:
        ompl_trial(wc, qs, qg, args.ompl.split(","), args.seeds, args.seconds)
    else:
        ours(wc, qs, qg, args.seeds, args.seconds)
    wc.close()


if __name__ == "__main__":
    main()
