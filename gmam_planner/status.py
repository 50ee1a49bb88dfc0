"""The one status of a planning answer, as ``gmam_msgs/srv/PlanManipulation`` codes it.

The planner returns it, the service and the action send its value, the bench records its name
and the CLI prints it; ``test/test_status.py`` holds it to the .srv constants.
"""
from __future__ import annotations

import enum


class Status(enum.IntEnum):
    """PlanManipulation.srv's response codes."""

    SUCCESS = 0
    INVALID_REQUEST = 1
    UNREACHABLE = 2  # no plan exists over the precomputed poses and grasps (the search ran out)
    TIMEOUT = 3
    NOT_READY = 4  # the planner node is still waiting for its inputs
    INTERNAL_ERROR = 5
    MISCONFIGURED = 6  # the planner node ignored an input made from another cell file
    CANCELED = 7  # the client cancelled the goal before any plan was found

    @classmethod
    def name_of(cls, code: int) -> str:
        """The name of ``code``, or the number itself for a code this build does not know."""
        try:
            return cls(code).name
        except ValueError:
            return str(code)


__all__ = ["Status"]
