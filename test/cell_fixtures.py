"""Helpers of the tests that read cell files: the shipped cells with small preprocessing counts
or edited, parameter files that rcl cannot parse, and bag directories no bag can be written to."""
from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from conftest import CONFIG, write_params
from gmam_planner.cell.params import ParameterError, load_params_file
from gmam_planner.cell.parse import cell_from_params, load_cell

SHELVES = CONFIG / "shelves.yaml"
SMALL = {"preprocessing.stable_poses_per_surface": 2, "preprocessing.grasps_per_pose": 2,
         "preprocessing.handoffs_per_edge": 1, "preprocessing.roadmap_milestones": 40,
         "preprocessing.ik_restarts": 3}


def small_cell(name: str, **extra):
    params = load_params_file(CONFIG / f"{name}.yaml")
    params.update(SMALL)
    params.update(extra)
    return cell_from_params(params, require_geometry=True)


BASE = 'arms: [a, b, c]\nk: 1\n'


def error_of(tmp_path, body) -> ParameterError:
    with pytest.raises(ParameterError) as info:
        load_cell(write_params(tmp_path, body))
    return info.value


def shelves_edited(tmp_path, edit) -> str:
    import yaml
    doc = yaml.safe_load((CONFIG / "shelves.yaml").read_text())
    edit(doc["/**"]["ros__parameters"])
    path = tmp_path / "cell.yaml"
    path.write_text(yaml.safe_dump(doc))
    return str(path)


def broken_files(tmp: Path) -> dict[str, tuple[Path, str]]:
    """name -> (a parameters file rcl cannot parse, what the refusal must say)."""
    text = SHELVES.read_text()
    assert "    arms: [left, right]\n" in text and "\n    k: 1\n" in text
    cases = {
        "missing_bracket": (text.replace("arms: [left, right]", "arms: [left, right"),
                            "not valid YAML: while parsing a flow sequence (line "),
        "tab_indent": (text.replace("\n    k: 1\n", "\n\tk: 1\n"),
                       "found character '\\t' that cannot start any token"),
        "random_bytes": (bytes(range(256)) * 8, "not a UTF-8 text file (byte "),
        "alias": (text.replace("      baxter: {model: baxter, base: [0.0, 0.0, 0.93, 0.0]}",
                               "      baxter: &robot {model: baxter, base: [0.0, 0.0, 0.93, 0.0]}\n"
                               "      twin: *robot"), "found the alias '*robot'"),
    }
    out = {}
    for name, (content, fragment) in cases.items():
        path = tmp / f"{name}.yaml"
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            assert content != text, name
            path.write_text(content)
        out[name] = (path, fragment)
    out["missing_file"] = (tmp / "no_such_cell.yaml", "cannot read file: No such file or directory")
    return out


def cell_with_bag_dir(tmp: Path, bag_dir: str) -> Path:
    doc = yaml.safe_load(SHELVES.read_text())
    doc["/**"]["ros__parameters"]["planner"]["bag_dir"] = bag_dir
    path = tmp / "cell.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def impossible_bag_dirs(tmp: Path) -> dict[str, tuple[str, str]]:
    blocker = tmp / "a_file"
    blocker.write_text("not a directory")
    return {"under_a_file": (str(blocker / "bags"), f"{blocker} is a file, not a directory"),
            "a_file": (str(blocker), "exists and is not a directory"),
            "under_proc": ("/proc/gmam_bags", "cannot write there")}


def shelves_for_two_arms(tmp: Path) -> Path:
    """The Shelves cell with k = 2 (both arms carry together; no single-arm handoff edge): a
    cell the automaton represents but the planner does not plan."""
    def edit(p):
        p["k"], p["sig_h"] = 2, [""]
    return Path(shelves_edited(tmp, edit))
