"""planner_node: answers /gmam/plan_manipulation with G_MAM search (or Random-MMP), as a
service and as an action with feedback and cancel.

Takes the automaton from graph_node (``/gmam/automaton``) and the roadmaps, heuristic and
primitives from preprocessing_node (``/gmam/roadmaps``, ``/gmam/heuristic``,
``/gmam/artifacts``), all latched; it never recomputes them.  Queries are planned one at a
time: the service's calls and the action's goals wait for the query being planned (goals in
the order they were accepted; a goal is never dropped, and one waiting never disturbs the one
planned).  The action's feedback (``elapsed``, ``expansions``, ``has_plan``,
``best_path_duration``, ``best_transitions``, ``improvements``) comes at every better plan and
at least every 0.5 s; a cancel ends the search at once and returns its best plan so far (goal
status CANCELED).  A goal cancelled while it waits (queued behind another goal, or for a service
call being planned) ends CANCELED at once too, out of turn.  With ``record`` the solution is
written as an MCAP rosbag2 under the cell's ``planner.bag_dir``, which clients cannot change.
That directory is made and probed at start-up, and again when ``planner.bag_dir`` is set at run
time: one where no bag can be written stops the node (exit 2), or refuses the change, naming
``planner.bag_dir``.  A recording that fails anyway (the directory removed, the disk full)
leaves the plan answered and says why in the response's ``bag_error``.
With the cell's ``planner.warm_up`` the node loads the warm cache (the planner's task-invariant
IK, see :mod:`gmam_planner.warm_cache`) from ``preprocessing.cache_dir`` once it has the
artifacts, or computes and saves it, before it reports ready (requests wait meanwhile).
"""
from __future__ import annotations

import sys
import threading
import time
from collections import deque

from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node

from gmam_msgs.action import PlanManipulation as PlanManipulationAction
from gmam_msgs.msg import Artifacts as ArtifactsMsg
from gmam_msgs.msg import Automaton as AutomatonMsg
from gmam_msgs.msg import Heuristic as HeuristicMsg
from gmam_msgs.msg import RoadmapArray
from gmam_msgs.srv import PlanManipulation
from gmam_msgs_py.artifacts_conv import artifacts_from_msgs, heuristic_from_msg, roadmap_from_msg
from gmam_msgs_py.automaton_conv import automaton_from_msg
from gmam_msgs_py.plan_conv import fill_answer, request_from_msg

from ..automaton import build_automaton
from ..bags import write_new_plan_bag
from ..bags.names import writable_bag_dir
from ..cell.model import check_planned_k, expand_path
from ..planner import Planner, PlanResult
from ..preprocessing.artifact_check import artifact_problem
from ..search.gmam import PROGRESS_PERIOD, Progress
from ..status import Status
from ..world.baxter_model import BAXTER_URDF, find_share_dir
from ..world.workcell import Workcell
from .common import LATCHED, PLAN_ACTION, PLAN_SERVICE, SERVICE_QOS, run_node
from .graph_node import AUTOMATON_TOPIC
from .params import load_node_cell
from .preprocessing_node import ARTIFACTS_TOPIC, HEURISTIC_TOPIC, ROADMAPS_TOPIC

# What the planner waits for: key -> (message type, latched topic).
_INPUTS = {"automaton": (AutomatonMsg, AUTOMATON_TOPIC), "artifacts": (ArtifactsMsg, ARTIFACTS_TOPIC),
           "roadmaps": (RoadmapArray, ROADMAPS_TOPIC), "heuristic": (HeuristicMsg, HEURISTIC_TOPIC)}


# query-time settings a running node takes on at once (`ros2 param set`); the rest of the cell
# is read at start-up
RUNTIME_PARAMETERS = ("planner.timeout", "planner.goal_tolerance", "planner.bag_dir",
                      "planner.velocity_scaling",
                      "planner.max_acceleration", "planner.gripper_time", "planner.planning_time",
                      "planner.overlap_motions", "planner.lazy_search", "planner.child_candidates")


# what a message that is not what our own nodes publish raises when it is read
_MALFORMED = (ValueError, KeyError, IndexError, TypeError, AttributeError)


class PlannerNode(Node):
    def __init__(self) -> None:
        super().__init__("planner_node", allow_undeclared_parameters=True)  # see ros_params
        self.cell = load_node_cell(self, require_geometry=True, runtime=RUNTIME_PARAMETERS,
                                   apply=self._reconfigure,
                                   check=self._check_bag_dir)
        # before the workcell (seconds to load): a node that could plan or record nothing stops
        # at once instead of waiting for artifacts
        check_planned_k(self.cell)
        self.bag_dir = writable_bag_dir(self.cell.planner.bag_dir)
        self.workcell = Workcell(self.cell)
        urdf = (find_share_dir() / BAXTER_URDF).read_text()
        self._descriptions = {robot.name: urdf for robot in self.cell.robots}
        self._received: dict[str, object] = {}
        # topic -> why its message was ignored (another cell's file): said in NOT_READY answers
        self._rejected: dict[str, str] = {}
        self._inputs_in_use: dict[str, object] = {}  # the messages self.planner was built from
        self._expected = build_automaton(self.cell.arms, self.cell.k, self.cell.sig_s, self.cell.sig_h)
        self.planner: Planner | None = None
        for key, (msg_type, topic) in _INPUTS.items():
            self.create_subscription(msg_type, topic, lambda m, k=key: self._receive(k, m), LATCHED)
        # one query at a time: the service's calls and the action's goals take turns on the planner
        self._planning = threading.Lock()
        self._goals: deque = deque()  # accepted goals waiting for the one being planned
        self._goal_running = False
        self._goal_lock = threading.Lock()
        self._cancels: dict[bytes, threading.Event] = {}  # goal id -> its search's cancel flag
        self._out_of_turn: set[bytes] = set()  # goals cancelled in the queue, run at once to end them
        self.create_service(PlanManipulation, PLAN_SERVICE, self._serve, qos_profile=SERVICE_QOS,
                            callback_group=MutuallyExclusiveCallbackGroup())
        self._action = ActionServer(self, PlanManipulationAction, PLAN_ACTION, execute_callback=self._execute,
                                    goal_callback=lambda goal: GoalResponse.ACCEPT,
                                    handle_accepted_callback=self._accepted,
                                    cancel_callback=self._cancel,
                                    callback_group=ReentrantCallbackGroup())
        self._wait_timer = self.create_timer(5.0, self._log_waiting)
        self.get_logger().info(f"cell '{self.cell.name}': waiting for {', '.join(self._missing())}")

    def _check_bag_dir(self, cell) -> None:
        """A new planner.bag_dir must take bags (a ParameterError refuses the change)."""
        if cell.planner.bag_dir != self.cell.planner.bag_dir:
            writable_bag_dir(cell.planner.bag_dir)

    def _reconfigure(self, cell) -> None:
        """New run-time settings (validated): the next queries use them."""
        changes = [f"planner.{f}: {getattr(self.cell.planner, f)!r} -> {getattr(cell.planner, f)!r}"
                   for f in (n.removeprefix("planner.") for n in RUNTIME_PARAMETERS)
                   if getattr(self.cell.planner, f) != getattr(cell.planner, f)]
        self.cell = self.workcell.cell = cell
        if self.planner is not None:
            self.planner.cell = cell
        self.bag_dir = expand_path(cell.planner.bag_dir).absolute()
        self.get_logger().info("parameters changed: " + ("; ".join(changes) or "no change"))

    def _missing(self) -> list[str]:
        return [topic for key, (_, topic) in _INPUTS.items() if key not in self._received]

    def _log_waiting(self) -> None:
        missing = self._missing()
        if missing:
            self.get_logger().info(f"still waiting for {', '.join(missing)}")
        else:
            self._wait_timer.cancel()

    def _receive(self, key: str, msg) -> None:
        self._received[key] = msg
        if len(self._received) < len(_INPUTS):
            return
        try:
            artifacts = artifacts_from_msgs(self._received["artifacts"], self._received["roadmaps"],
                                            self._received["heuristic"])
        except _MALFORMED as exc:  # a message from some other publisher: never fatal
            self._reject(self._malformed_part(), f"inconsistent preprocessing artifacts: {exc!r}")
            return
        if artifacts.cell_hash != self.cell.digest():
            self._reject("artifacts", "the preprocessing artifacts are for a different cell file")
            return
        try:
            automaton = automaton_from_msg(self._received["automaton"])
            difference = self._expected.difference(automaton)
        except _MALFORMED as exc:
            self._reject("automaton", f"malformed G_MAM message: {exc}")
            return
        if difference is not None:
            # graph_node runs with another cell file: every query would fail on it
            self._reject("automaton", f"its G_MAM has {difference} for this cell's file")
            return
        problem = artifact_problem(artifacts, self.cell, [st.name for st in automaton.states])
        if problem is not None:
            self._reject(problem[0], f"its contents do not fit this cell: {problem[1]}")
            return
        try:
            planner = Planner(self.cell, self.workcell, automaton, artifacts)
        except _MALFORMED as exc:
            self._reject("artifacts", f"cannot plan with these artifacts: {exc!r}")
            return
        self._rejected.clear()
        self._inputs_in_use = dict(self._received)
        if self.cell.planner.warm_up:
            self._warm_up(planner)
        self.planner = planner
        self.get_logger().info(
            f"ready: {len(artifacts.stable_poses)} stable poses, {len(artifacts.handoffs)} handoffs, "
            f"roadmaps {', '.join(f'{a}={len(r.vertices)}' for a, r in artifacts.roadmaps.items())}; "
            f"plans verified every {self.cell.planner.check_resolution:g} rad (planner.check_resolution), "
            f"better plans searched for {self.cell.planner.planning_time:g} s (planner.planning_time); "
            f"serving {PLAN_SERVICE} (service and action)")

    def _malformed_part(self) -> str:
        """Which of the three artifact messages does not convert (converted on its own, so the
        log names its topic), where the three together did not."""
        for part, convert in (("roadmaps", lambda m: [roadmap_from_msg(r) for r in m.roadmaps]),
                              ("heuristic", heuristic_from_msg)):
            try:
                convert(self._received[part])
            except _MALFORMED:
                return part
        return "artifacts"

    def _reject(self, key: str, reason: str) -> None:
        """Log why the message on ``key``'s topic is ignored, and put back the one the planner
        was built from (if any): the next message on another topic is judged with that, not
        rejected again for this one."""
        topic = _INPUTS[key][1]
        if key in self._inputs_in_use:
            self._received[key] = self._inputs_in_use[key]
        else:
            self._received.pop(key, None)
        self._rejected[topic] = reason
        keeps = "; still serving with the earlier one" if self.planner is not None else ""
        self.get_logger().error(f"ignoring {topic}: {reason} (is its node running with another cell "
                                f"file?){keeps}")

    def _warm_up(self, planner: Planner) -> None:
        """Load the warm cache, else compute and save it (planner.warm_up); never fatal."""
        path = planner.warm_cache_path()
        self.get_logger().info(f"warm-up: loading {path} or computing it (planner.warm_up)")
        try:
            seconds = planner.warm_up()
        except Exception as exc:  # noqa: BLE001 - queries then compute the same results lazily
            self.get_logger().error(f"warm-up failed ({exc!r}); continuing without it")
            return
        if planner.warm_source == "loaded":
            how = f"loaded from {path}"
        else:
            how = f"computed, saved to {path}" if planner.warm_saved else "computed (could not save it)"
        self.get_logger().info(f"warm-up: task-invariant IK {how} in {seconds:.2f} s")

    def _not_ready(self, out):
        """``out`` (a response or an action result) saying why no query can be planned yet."""
        out.success = False
        reasons = [f"ignored {topic}: {why}" for topic, why in self._rejected.items()]
        if self._missing():
            reasons.append(f"waiting for {', '.join(self._missing())}")
        if self._rejected:  # waiting cannot fix this: that node must restart with our file
            out.status, out.message = Status.MISCONFIGURED, "planner misconfigured: "
        else:
            out.status, out.message = Status.NOT_READY, "planner not ready: "
        out.message += "; ".join(reasons)
        return out

    def _answer(self, msg, out, progress=None, cancel=None):
        """Plan the query of ``msg`` (a service request or an action goal) into ``out`` (the
        response or the result), recording the plan when asked; never raises."""
        if self.planner is None:
            return self._not_ready(out)
        t0 = time.monotonic()
        try:
            request = request_from_msg(msg)
            if not self._take_planner(cancel):
                out.success, out.status = False, Status.CANCELED
                out.message = "cancelled while waiting for the planner (another query was being planned)"
                return out
            try:
                result: PlanResult = self.planner.plan(request, progress, cancel)
            finally:
                self._planning.release()
            fill_answer(out, result)
        except Exception as exc:  # noqa: BLE001 - the node must keep serving
            self.get_logger().error(f"planning failed: {exc!r}")
            out.success, out.status, out.message = False, Status.INTERNAL_ERROR, f"internal error: {exc}"
            return out
        if result.plan is not None and msg.record and out.success:
            try:
                stem = time.strftime("plan_%Y%m%d_%H%M%S_") + f"seed{msg.seed}"
                out.bag_path = str(write_new_plan_bag(self.bag_dir, stem, request, result.plan,
                                                      self._descriptions))
            except Exception as exc:  # noqa: BLE001 - the plan is still answered
                self.get_logger().error(f"bag not written: {exc!r}")
                out.bag_error = str(exc) or type(exc).__name__
                out.message += f"; bag not written: {out.bag_error}"
        self.get_logger().info(f"{msg.method or 'gmam'} request (seed {msg.seed}): {out.message} "
                               f"[{time.monotonic() - t0:.2f} s]")
        return out

    def _take_planner(self, cancel=None) -> bool:
        """Wait for the planner (one query at a time); False when ``cancel`` is set meanwhile: a
        goal cancelled while a service call is planned ends at once, not after that query."""
        if cancel is None:
            self._planning.acquire()
            return True
        while not self._planning.acquire(timeout=0.02):
            if cancel.is_set():
                return False
        return True

    def _serve(self, req: PlanManipulation.Request,
               res: PlanManipulation.Response) -> PlanManipulation.Response:
        return self._answer(req, res)

    # ---- the action -------------------------------------------------------------------------

    def _cancel(self, goal_handle) -> CancelResponse:
        """Accept every cancel; a goal being planned stops at once, and one waiting in the queue
        is taken out of it and run out of turn, to end CANCELED at once."""
        goal_id = bytes(goal_handle.goal_id.uuid)
        event = self._cancels.get(goal_id)
        if event is not None:
            event.set()
            return CancelResponse.ACCEPT
        with self._goal_lock:
            waiting = [g for g in self._goals if bytes(g.goal_id.uuid) == goal_id]
            for g in waiting:
                self._goals.remove(g)
                self._out_of_turn.add(goal_id)
        for g in waiting:
            g.execute()  # its _run_goal waits for the cancel's state change, then ends it
        return CancelResponse.ACCEPT

    def _accepted(self, goal_handle) -> None:
        """Run an accepted goal now, or after the goals before it."""
        with self._goal_lock:
            if self._goal_running:
                self._goals.append(goal_handle)
                return
            self._goal_running = True
        goal_handle.execute()

    def _next_goal(self) -> None:
        with self._goal_lock:
            if self._goals:
                self._goals.popleft().execute()
            else:
                self._goal_running = False

    def _execute(self, goal_handle) -> PlanManipulationAction.Result:
        goal_id = bytes(goal_handle.goal_id.uuid)
        with self._goal_lock:
            out_of_turn = goal_id in self._out_of_turn
        try:
            if out_of_turn:  # cancelled in the queue: the goal being planned keeps its turn
                return self._end_cancelled(goal_handle)
            return self._run_goal(goal_handle)
        finally:
            if out_of_turn:
                with self._goal_lock:
                    self._out_of_turn.discard(goal_id)
            else:
                self._next_goal()

    @staticmethod
    def _cancel_requested(goal_handle, wait: float = 1.0) -> bool:
        """Whether the goal is being cancelled, waiting up to ``wait`` s for the state change
        rclpy makes just after the cancel callback (which may run first)."""
        deadline = time.monotonic() + wait
        while not goal_handle.is_cancel_requested and time.monotonic() < deadline:
            time.sleep(0.002)
        return goal_handle.is_cancel_requested

    def _end_cancelled(self, goal_handle) -> PlanManipulationAction.Result:
        result = PlanManipulationAction.Result()
        result.status, result.message = Status.CANCELED, "cancelled while it waited for its turn"
        if self._cancel_requested(goal_handle):
            goal_handle.canceled()
        else:  # cannot happen: it was cancelled; abort rather than leave it unanswered
            goal_handle.abort()
        return result

    def _run_goal(self, goal_handle) -> PlanManipulationAction.Result:
        result = PlanManipulationAction.Result()
        cancel = self._cancels.setdefault(bytes(goal_handle.goal_id.uuid), threading.Event())
        if goal_handle.is_cancel_requested:  # cancelled while it waited
            self._cancels.pop(bytes(goal_handle.goal_id.uuid), None)
            goal_handle.canceled()
            result.status, result.message = Status.CANCELED, "cancelled before planning started"
            return result
        t0 = time.monotonic()
        latest: list[Progress | None] = [None]
        better = threading.Event()  # a better plan: feedback now
        done = threading.Event()

        def progress(p: Progress) -> None:
            previous = latest[0]
            latest[0] = p
            if p.has_plan and (previous is None or not previous.has_plan
                               or p.improvements != previous.improvements):
                better.set()

        def feed() -> None:
            while not done.is_set():
                better.wait(PROGRESS_PERIOD)
                better.clear()
                if goal_handle.is_cancel_requested:
                    cancel.set()
                if done.is_set():
                    break
                goal_handle.publish_feedback(self._feedback(latest[0], time.monotonic() - t0))

        feeder = threading.Thread(target=feed, name="gmam-feedback", daemon=True)
        feeder.start()
        try:
            self._answer(goal_handle.request, result, progress, cancel)
        finally:
            done.set()
            better.set()
            feeder.join()
            self._cancels.pop(bytes(goal_handle.goal_id.uuid), None)
        # a search stopped by a cancel can end before rclpy has marked the goal as cancelling
        if goal_handle.is_cancel_requested or (cancel.is_set() and self._cancel_requested(goal_handle)):
            goal_handle.canceled()
        else:
            goal_handle.succeed()
        return result

    @staticmethod
    def _feedback(p: Progress | None, elapsed: float) -> PlanManipulationAction.Feedback:
        fb = PlanManipulationAction.Feedback(elapsed=float(elapsed))
        if p is not None:
            fb.expansions = int(p.expansions)
            fb.improvements = int(p.improvements)
            if p.best is not None:
                fb.has_plan = True
                fb.best_path_duration = float(p.best.path_duration)
                fb.best_transitions = int(p.best.plan.statistics.transitions)
        return fb


def main(args: list[str] | None = None) -> int:
    # the action's cancel requests and the service's calls arrive while a query is planned
    return run_node(PlannerNode, "planner_node", args, threads=4)


if __name__ == "__main__":
    sys.exit(main())
