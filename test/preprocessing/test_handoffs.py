"""Handoff poses for the SIG_h edges (gmam_planner.preprocessing.handoffs), on the shelves cell
with small counts (conftest's `shelves_primitives`)."""

import pytest

# conftest's `shelves_primitives`: the preprocessing primitives on the shelves cell
pytestmark = pytest.mark.slow


def test_handoffs_hold_two_grasps(shelves_primitives):
    cell, wc, ctx, _, handoffs = shelves_primitives
    assert handoffs, "no handoff found for left:right"
    for h in handoffs:
        assert h.sets == (("left",), ("right",))
        configs, holding = dict(ctx.home), {}
        grasps = [ag.grasp for ag in h.first + h.second]
        assert len(set(grasps)) == len(grasps)
        for ag in h.first + h.second:
            target = h.pose * ctx.grasps[ag.grasp].gripper_in_object
            got = wc.kinematics.fk(ag.arm, ag.q)
            assert got.distance(target) < 0.006 and got.angle(target) < 0.06
            configs[ag.arm] = ag.q
            holding[ag.arm] = ctx.grasps[ag.grasp].gripper_in_object
        assert wc.state_valid(configs, h.pose, holding)
        # suspended: no support surface below touches it
        assert h.pose.position[2] > max(cell.obstacle(s).top for s in cell.support_surfaces) - 0.5
