"""Stable poses on the support surfaces (gmam_planner.preprocessing.stable_poses), on the
shelves cell with small counts (conftest's `shelves_primitives`)."""
import numpy as np
import pytest

from gmam_planner.cell.model import STABLE_CLEARANCE
from gmam_planner.preprocessing.grasps import set_can_grasp

# conftest's `shelves_primitives`: the preprocessing primitives on the shelves cell
pytestmark = pytest.mark.slow


def test_stable_poses_rest_on_surfaces(shelves_primitives):
    cell, wc, ctx, stable, _ = shelves_primitives
    assert stable, "no stable pose found"
    half = np.asarray(cell.obj.size) / 2
    for sp in stable:
        box = cell.obstacle(sp.surface)
        assert sp.pose.position[2] == pytest.approx(box.top + half[2] + STABLE_CLEARANCE)
        np.testing.assert_allclose(np.abs(sp.pose.matrix()[2, 2]), 1.0, atol=1e-9)  # upright
        local = sp.pose.position[:2] - np.asarray(box.position[:2])
        assert np.all(np.abs(local) <= np.asarray(box.size[:2]) / 2 + 1e-9)
        assert wc.state_valid(ctx.home, sp.pose)
        assert any(set_can_grasp(sp, s) for s in cell.arm_sets)
        assert all(len(v) <= cell.preprocessing.grasps_per_pose for v in sp.grasps.values())
