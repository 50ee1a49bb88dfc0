"""The soak's bad requests (gmam_planner.ros.soak_clients): each kind, as the clients send it
over the service and the action, is refused by the planner naming the field the soak expects
(planned on the real shelves cell: conftest.py's session fixture ``setup``)."""
from __future__ import annotations

import pytest

from gmam_msgs.action import PlanManipulation as PlanAction
from gmam_msgs.srv import PlanManipulation
from gmam_msgs_py.plan_conv import request_from_msg
from gmam_planner.bench.soak_plan import BAD_REQUESTS, refusal_problem
from gmam_planner.ros.soak_clients import bad_request
from gmam_planner.status import Status


def context(cell, wc) -> dict:
    return {"arms": list(cell.arms), "joints": {a: list(wc.joint_names(a)) for a in cell.arms},
            "hi": {a: [float(v) for v in wc.limits(a)[1]] for a in cell.arms}}


@pytest.mark.parametrize("message_type", [PlanManipulation.Request, PlanAction.Goal])
def test_every_bad_request_is_refused_naming_its_field(setup, message_type):
    cell, wc, artifacts, planner, queries = setup
    ctx = context(cell, wc)
    problems = []
    for start, goal in queries:  # a start on each shelf board
        for name, _field in BAD_REQUESTS:
            result = planner.plan(request_from_msg(bad_request(name, start, goal, ctx, message_type)))
            problem = refusal_problem(name, Status.name_of(result.status), result.message)
            if problem:
                problems.append(problem)
    assert problems == []


def test_an_unknown_bad_kind_is_an_error(setup):
    cell, wc, _, _, queries = setup
    with pytest.raises(KeyError):
        bad_request("teleportation", *queries[0], context(cell, wc), PlanManipulation.Request)
