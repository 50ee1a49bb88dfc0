"""preprocessing_node: runs (or loads from cache) a cell's preprocessing and latches the artifacts.

Publishes, reliable + transient_local so nodes started later still receive them:
``/gmam/artifacts`` (gmam_msgs/Artifacts: stable poses, grasps, handoffs, home configurations),
``/gmam/roadmaps`` (gmam_msgs/RoadmapArray) and ``/gmam/heuristic`` (gmam_msgs/Heuristic).
"""
from __future__ import annotations

import sys

from rclpy.node import Node

from gmam_msgs.msg import Artifacts as ArtifactsMsg
from gmam_msgs.msg import Heuristic as HeuristicMsg
from gmam_msgs.msg import RoadmapArray
from gmam_msgs_py.artifacts_conv import artifacts_to_msgs

from ..cell.model import check_planned_k
from ..preprocessing.pipeline import preprocess
from .common import LATCHED, run_node
from .params import load_node_cell

ARTIFACTS_TOPIC = "/gmam/artifacts"
ROADMAPS_TOPIC = "/gmam/roadmaps"
HEURISTIC_TOPIC = "/gmam/heuristic"


class PreprocessingNode(Node):
    def __init__(self) -> None:
        super().__init__("preprocessing_node", allow_undeclared_parameters=True)  # see ros_params
        cell = load_node_cell(self, require_geometry=True)
        check_planned_k(cell)
        log = self.get_logger()
        self._pubs = (
            self.create_publisher(ArtifactsMsg, ARTIFACTS_TOPIC, LATCHED),
            self.create_publisher(RoadmapArray, ROADMAPS_TOPIC, LATCHED),
            self.create_publisher(HeuristicMsg, HEURISTIC_TOPIC, LATCHED),
        )
        log.info(f"preprocessing cell '{cell.name}' ({len(cell.arms)} arms), cache "
                 f"{cell.preprocessing.cache_dir}")
        artifacts, report = preprocess(cell, progress=False, log=log.info)
        for line in report.lines():
            log.info(line)
        for pub, msg in zip(self._pubs, artifacts_to_msgs(artifacts)):
            pub.publish(msg)
        log.info(f"artifacts published on {ARTIFACTS_TOPIC}, {ROADMAPS_TOPIC}, {HEURISTIC_TOPIC}")


def main(args: list[str] | None = None) -> int:
    return run_node(PreprocessingNode, "preprocessing_node", args)


if __name__ == "__main__":
    sys.exit(main())
