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
