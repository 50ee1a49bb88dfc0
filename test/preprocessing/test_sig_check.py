"""The check of the SIGs against the geometry (gmam_planner.preprocessing.sig_check),
on synthetic poses and on the shelves cell with small counts (conftest's `shelves_primitives`)."""
import numpy as np
import pytest

from gmam_planner.cell.geometry import Pose
from gmam_planner.cell.parse import cell_from_params
from gmam_planner.preprocessing.artifacts import ArmGrasp, Handoff, StablePose
from gmam_planner.preprocessing.sig_check import check_sigs


def test_check_sigs_synthetic():
    cell = cell_from_params({"arms": ["a", "b", "c"], "k": 1, "sig_s": ["a:b"], "sig_h": ["a:b", "b:c"]})

    def g(arm):
        return [ArmGrasp(arm, 0, np.zeros(7))]

    poses = [StablePose(0, "t", Pose.identity(), {"a": g("a"), "b": [], "c": g("c")})]
    handoffs = [Handoff(0, (("a",), ("b",)), Pose.identity(), tuple(g("a")), tuple(g("b")))]
    rep = check_sigs(cell, poses, handoffs)
    assert rep.unrealisable_s == [(("a",), ("b",))]
    assert rep.pruned_s == [(("a",), ("c",))]
    assert rep.unrealisable_h == [(("b",), ("c",))]
    assert rep.untested_h == [(("a",), ("c",))]
    assert not rep.ok and len(rep.lines()) == 3


@pytest.mark.slow
def test_sig_report_shelves(shelves_primitives):
    cell, wc, ctx, stable, handoffs = shelves_primitives
    rep = check_sigs(cell, stable, handoffs)
    assert rep.unrealisable_h == []  # left:right handoff exists
    assert rep.unrealisable_s == []  # SIG_s is empty


@pytest.mark.slow
@pytest.mark.parametrize("name", ["six_arms", "eight_arms"])
def test_the_line_cells_sigs_are_what_their_geometry_realises(name):
    """The six- and eight-arm cells (small counts): the SIG check finds every SIG edge realised
    and, trying every pair outside SIG_h, no handoff and no shared stable pose the SIGs leave
    out; the start pad is graspable by one robot's arms only, the goal bin by another's only."""
    from cell_fixtures import small_cell
    from gmam_planner.preprocessing.grasps import make_context
    from gmam_planner.preprocessing.handoffs import generate_handoffs
    from gmam_planner.preprocessing.stable_poses import generate_stable_poses
    from gmam_planner.world.workcell import Workcell
    # the cell's own IK restarts: with fewer, the right arms' grasps on the stations (at 0.9 m,
    # to the side) are found too rarely for two poses per surface
    cell = small_cell(name, **{"preprocessing.ik_restarts": 8})
    wc = Workcell(cell)
    try:
        ctx = make_context(wc, cell)
        stable = generate_stable_poses(ctx)
        handoffs = generate_handoffs(ctx)
        outside = len(cell.arm_sets) * (len(cell.arm_sets) - 1) // 2 - len(cell.sig_h)
        rep = check_sigs(cell, stable, handoffs, workcell=wc, grasps=ctx.grasps, sample_pairs=outside,
                         attempts=2)
    finally:
        wc.close()
    assert rep.ok and rep.lines() == [], rep.lines()
    assert rep.untested_h == []

    def robots_grasping(surface):
        return {cell.arm_bindings[a].robot for sp in stable if sp.surface == surface
                for a, gs in sp.grasps.items() if gs}

    assert robots_grasping("start_pad") == {"baxter_a"}
    assert robots_grasping("bin") == {cell.robots[-1].name}
