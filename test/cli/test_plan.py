"""`gmam plan` (gmam_planner.cli.plan): bad arguments are named before any ROS call; with
--record, a plan whose bag was not written says why (the response's bag_error) and exits 1, one
whose bag was written names it and exits 0 (issue 35, defect 3); the summary lists the gripper
events when it knows the cell's arms."""
from __future__ import annotations

import json

import pytest

from conftest import CONFIG
from gmam_planner.cli.main import main
from msg_fixtures import make_plan

SHELVES = str(CONFIG / "shelves.yaml")
POSES = ["--start", "0.55,1.10,0.822", "--goal", "0.47,-0.96,0.772"]


@pytest.mark.parametrize("argv,fragment", [
    (["--params", SHELVES, *POSES, "--seed", "-3"],
     "parameter '--seed' = -3: must be an integer in [0, 4294967295]"),
    (["--params", SHELVES, *POSES, "--seed", "4294967296"], "parameter '--seed'"),
    (["--params", SHELVES, "--start", "1,2", "--goal", "0.47,-0.96,0.772"], "got 2"),
    (["--params", SHELVES, *POSES, "--start-arm", "left=1,2,3"], "expected 7 joint positions"),
    (["--params", SHELVES, *POSES, "--start-arm", "elbow=1,2,3,4,5,6,7"], "ARM one of left, right"),
    ([*POSES, "--start-arm", "left=1,2,3,4,5,6,7"], "needs --params"),
    (["--start", "nan,1.10,0.822", "--goal", "0.47,-0.96,0.772"], "parameter '--start' = 'nan,1.10,0.822': "
                                                                   "position has non-finite values"),
    (["--start", "0.55,1.10,0.822", "--goal", "0.47,-0.96,0.772,0,0,1,1"],
     "parameter '--goal' = '0.47,-0.96,0.772,0,0,1,1': orientation is not a unit quaternion"),
    ([*POSES, "--timeout", "-1"], "parameter '--timeout' = -1.0: must be >= 0"),
    ([*POSES, "--timeout", "inf"], "parameter '--timeout' = inf: must be finite"),
    ([*POSES, "--tolerance", "nan"], "parameter '--tolerance' = nan: must be finite"),
    ([*POSES, "--method", "rrt"], "parameter '--method' = 'rrt': expected one of gmam, random_mmp"),
])
def test_bad_plan_arguments_are_named(capsys, argv, fragment):
    assert main(["plan", *argv, "--wait", "0"]) == 2
    err = capsys.readouterr().err
    assert fragment in err and "Traceback" not in err


def test_a_negative_wait_is_named(capsys):
    assert main(["plan", *POSES, "--wait", "-5"]) == 2
    assert "parameter '--wait' = -5.0" in capsys.readouterr().err


class FakeClient:
    """The service's answer without a service: a solved plan, its bag written or not."""

    response = None
    requests: list = []

    def __init__(self, node=None):
        self.client = type("C", (), {"srv_name": "/gmam/plan_manipulation"})()

    def wait(self, timeout):
        return True

    def call_ready(self, request, timeout):
        FakeClient.requests.append(request)
        return FakeClient.response

    def close(self):
        pass


def answer(bag_path: str = "", bag_error: str = ""):
    srv = pytest.importorskip("gmam_msgs.srv")
    from gmam_msgs_py import plan_conv as pc
    res = pc.fill_response(srv.PlanManipulation.Response(success=True, status=0, message="plan found"),
                           make_plan())
    res.bag_path, res.bag_error = bag_path, bag_error
    if bag_error:
        res.message += f"; bag not written: {bag_error}"
    return res


@pytest.fixture()
def fake_service(monkeypatch):
    pytest.importorskip("rclpy")
    from gmam_planner.ros import client
    monkeypatch.setattr(client, "PlanClient", FakeClient)
    FakeClient.requests = []
    return FakeClient


ARGS = ["plan", "--start", "0.5,1.1,0.82", "--goal", "0.45,-1.05,0.772", "--record"]


def test_a_bag_that_was_not_written_is_said_and_exits_1(fake_service, capsys):
    from gmam_planner.cli.main import main
    fake_service.response = answer(bag_error="/data/bags is not a directory")
    assert main(ARGS) == 1
    assert fake_service.requests[0].record is True
    out = capsys.readouterr().out
    assert out.startswith("OK (status 0): plan found; bag not written: /data/bags is not a directory")
    assert "  bag NOT written: /data/bags is not a directory\n" in out and "  bag: " not in out


def test_the_json_summary_carries_bag_error(fake_service, capsys):
    from gmam_planner.cli.main import main
    fake_service.response = answer(bag_error="No space left on device")
    assert main(ARGS + ["--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["success"] is True and out["bag_path"] == "" and out["bag_error"] == "No space left on device"


def test_a_written_bag_is_named_and_exits_0(fake_service, capsys):
    from gmam_planner.cli.main import main
    fake_service.response = answer(bag_path="/data/bags/plan_1")
    assert main(ARGS) == 0
    out = capsys.readouterr().out
    assert "  bag: /data/bags/plan_1\n" in out and "NOT written" not in out


def test_gmam_plan_lists_the_gripper_events_when_it_knows_the_cells_arms(capsys):
    pytest.importorskip("rclpy")
    pytest.importorskip("gmam_msgs.srv")
    from gmam_msgs.srv import PlanManipulation
    from gmam_msgs_py import plan_conv as pc
    from gmam_planner.cli.plan import print_summary, summary
    plan = make_plan()
    resp = pc.fill_response(PlanManipulation.Response(success=True), plan)
    assert "gripper_events" not in summary(resp)  # no --params: the arms' names are unknown
    out = summary(resp, ["a", "b"])
    t = plan.trajectory.times[20]  # the first point "a" holds the object at
    assert out["gripper_events"] == [{"arm": "a", "action": "close", "start": pytest.approx(t, abs=1e-9),
                                      "end": pytest.approx(t, abs=1e-9)}]  # times to the ns, as sent
    print_summary(out)
    assert f"grippers: a close at {t:.2f} s\n" in capsys.readouterr().out


@pytest.mark.parametrize("cell,why", [
    ("shelves.yaml", "the plan's arms include a"),  # the same joints, other arm names
    ("table.yaml", "the plan moves baxter/left_s0, baxter/left_s1, baxter/left_e0, ... (14 joints)"),
])
def test_a_plan_of_another_cell_than_params_is_printed_then_params_is_named(fake_service, capsys, cell, why):
    """The planner serves one cell, --params names another: the plan (and its bag) stand and
    are printed, then the mismatch is one line naming --params, exit 2; no traceback."""
    from gmam_planner.cli.main import main
    fake_service.response = answer(bag_path="/data/bags/plan_1")
    params = str(CONFIG / cell)
    assert main(ARGS + ["--params", params]) == 2
    captured = capsys.readouterr()
    assert captured.out.startswith("OK (status 0): plan found")
    assert "  bag: /data/bags/plan_1\n" in captured.out
    assert captured.err == \
        f"gmam plan: parameter '--params' = '{params}': not the cell the planner serves: {why}\n"


def test_a_missing_service_is_said_on_stderr_so_json_output_stays_json(fake_service, monkeypatch, capsys):
    from gmam_planner.cli.main import main
    monkeypatch.setattr(FakeClient, "wait", lambda self, timeout: False)
    assert main(ARGS + ["--json", "--wait", "0"]) == 1
    captured = capsys.readouterr()
    assert captured.out == "" and "gmam plan: service /gmam/plan_manipulation not available" in captured.err
