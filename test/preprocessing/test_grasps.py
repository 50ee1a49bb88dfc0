"""The grasp family of the box and its IK per arm (gmam_planner.preprocessing.grasps), on the
shelves cell with small counts (conftest's `shelves_primitives`)."""
import numpy as np
import pytest

from cell_fixtures import small_cell
from gmam_planner.preprocessing.grasps import GRIPPER_OPENING, grasp_family, make_context


def test_grasp_family_geometry():
    size = np.array([0.05, 0.05, 0.14])
    fam = grasp_family(size)
    assert len(fam) >= 8 and [g.index for g in fam] == list(range(len(fam)))
    tops = 0
    for g in fam:
        m = g.gripper_in_object.matrix()
        r = m[:3, :3]
        np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-9)
        assert np.linalg.det(r) == pytest.approx(1.0)
        closing = np.abs(r[:, 1])
        assert float(closing @ size) <= GRIPPER_OPENING  # the closed side fits the opening
        assert np.all(np.abs(m[:3, 3]) <= size / 2 + 1e-9)  # grasp centre inside the box
        approach = r[:, 2]
        assert abs(approach[2]) < 1e-9 or approach[2] == pytest.approx(-1.0)  # side or top
        tops += approach[2] < -0.5
    assert tops > 0 and tops < len(fam)
    with pytest.raises(ValueError):
        grasp_family([0.2, 0.2, 0.2])


@pytest.mark.slow
def test_home_jointly_valid(shelves_primitives):
    cell, wc, ctx, *_ = shelves_primitives
    assert wc.state_valid(ctx.home, None)


@pytest.mark.slow
def test_grasp_ik_reaches_grasp(shelves_primitives):
    cell, wc, ctx, stable, _ = shelves_primitives
    n = 0
    for sp in stable:
        for arm, ags in sp.grasps.items():
            for ag in ags:
                target = sp.pose * ctx.grasps[ag.grasp].gripper_in_object
                got = wc.kinematics.fk(arm, ag.q)
                assert got.distance(target) < 0.006 and got.angle(target) < 0.06
                lo, hi = wc.limits(arm)
                assert np.all(ag.q >= lo) and np.all(ag.q <= hi)
                configs = dict(ctx.home)
                configs[arm] = ag.q
                assert wc.state_valid(configs, sp.pose, {arm: ctx.grasps[ag.grasp].gripper_in_object})
                n += 1
    assert n > 0


@pytest.mark.slow
def test_an_object_no_gripper_can_close_on_is_a_parameter_error_naming_object_size():
    """Only the workcell knows how far the fingers open, so the cell file reads fine and the
    error comes when the grasps are made: named like every other bad parameter, so the CLI
    and the nodes report it instead of a traceback."""
    from gmam_planner.cell.params import ParameterError
    from gmam_planner.world.workcell import Workcell
    cell = small_cell("shelves", **{"object.size": [0.2, 0.2, 0.14]})
    wc = Workcell(cell)
    try:
        with pytest.raises(ParameterError) as err:
            make_context(wc, cell)
    finally:
        wc.close()
    assert err.value.name == "object.size" and "42.2 mm" in str(err.value)
