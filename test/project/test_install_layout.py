"""What a colcon (ament_python) install of the package holds, and the ros2 launch file.

There is no colcon or ros2 launch on this machine, so the launch file is checked against the
launcher the tests do run (gmam_planner/launcher.py), and the install layout by building the
wheel colcon's setuptools step builds from the same setup.py.
"""
from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile

from conftest import ROOT
from gmam_planner.ros.launcher import NODES

LAUNCH = ROOT / "launch" / "gmam.launch.xml"


def test_the_launch_file_starts_the_launchers_nodes_with_one_cell_file():
    root = ET.parse(LAUNCH).getroot()
    assert root.tag == "launch"
    (arg,) = root.findall("arg")
    assert arg.get("name") == "params"
    default = arg.get("default")
    prefix = "$(find-pkg-share gmam_planner)/"
    assert default.startswith(prefix) and (ROOT / default.removeprefix(prefix)).is_file()
    nodes = root.findall("node")
    assert tuple(n.get("exec") for n in nodes) == NODES
    for node in nodes:
        assert node.get("pkg") == "gmam_planner" and node.get("name") == node.get("exec")
        assert [p.attrib for p in node.findall("param")] == [{"from": "$(var params)"}]


def test_the_install_holds_the_package_index_cell_files_and_launch_file(tmp_path):
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                    "-w", str(tmp_path), str(ROOT)], check=True, cwd=tmp_path)
    (wheel,) = tmp_path.glob("gmam_planner-*.whl")
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        entry_points = z.read(next(n for n in names if n.endswith("entry_points.txt"))).decode()
    data = {n.split(".data/data/", 1)[1] for n in names if ".data/data/" in n}
    assert {"share/ament_index/resource_index/packages/gmam_planner", "share/gmam_planner/package.xml",
            "share/gmam_planner/launch/gmam.launch.xml", "share/gmam_planner/config/table.yaml",
            "share/gmam_planner/config/shelves.yaml"} <= data
    # the messages' definitions travel with gmam_msgs_py (the bag writer's typestore reads them)
    assert "gmam_msgs_py/gmam_msgs/srv/PlanManipulation.srv" in names
    for node in NODES:
        assert f"{node} = gmam_planner.ros.{node}:main" in entry_points
