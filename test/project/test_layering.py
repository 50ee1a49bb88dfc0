"""The core (gmam_planner but ros/ and cli/) never imports rclpy, a generated message
package or the ROS adapters, not even lazily inside a function, so it runs where no ROS is."""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

from conftest import ROOT

PACKAGE = ROOT / "gmam_planner"
ADAPTERS = ("gmam_planner.ros", "gmam_planner.cli")
# rclpy and the rosidl-generated Python packages (gmam_msgs_py, rosbags and mcap are ROS-free)
ROS = ("rclpy", "rcl_interfaces", "gmam_msgs", "sensor_msgs", "geometry_msgs", "std_msgs", "trajectory_msgs",
       "builtin_interfaces", "tf2_msgs", "action_msgs", "unique_identifier_msgs", "rosidl_runtime_py")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported(path: Path, name: str | None = None) -> set[str]:
    """Every module an import statement of ``path`` (module ``name``) names, wherever it stands
    (lazy ones too), relative imports resolved."""
    name = name or module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            out.add(target)
            # `from . import x` and `from .. import ros` import submodules by name
            out.update(f"{target}.{alias.name}" for alias in node.names)
    return out


def forbidden(name: str) -> bool:
    return any(name == top or name.startswith(top + ".") for top in ROS + ADAPTERS)


def core_modules() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py")
                  if not any(p.is_relative_to(PACKAGE / a.rpartition(".")[2]) for a in ADAPTERS))


def test_the_core_imports_no_ros_and_no_adapter():
    bad = {}
    seen_helpers: set[str] = set()
    for path in core_modules():
        names = imported(path)
        hits = sorted(n for n in names if forbidden(n))
        if hits:
            bad[module_name(path)] = hits
        seen_helpers |= {n for n in names if n.startswith("gmam_msgs_py.")}
    # the interface helpers the core uses must be ROS-free too (the typestore is; the
    # message conversions are not and belong to the adapters)
    for helper in sorted(seen_helpers):
        path = ROOT / (helper.replace(".", "/") + ".py")
        if path.is_file():
            hits = sorted(n for n in imported(path) if forbidden(n))
            if hits:
                bad[helper] = hits
    assert not bad, bad


def test_the_scan_sees_a_lazy_import_of_the_adapters(tmp_path):
    """The check itself: imports inside a function, relative ones, are found."""
    probe = tmp_path / "probe.py"
    probe.write_text("def f():\n    from ..ros import replay\n    from ..ros.client import PlanClient\n"
                     "    import rclpy\n    from ..util import files\n")
    hits = sorted(n for n in imported(probe, "gmam_planner.bags.probe") if forbidden(n))
    assert {"gmam_planner.ros", "gmam_planner.ros.client", "gmam_planner.ros.replay", "rclpy"} <= set(hits)
    assert not [h for h in hits if "util" in h]


def test_importing_the_bag_api_loads_no_ros():
    code = ("import sys, gmam_planner.bags, gmam_planner.bags.check, gmam_planner.bench.runner, "
            "gmam_planner.trajectory.check, gmam_planner.planner, gmam_planner.search, "
            "gmam_planner.preprocessing\n"
            f"print(sorted(m for m in sys.modules if m.split('.')[0] in {ROS!r} or "
            f"m.startswith({ADAPTERS!r})))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "[]"
