"""The one Status enum of a planning answer (gmam_planner.status) is the service's."""
from __future__ import annotations

from conftest import ROOT
from gmam_planner.status import Status


def test_status_codes_match_the_service():
    srv = (ROOT / "gmam_msgs_py" / "gmam_msgs" / "srv" / "PlanManipulation.srv").read_text()
    for status in Status:
        assert f"uint8 {status.name}={int(status)}" in srv
