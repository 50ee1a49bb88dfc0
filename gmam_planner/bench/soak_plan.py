"""The figures of ``gmam soak`` (:mod:`gmam_planner.ros.soak`), ROS-free: its settings, the
requests it sends (seeded), the bad requests and the field each refusal must name, how the
answers are judged (every returned plan re-checked by
:func:`~gmam_planner.trajectory.check.check_trajectory`, the check of ``gmam check``) and the
table of a run."""

from __future__ import annotations

import math
import os
import random
import sys
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

if TYPE_CHECKING:
    from ..cell.geometry import Pose
    from ..cell.model import Cell
    from ..world.workcell import Workcell

CANCEL_WITHIN = 1.0  # s: a cancelled goal's result must follow its cancel this soon
CANCEL_BUDGET = 10.0  # s: the planning_time of a goal that is cancelled
CANCEL_DELAY = (0.1, 1.5)  # s after the goal was accepted: when it is cancelled
KILL_SPAN = 1.25  # kills are drawn over this many write windows from the staging directory's appearance
CALL_TIMEOUT = 900.0  # s a client waits for one answer (queued behind the other clients' queries)
RSS_TARGET_MB = 50.0
# the request mix (weights) of the soak
MIX = (("valid", 0.45), ("bad", 0.40), ("cancel", 0.15))
_FAILED_STATUSES = {"INVALID_REQUEST", "INTERNAL_ERROR", "NOT_READY", "MISCONFIGURED"}


# ---- bad requests: (name, the field the refusal must name) ---------------------------------
BAD_REQUESTS = (
    ("unknown_method", "method"),
    ("negative_timeout", "timeout"),
    ("infinite_timeout", "timeout"),
    ("nan_timeout", "timeout"),
    ("timeout_too_long", "timeout"),
    ("negative_planning_time", "planning_time"),
    ("nan_planning_time", "planning_time"),
    ("negative_goal_tolerance", "goal_tolerance"),
    ("unknown_arm_in_start_holding", "start_holding"),
    ("start_holding_without_a_grasp", "start_holding"),
    ("nan_start_position", "object_start"),
    ("infinite_goal_position", "object_goal"),
    ("nan_goal_orientation", "object_goal"),
    ("non_unit_quaternion", "object_goal"),
    ("zero_quaternion", "object_start"),
    ("start_in_the_air", "object_start"),
    ("unknown_joint", "start_state"),
    ("arm_given_in_part", "start_state"),
    ("joint_outside_its_limits", "start_state"),
    ("nan_joint_position", "start_state"),
    ("names_and_positions_differ_in_length", "start_state"),
)
BAD_FIELD = dict(BAD_REQUESTS)


def refusal_problem(name: str, status: str, message: str) -> str | None:
    """Why the answer to bad request ``name`` is wrong (None: refused, naming its field)."""
    want = BAD_FIELD[name]
    if status != "INVALID_REQUEST":
        return f"{name}: answered {status}, not INVALID_REQUEST ({message[:120]})"
    if message.split(":", 1)[0].strip() != want:
        return f"{name}: refused without naming {want}: {message[:160]}"
    return None


# ---- configuration ------------------------------------------------------------------------


@dataclass
class SoakConfig:
    params: str
    requests: int = 300
    clients: int = 4
    kills: int = 30
    corruptions: int = 30
    rebuilds: int = 3
    seed: int = 0
    queries: int = 24  # the pool of random queries valid requests and cancelled goals draw from
    warmup: int = 8
    out: str = "bench_out/soak"
    progress: bool = True
    argv: list[str] = field(default_factory=list)

    def check(self) -> None:
        from ..cell.params import ParameterError, check_seed

        check_seed("--seed", self.seed)
        for name in ("requests", "kills", "corruptions", "rebuilds", "warmup"):
            if getattr(self, name) < 0:
                raise ParameterError(f"--{name}", getattr(self, name), "must be >= 0")
        if self.clients < 1:
            raise ParameterError("--clients", self.clients, "must be >= 1")
        if self.queries < 1:
            raise ParameterError("--queries", self.queries, "must be >= 1")


def plan_tasks(config: SoakConfig) -> list[dict]:
    """The soak's requests, in order, deterministic for the seed: kind, query, request seed,
    the bad kind or the cancel delay."""
    rng = random.Random(config.seed)
    kinds, weights = zip(*MIX)
    bad = [name for name, _ in BAD_REQUESTS]
    rng.shuffle(bad)
    tasks, nbad = [], 0
    for i in range(config.requests):
        kind = rng.choices(kinds, weights)[0]
        task = {"id": i, "kind": kind, "query": rng.randrange(config.queries), "seed": rng.randrange(2**31)}
        if kind == "bad":
            task["bad"] = bad[nbad % len(bad)]
            nbad += 1
        elif kind == "cancel":
            task["delay"] = rng.uniform(*CANCEL_DELAY)
        tasks.append(task)
    return tasks


def check_returned_plan(wc: Workcell, cell: Cell, traj: dict, start: Pose, goal: Pose) -> list[str]:
    """The problems :func:`~gmam_planner.trajectory.check.check_trajectory` finds in a returned
    plan of the query (start, goal), every arm starting at home."""
    from ..trajectory.check import check_trajectory
    from ..trajectory.plan import Trajectory

    tr = Trajectory(
        list(traj["joint_names"]),
        np.asarray(traj["times"]),
        np.asarray(traj["positions"]),
        np.asarray(traj["object_poses"]),
        list(traj["holding"]),
    )
    home = {a: wc.home(a) for a in wc.arms}
    return check_trajectory(
        wc, tr, home, start, goal, cell.planner.goal_tolerance, cell.planner.check_resolution
    )


def percentile(values: list[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


def progress_bar(total: int, enabled: bool, desc: str) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, disable=not enabled, dynamic_ncols=True, file=sys.stderr)


def judge_soak(
    rows: list[dict], queries: Sequence[tuple[Pose, Pose]], wc: Workcell, cell: Cell, progress: bool
) -> dict:
    """The soak's figures: answered, wrong answers (each with why), overheads.  The plans of
    valid queries and cancelled goals are re-checked against their query; a bad request that
    came back with a plan is wrong already (its query is not the pool's)."""
    wrong: list[str] = []
    plans = failing = 0
    for r in rows:
        if r["kind"] == "bad":
            r.pop("traj", None)
    with progress_bar(sum(1 for r in rows if "traj" in r), progress, "re-checking plans") as bar:
        for r in rows:
            if "traj" in r:
                start, goal = queries[r["query"]]
                problems = check_returned_plan(wc, cell, r.pop("traj"), start, goal)
                plans += 1
                if problems:
                    failing += 1
                    wrong.append(f"request {r['id']} ({r['kind']}): its plan fails the check: {problems[:3]}")
                r["plan_ok"] = not problems
                bar.update(1)
    counts = {k: sum(1 for r in rows if r["kind"] == k) for k, _ in MIX}
    answered = {k: sum(1 for r in rows if r["kind"] == k and r["answered"]) for k, _ in MIX}
    valid_status: dict[str, int] = {}
    refused = 0
    cancels_ok = cancels_first = 0
    cancel_latency: list[float] = []
    for r in rows:
        if not r["answered"]:
            wrong.append(f"request {r['id']} ({r['kind']}): no answer")
            continue
        if r["kind"] == "valid":
            valid_status[r["status"]] = valid_status.get(r["status"], 0) + 1
            if r["status"] in _FAILED_STATUSES:
                wrong.append(f"request {r['id']} (valid): {r['status']}: {r['message'][:160]}")
        elif r["kind"] == "bad":
            problem = refusal_problem(r["bad"], r["status"], r["message"])
            if problem:
                wrong.append(f"request {r['id']} (bad): {problem}")
            else:
                refused += 1
        else:
            cancel_latency.append(r["latency"])
            if r["result_first"] and r["goal_status"] == 4:  # SUCCEEDED before the cancel was sent
                cancels_first += 1
            elif r["goal_status"] == 5 and r["latency"] <= CANCEL_WITHIN:  # CANCELED
                cancels_ok += 1
            else:
                wrong.append(
                    f"request {r['id']} (cancel): goal status {r['goal_status']} "
                    f"{r['latency']:.2f} s after the cancel ({r['status']}: {r['message'][:100]})"
                )
    overhead = [r["round_trip"] - r["search_time"] for r in rows if r["answered"] and "round_trip" in r]
    overhead_valid = [
        r["round_trip"] - r["search_time"] for r in rows if r["answered"] and r["kind"] == "valid"
    ]
    return {
        "requests": len(rows),
        "answered": sum(1 for r in rows if r["answered"]),
        "by_kind": counts,
        "answered_by_kind": answered,
        "bad_kinds": len({r.get("bad") for r in rows if r["kind"] == "bad"}),
        "valid_status": valid_status,
        "plans_returned": plans,
        "plans_failing_check": failing,
        "bad_refused_naming_field": refused,
        "cancels_canceled_within_1s": cancels_ok,
        "cancels_finished_before_cancel": cancels_first,
        "cancel_latency_p50": percentile(cancel_latency, 50),
        "cancel_latency_max": max(cancel_latency) if cancel_latency else None,
        "wrong_answers": len(wrong),
        "wrong": wrong[:50],
        "overhead_p50": percentile(overhead, 50),
        "overhead_p95": percentile(overhead, 95),
        "overhead_valid_p50": percentile(overhead_valid, 50),
        "overhead_valid_p95": percentile(overhead_valid, 95),
    }


def meta(config: SoakConfig, cell: Cell) -> dict:
    import platform

    return {
        "command": " ".join(config.argv) if config.argv else None,
        "params": config.params,
        "cell": cell.name,
        "requests": config.requests,
        "clients": config.clients,
        "kills": config.kills,
        "corruptions": config.corruptions,
        "rebuilds": config.rebuilds,
        "seed": config.seed,
        "queries": config.queries,
        "warmup": config.warmup,
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}",
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
    }


def json_default(o: Any) -> Any:
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def _s(v: float | None, unit: str = "s", digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    return f"{v:.{digits}f} {unit}"


def table(doc: dict) -> str:
    """The figures of a run as a Markdown table (figure | value | target)."""
    rows: list[tuple[str, str, str]] = []
    s, rss, k, c = doc.get("soak"), doc.get("rss_mb", {}), doc.get("kills"), doc.get("corruption")
    if s:
        kinds = s["by_kind"]
        rows += [
            (
                "requests sent / answered",
                f"{s['requests']} / {s['answered']} ({s['clients']} clients, {s['wall_s']:.0f} s)",
                "all answered",
            ),
            (
                "valid / bad / cancelled goals",
                f"{kinds['valid']} / {kinds['bad']} ({s['bad_kinds']} kinds) / {kinds['cancel']}",
                "",
            ),
            (
                "valid queries' answers",
                ", ".join(f"{n} {v}" for n, v in sorted(s["valid_status"].items())),
                "",
            ),
            (
                "plans returned / failing the re-check",
                f"{s['plans_returned']} / {s['plans_failing_check']}",
                "0 failing",
            ),
            (
                "bad requests refused naming the field",
                f"{s['bad_refused_naming_field']} / {kinds['bad']}",
                "all",
            ),
            (
                "cancels CANCELED within 1 s",
                f"{s['cancels_canceled_within_1s']} / {kinds['cancel']} (finished "
                f"before the cancel: {s['cancels_finished_before_cancel']}; slowest "
                f"{_s(s['cancel_latency_max'], digits=2)})",
                "all",
            ),
            ("wrong answers", str(s["wrong_answers"]), "0"),
            (
                "round trip minus search time, p50 / p95 (all calls)",
                f"{_s(s['overhead_p50'])} / {_s(s['overhead_p95'])}",
                "",
            ),
            (
                "the same, valid queries only",
                f"{_s(s['overhead_valid_p50'])} / {_s(s['overhead_valid_p95'])}",
                "",
            ),
            (
                "the same, one client (the warm-up), p50 / max",
                f"{_s(doc.get('warmup_overhead_p50'))} / {_s(doc.get('warmup_overhead_max'))}",
                "",
            ),
        ]
    if rss:
        growth = rss.get("growth_after_warmup")
        rows.append(
            (
                "planner RSS: ready / after warm-up / end (max)",
                f"{_s(rss.get('ready'), 'MB', 0)} / {_s(rss.get('after_warmup'), 'MB', 0)} / "
                f"{_s(rss.get('end'), 'MB', 0)} ({_s(rss.get('max'), 'MB', 0)})",
                "",
            )
        )
        if growth is not None:
            rows.append(
                ("planner RSS growth after warm-up", _s(growth, "MB", 1), f"< {RSS_TARGET_MB:.0f} MB")
            )
    if k:
        rows += [
            (
                "SIGKILLs while recording: during the write / after the bag was complete / no write seen",
                f"{k['kills']}: {k['during_write']} / {k['after_bag_complete']} / {k['write_not_seen']}",
                "",
            ),
            ("bags left unreadable (CRCs and read-back)", f"{k['bags_unreadable']} of {k['bags']}", "0"),
            (
                "temporaries left after the next recording",
                str(k["temporaries_left_after_next_recording"]),
                "0",
            ),
            ("next recording failed", str(k["next_recording_failed"]), "0"),
            (
                "restart to serving, p50 / max",
                f"{_s(k['restart_to_serving_p50'], digits=1)} / {_s(k['restart_to_serving_max'], digits=1)}",
                "",
            ),
        ]
    if c:
        rows += [
            (
                "cache corruptions (manifest / payload)",
                f"{c['corruptions']} ({c['manifests']} / {c['payloads']})",
                "",
            ),
            ("detected / wrongly accepted", f"{c['detected']} / {c['wrongly_accepted']}", "all / 0"),
            (
                "rebuilt by preprocessing (of those tried)",
                f"{c['rebuilt']} / {c['rebuild_tried']} ({', '.join(f'{v:.0f} s' for v in c['rebuild_s'])})"
                if c["rebuild_tried"]
                else "0 / 0",
                "all",
            ),
        ]
    lines = ["| figure | value | target |", "|---|---|---|"] + [f"| {a} | {b} | {t} |" for a, b, t in rows]
    return "\n".join(lines)


def targets_met(doc: dict) -> bool:
    """Every target of a run met: all answered, no wrong answer, RSS growth below
    :data:`RSS_TARGET_MB`, no bad bag, no leftover temporary, every corruption detected and
    every rebuild tried done."""
    s, k, c = doc.get("soak"), doc.get("kills"), doc.get("corruption")
    growth = doc.get("rss_mb", {}).get("growth_after_warmup")
    ok = True
    if s:
        ok &= s["answered"] == s["requests"] and s["wrong_answers"] == 0
        ok &= growth is None or growth < RSS_TARGET_MB
    if k:
        ok &= k["bags_unreadable"] == 0 and k["temporaries_left_after_next_recording"] == 0
        ok &= k["next_recording_failed"] == 0
    if c:
        ok &= c["wrongly_accepted"] == 0 and c["rebuilt"] == c["rebuild_tried"]
    return bool(ok)
