"""`gmam check` (gmam_planner.cli.check): it reads a recorded bag and re-checks its plan in its
cell, prints the verdict and the closest approaches (or JSON), and names bad arguments and
damaged bags."""
from __future__ import annotations

import json

import pytest

from bag_fixtures import damage, damaged_copy
from conftest import CONFIG
from gmam_planner.cell.geometry import Pose
from gmam_planner.cli.main import main
from gmam_planner.trajectory.check import closest_approach, closest_arm_approach
from planning_fixtures import recorded_bag, trajectory_copy

SHELVES = CONFIG / "shelves.yaml"


@pytest.mark.slow
def test_gmam_check_passes_a_recorded_plan(tmp_path, planned, capsys):
    bag = recorded_bag(tmp_path, planned)
    assert main(["check", str(bag), "--params", str(SHELVES)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"OK: {bag}: ") and "collision-free at 0.01 rad" in out


@pytest.mark.slow
def test_gmam_check_steps_at_the_cells_check_resolution_unless_told(tmp_path, planned, capsys):
    import yaml
    doc = yaml.safe_load(SHELVES.read_text())
    doc["/**"]["ros__parameters"]["planner"]["check_resolution"] = 0.005
    fine = tmp_path / "shelves_fine.yaml"
    fine.write_text(yaml.safe_dump(doc))
    bag = recorded_bag(tmp_path, planned)
    main(["check", str(bag), "--params", str(fine)])
    assert "collision-free at 0.005 rad" in capsys.readouterr().out
    main(["check", str(bag), "--params", str(fine), "--resolution", "0.02"])
    assert "collision-free at 0.02 rad" in capsys.readouterr().out


@pytest.mark.slow
def test_gmam_check_fails_a_recorded_plan_with_a_collision(tmp_path, planned, capsys):
    tr = trajectory_copy(planned[2])
    first = [i for i in range(tr.holding.index(next(h for h in tr.holding if h)))]
    tr.object_poses[first, 2] -= 0.03
    bag = recorded_bag(tmp_path, planned, tr, Pose.of(tr.object_poses[0, :3], tr.object_poses[0, 3:]))
    assert main(["check", str(bag), "--params", str(SHELVES)]) == 1
    out = capsys.readouterr().out
    assert out.startswith(f"FAILED: {bag}: 1 problem(s)") and "collision between points" in out


@pytest.mark.slow
def test_gmam_check_prints_the_closest_approach_and_fails_below_min_clearance(tmp_path, planned, capsys):
    cell, wc, plan, _, _ = planned
    d, link, box, t = closest_approach(wc, plan.trajectory)
    bag = recorded_bag(tmp_path, planned)
    assert main(["check", str(bag), "--params", str(SHELVES)]) == 0
    assert f"closest approach to an obstacle {d * 1000:.1f} mm ({link} to {box} at {t:.2f} s)" in \
        capsys.readouterr().out
    assert main(["check", str(bag), "--params", str(SHELVES), "--min-clearance", f"{d - 0.001:.4f}"]) == 0
    capsys.readouterr()
    assert main(["check", str(bag), "--params", str(SHELVES), "--min-clearance", f"{d + 0.001:.4f}"]) == 1
    out = capsys.readouterr().out
    assert out.startswith(f"FAILED: {bag}: 1 problem(s)") and "less than --min-clearance" in out


@pytest.mark.slow
@pytest.mark.parametrize("argv,fragment", [
    (["--params", str(SHELVES), "--min-arm-clearance", "0.5"],
     "parameter '--min-arm-clearance' = 0.5: must be <= 0.1"),
    (["--params", str(CONFIG / "table.yaml")], "parameter '--params'"),
    (["--params", str(SHELVES), "--resolution", "0"], "parameter '--resolution' = 0.0"),
    (["--params", str(SHELVES), "--min-clearance", "-0.01"],
     "parameter '--min-clearance' = -0.01: must be >= 0.0"),
    (["--params", str(SHELVES), "--min-clearance", "1"], "parameter '--min-clearance' = 1.0: must be <= 0.1"),
])
def test_gmam_check_names_bad_arguments(tmp_path, planned, capsys, argv, fragment):
    bag = recorded_bag(tmp_path, planned)
    assert main(["check", str(bag), *argv]) == 2
    err = capsys.readouterr().err
    assert fragment in err and "Traceback" not in err


def test_gmam_check_names_a_folder_that_is_no_bag(tmp_path, capsys):
    assert main(["check", str(tmp_path), "--params", str(SHELVES)]) == 2
    assert "parameter 'BAG'" in capsys.readouterr().err


@pytest.mark.slow
def test_gmam_check_json_carries_the_verdict_problems_and_distances(tmp_path, planned, capsys):
    cell, wc, plan, _, _ = planned
    bag = recorded_bag(tmp_path, planned)
    d_arms = closest_arm_approach(wc, plan.trajectory)[0]
    assert main(["check", str(bag), "--params", str(SHELVES), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] is True and report["problems"] == [] and report["cell"] == "shelves"
    assert report["points"] == len(plan.trajectory.times)
    assert report["closest_between_arms"]["distance"] == pytest.approx(d_arms)
    assert report["closest_obstacle"]["obstacle"].startswith("obstacle/")
    assert main(["check", str(bag), "--params", str(SHELVES), "--json",
                 "--min-arm-clearance", f"{d_arms + 0.001:.4f}"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] is False and len(report["problems"]) == 1
    assert "--min-arm-clearance" in report["problems"][0]


@pytest.mark.slow
def test_gmam_check_names_a_damaged_bag(tmp_path, capsys):
    from gmam_planner.cli.main import main
    damaged = damaged_copy(tmp_path, 1794)
    assert main(["check", str(damaged), "--params",
                 str(CONFIG / "table.yaml")]) == 2
    err = capsys.readouterr().err
    assert f"parameter 'BAG' = '{damaged}': damaged or unreadable bag" in err and "Traceback" not in err


@pytest.fixture(scope="module")
def table_cell() -> str:
    return str(CONFIG / "table.yaml")


@pytest.mark.slow
@pytest.mark.parametrize("where", ["message", "metadata_yaml"])
def test_gmam_check_refuses_a_damaged_bag_naming_it(new_bag, where, table_cell, capsys):
    from gmam_planner.cli.main import main
    fragment = damage(new_bag, where)
    assert main(["check", str(new_bag), "--params", table_cell]) == 2
    err = capsys.readouterr().err
    assert f"parameter 'BAG' = '{new_bag}': damaged bag: plan.mcap: " in err and fragment in err, err
    assert "Traceback" not in err and "OK" not in err
