"""Small rclpy clients of /gmam/plan_manipulation, the service and the action (used by
`gmam plan`, the demo and the bench)."""
from __future__ import annotations

import time
from typing import Any, Callable, Sequence

import rclpy
from rclpy.action import ActionClient
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from gmam_msgs.action import PlanManipulation as PlanManipulationAction
from gmam_msgs.srv import PlanManipulation
from gmam_msgs_py.plan_conv import pose_to_msg

from ..cell.geometry import Pose
from .common import PLAN_ACTION, PLAN_SERVICE, SERVICE_QOS


def pose_from_values(values: Sequence[float]) -> Pose:
    """[x, y, z], [x, y, z, yaw] or [x, y, z, qx, qy, qz, qw] -> Pose (quaternion kept as given)."""
    import numpy as np

    from ..cell.geometry import yaw_quat
    v = [float(x) for x in values]
    if len(v) == 3:
        return Pose(np.array(v), np.array([0.0, 0.0, 0.0, 1.0]))
    if len(v) == 4:
        return Pose(np.array(v[:3]), yaw_quat(v[3]))
    if len(v) == 7:
        return Pose(np.array(v[:3]), np.array(v[3:]))
    raise ValueError(f"expected 3 (x,y,z), 4 (x,y,z,yaw) or 7 (x,y,z,qx,qy,qz,qw) numbers, got {len(v)}")


def make_request(start: Pose, goal: Pose, method: str = "gmam", timeout: float = 0.0, seed: int = 0,
                 record: bool = False, goal_tolerance: float = 0.0,
                 start_state: dict[str, float] | None = None,
                 start_holding: str = "", planning_time: float = 0.0,
                 message_type: type = PlanManipulation.Request) -> Any:
    """A service request (or, with ``message_type=PlanManipulationAction.Goal``, an action
    goal: the same fields).  ``start_state``: joint name -> position of the arms now (empty:
    every arm at home); ``start_holding``: the arm holding the object now ("" = none);
    ``planning_time``: the anytime budget in s (0 = the node's)."""
    from sensor_msgs.msg import JointState
    state = JointState(name=list(start_state or {}), position=[float(v) for v in (start_state
                                                                                  or {}).values()])
    return message_type(object_start=pose_to_msg(start), object_goal=pose_to_msg(goal),
                        goal_tolerance=goal_tolerance, method=method, timeout=timeout, seed=seed,
                        record=record,
                        start_state=state, start_holding=start_holding, planning_time=planning_time)


def _spin_until(node: Node, future: Future, deadline: float) -> bool:
    while not future.done() and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    return future.done()


class PlanClient:
    def __init__(self, node: Node | None = None):
        self._own = node is None
        if self._own and not rclpy.ok():
            rclpy.init()
        self.node = node or Node("gmam_plan_client")
        self.client = self.node.create_client(PlanManipulation, PLAN_SERVICE, qos_profile=SERVICE_QOS)

    def wait(self, timeout: float) -> bool:
        return self.client.wait_for_service(timeout_sec=timeout)

    def call(self, request: PlanManipulation.Request, timeout: float) -> PlanManipulation.Response | None:
        future = self.client.call_async(request)
        if not _spin_until(self.node, future, time.monotonic() + timeout):
            self.client.remove_pending_request(future)
            return None
        return future.result()

    def call_ready(self, request: PlanManipulation.Request,
                   timeout: float) -> PlanManipulation.Response | None:
        """Call, retrying while the planner reports NOT_READY (still receiving artifacts); any
        other answer, MISCONFIGURED included (waiting cannot help), is returned."""
        deadline = time.monotonic() + timeout
        while True:
            res = self.call(request, max(1.0, deadline - time.monotonic()))
            ready = res is None or res.status != PlanManipulation.Response.NOT_READY
            if ready or time.monotonic() > deadline:
                return res
            time.sleep(1.0)

    def close(self) -> None:
        self.node.destroy_node()
        if self._own and rclpy.ok():
            rclpy.shutdown()


class PlanGoal:
    """A goal the action accepted: its feedback arrives while :meth:`result` waits."""

    def __init__(self, node: Node, handle: Any):
        self.node, self.handle = node, handle
        self._result = handle.get_result_async()

    def done(self) -> bool:
        """Whether the result has come (spin the node to receive it)."""
        return self._result.done()

    def cancel(self) -> None:
        """Ask the planner to stop; the result (the best plan so far) still comes."""
        self.handle.cancel_goal_async()

    def result(self, timeout: float) -> tuple[PlanManipulationAction.Result | None, int]:
        """(The result, the goal's ``action_msgs/GoalStatus`` code), or (None, STATUS_UNKNOWN)
        when none came within ``timeout`` s.  Ctrl-C while it waits cancels the goal and then
        waits for the result."""
        from action_msgs.msg import GoalStatus
        try:
            done = _spin_until(self.node, self._result, time.monotonic() + timeout)
        except KeyboardInterrupt:
            self.cancel()
            done = _spin_until(self.node, self._result, time.monotonic() + 10.0)
        if not done:
            return None, GoalStatus.STATUS_UNKNOWN
        wrapped = self._result.result()
        return wrapped.result, wrapped.status


class PlanActionClient:
    """The action /gmam/plan_manipulation: a goal (the service's request fields), feedback at
    every better plan and at least every 0.5 s, and cancel returning the best plan so far."""

    def __init__(self, node: Node | None = None):
        self._own = node is None
        if self._own and not rclpy.ok():
            # Ctrl-C must reach PlanGoal.result as KeyboardInterrupt (to cancel the goal), not
            # shut the context down under it as rclpy's own handler would
            rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        self.node = node or Node("gmam_plan_action_client")
        self.client = ActionClient(self.node, PlanManipulationAction, PLAN_ACTION)

    def wait(self, timeout: float) -> bool:
        return self.client.wait_for_server(timeout_sec=timeout)

    def send(self, goal: PlanManipulationAction.Goal,
             on_feedback: Callable[[PlanManipulationAction.Feedback], None] | None = None,
             timeout: float = 10.0) -> PlanGoal | None:
        """Send ``goal`` (see :func:`make_request`); None when it was not accepted in time."""
        callback = (lambda msg: on_feedback(msg.feedback)) if on_feedback is not None else None
        future = self.client.send_goal_async(goal, feedback_callback=callback)
        if not _spin_until(self.node, future, time.monotonic() + timeout):
            return None
        handle = future.result()
        return PlanGoal(self.node, handle) if handle.accepted else None

    def close(self) -> None:
        self.client.destroy()
        self.node.destroy_node()
        if self._own and rclpy.ok():
            rclpy.shutdown()
