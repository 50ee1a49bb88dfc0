"""gmam_msgs/action/PlanManipulation is the service's query as an action: its goal is the
service's request, its result the service's response, field for field."""
from __future__ import annotations

from gmam_msgs.action import PlanManipulation as Action
from gmam_msgs.srv import PlanManipulation as Service


def _constants(cls) -> dict[str, int]:
    return {k: getattr(cls, k) for k in dir(cls) if k.isupper() and isinstance(getattr(cls, k), int)}


def test_the_goal_is_the_services_request():
    assert Action.Goal.get_fields_and_field_types() == Service.Request.get_fields_and_field_types()


def test_the_result_is_the_services_response_with_its_status_codes():
    assert Action.Result.get_fields_and_field_types() == Service.Response.get_fields_and_field_types()
    assert _constants(Action.Result) == _constants(Service.Response)
    assert _constants(Service.Response)["CANCELED"] == 7


def test_the_feedback_carries_the_best_plan_so_far():
    assert Action.Feedback.get_fields_and_field_types() == {
        "elapsed": "double", "expansions": "uint32", "has_plan": "boolean",
        "best_path_duration": "double", "best_transitions": "uint32", "improvements": "uint32"}


def test_the_status_codes_are_the_planners():
    from gmam_planner.status import Status
    assert {s.name: int(s) for s in Status} == _constants(Service.Response)
